// The dashboard tells the truth about its link to the server (issue 12, "Broken today" 1–5, 7):
// a frozen server (SIGSTOP) and a stopped one (SIGTERM) are shown as such, with the last values
// greyed, actions disabled and a countdown that counts; a restarted server's configuration is
// fetched again; the configuration table fits at laptop and tablet widths, labels every vector
// element and shows an error in the offending row; the axes can be read.
//
//   OTOLITH_BINARY=build/otolith OTOLITH_WEB_MODULES=build/web/node_modules OTOLITH_SOURCE_DIR=$PWD \
//   node --test tests/browser/dashboard_state.test.mjs
// (inside a network namespace: docs/guide/development.md#testing-recipes)
import { describe, test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import { skipReason, poll, sleep, pickSlot, Server, launch, openPage, shot } from './harness.mjs';

const skip = skipReason();

describe('dashboard: honest state, configuration table, axes', { skip, timeout: 220000 }, () => {
  let server = null;
  let browser = null;
  let page = null;
  let errors = [];

  before(async () => {
    const slot = await pickSlot([210, 211, 212], [18340, 18341, 18342]);
    server = new Server(slot);
    await server.start();
    browser = await launch();
    ({ page, errors } = await openPage(browser, server.base, { width: 1366, height: 768 }));
    await page.waitForFunction(() => window.otolithFrames > 10 && document.body.dataset.conn === 'live', null, { timeout: 20000 });
    await page.waitForSelector('#config-table tbody tr[data-param]', { timeout: 10000 });
  });

  after(async () => {
    if (browser) await browser.close().catch(() => {});
    if (server) { await server.stop(); server.cleanup(); }
  });

  test('f_y and every felt chart carry at least three labelled ticks, and the x axis says what it is', async () => {
    // Wait until the lateral force swings (the lane change), then read the ticks uPlot drew.
    await poll('the car\'s felt f_y to exceed 0.5 m/s²', 40000, () => page.evaluate(() =>
      window.otolith.buf.carF[1].some((v) => Math.abs(v) > 0.5)), 250);
    await page.waitForTimeout(300);
    const axes = await page.evaluate(() => window.otolith.charts.map((c) => ({
      title: c.title, kind: c.kind, y: c.u.axes[1]._values, xLabel: c.u.axes[0].label,
      xs: c.u.axes[0]._splits, xv: c.u.axes[0]._values, ys: c.u.axes[1]._splits,
      yMin: c.u.scales.y.min, yMax: c.u.scales.y.max })));
    for (const a of axes) {
      assert.ok(a.y && a.y.length >= 3, `${a.title}: ${JSON.stringify(a.y)} on [${a.yMin}, ${a.yMax}]`);
      assert.match(a.xLabel, /time since server start \[s\]/);
      // Each label is its tick's value (2.5 s steps must not be printed as "43, 45, 48").
      a.xs.forEach((v, i) => assert.ok(Math.abs(Number(a.xv[i]) - v) < 1e-9, `${a.title}: x tick ${v} labelled ${a.xv[i]}`));
      a.ys.forEach((v, i) => assert.ok(Math.abs(Number(a.y[i]) - v) < 1e-9, `${a.title}: y tick ${v} labelled ${a.y[i]}`));
    }
    const fy = axes.find((a) => a.kind === 'force' && a.title === 'fy');
    // The labels are numbers spread over the range, not just "0".
    const values = fy.y.map(Number);
    assert.ok(Math.max(...values) > 0 && Math.min(...values) < 0, `fy ticks ${fy.y}`);
  });

  test('MPC selected: the configuration table fits at 1366 and at 800 px, vector elements are labelled', async () => {
    const r = await server.post('/api/algorithm', { name: 'mpc' });
    assert.equal(r.status, 200, r.body);
    await page.waitForSelector('#config-table[data-algorithm="mpc"]', { timeout: 10000 });
    for (const width of [1366, 800]) {
      await page.setViewportSize({ width, height: width === 800 ? 1100 : 768 });
      await page.waitForTimeout(400);
      const m = await page.evaluate(() => {
        const table = document.querySelector('#config-table');
        const panel = table.closest('.panel');
        const q = [...document.querySelectorAll('#config-table tr[data-param="q_weights"] label.el')];
        const right = Math.max(...[...table.querySelectorAll('td')].map((td) => td.getBoundingClientRect().right));
        return { doc: document.documentElement.scrollWidth, inner: window.innerWidth,
          table: table.getBoundingClientRect().width, panel: panel.clientWidth, right,
          panelRight: panel.getBoundingClientRect().right,
          labels: q.map((l) => l.querySelector('.el-name').textContent),
          inputsRight: Math.max(...q.map((l) => l.getBoundingClientRect().right)),
          desc: document.querySelector('#config-table tr[data-param="q_weights"] .pname').title };
      });
      assert.ok(m.doc <= m.inner, `${width}px: the page scrolls sideways (${m.doc} > ${m.inner})`);
      assert.ok(m.right <= m.panelRight + 1, `${width}px: a cell ends at ${m.right}, beyond the panel (${m.panelRight})`);
      assert.ok(m.inputsRight <= m.panelRight, `${width}px: q_weights inputs end at ${m.inputsRight}`);
      // The 15 weights, in the order the MPC's description lists them (mpc_cueing.cpp).
      assert.deepEqual(m.labels, ['ω̂x', 'ω̂y', 'ω̂z', 'f̂x', 'f̂y', 'f̂z', 'φ', 'θ', 'ψ', 'px', 'vx', 'py', 'vy', 'pz', 'vz']);
      assert.match(m.desc, /custom weights on ω̂x/);
      // No value is cut off in its field, a long one typed in neither (the text's width in the field's
      // font against the field's content box, less 16 px for the spin buttons).
      const longValue = '0.000102030405';
      await page.fill('#config-table input[data-param="s_weights"][data-index="0"]', longValue);
      const clipped = await page.$$eval('#config-table input[type="number"]', (e) => {
        const cx = document.createElement('canvas').getContext('2d');
        return e.filter((x) => {
          const cs = getComputedStyle(x);
          cx.font = cs.font;
          const room = x.clientWidth - parseFloat(cs.paddingLeft) - parseFloat(cs.paddingRight) - 16;
          return cx.measureText(x.value).width > room;
        }).map((x) => `${x.dataset.param}[${x.dataset.index}] = ${x.value} (${x.clientWidth} px)`);
      });
      assert.deepEqual(clipped, [], `${width}px: values clipped in their fields`);
      await page.click('#reset-config');
      await shot(page, width === 800 ? 'dashboard-tablet-mpc.png' : 'dashboard-laptop-mpc.png', true);
    }
    // A 3-vector of rotations is labelled roll/pitch/yaw.
    const rot = await page.$$eval('#config-table tr[data-param="rotation_rate_limit_deg_s"] .el-name', (e) => e.map((x) => x.textContent));
    assert.deepEqual(rot, ['roll', 'pitch', 'yaw']);
    await page.setViewportSize({ width: 1366, height: 768 });
  });

  test('a refused vector element is shown in its row, named, and brought into view', async () => {
    const sel = '#config-table input[data-param="q_weights"][data-index="4"]';
    await page.evaluate(() => window.scrollTo(0, 0));
    await page.fill(sel, '-1');
    await page.click('#save-config');
    const err = await page.waitForSelector('#config-table tr[data-param="q_weights"] .row-error:not([hidden])', { timeout: 10000 });
    const text = await err.textContent();
    assert.match(text, /q_weights/);
    assert.match(text, /\[4\] \(f̂y\)/, `the message names the element: "${text}"`);
    const box = await err.boundingBox();
    const vh = await page.evaluate(() => window.innerHeight);
    assert.ok(box && box.y >= 0 && box.y + box.height <= vh, `the error is in view (${JSON.stringify(box)}, ${vh})`);
    assert.equal(await page.evaluate((s) => document.activeElement === document.querySelector(s), sel), true);
    assert.equal(await page.$eval(sel, (e) => e.classList.contains('bad')), true);
    // The server refused it (the page did not just decide): nothing changed there.
    const q = (await server.getJson('/api/config')).parameters.mpc.find((p) => p.name === 'q_weights');
    assert.notEqual(q.value[4], -1);
    await page.click('#reset-config');
  });

  test('a frozen server: banner (in view however far the page is scrolled), greyed values, disabled actions; then live again, logged', async () => {
    server.signal('SIGSTOP');
    try {
      await page.waitForSelector('#banner [data-kind="stale"]', { timeout: 5000 });
      // Scrolled to the bottom, the banner is still in view and not covered by the header.
      await page.evaluate(() => window.scrollTo(0, document.documentElement.scrollHeight));
      await page.waitForTimeout(200);
      const seen = await page.evaluate(() => {
        const b = document.querySelector('#banner [data-kind="stale"]').getBoundingClientRect();
        const hit = document.elementFromPoint(b.left + b.width / 2, b.top + b.height / 2);
        return { top: b.top, bottom: b.bottom, vh: window.innerHeight, scrolled: window.scrollY,
          onTop: !!hit && !!hit.closest('#banner') };
      });
      assert.ok(seen.scrolled > 500, `the page scrolled (${seen.scrolled})`);
      assert.ok(seen.top >= 0 && seen.bottom <= seen.vh && seen.onTop, `the banner in view and on top: ${JSON.stringify(seen)}`);
      await page.evaluate(() => window.scrollTo(0, 0));
      const s = await page.evaluate(() => ({
        mode: document.querySelector('#mode').textContent, offline: document.body.classList.contains('offline'),
        engage: document.querySelector('#engage').disabled, park: document.querySelector('#park').disabled,
        alg: document.querySelector('#algorithm').disabled,
        grey: getComputedStyle(document.querySelector('.charts-panel')).opacity }));
      assert.deepEqual({ mode: s.mode, offline: s.offline, engage: s.engage, park: s.park, alg: s.alg },
        { mode: 'UNKNOWN', offline: true, engage: true, park: true, alg: true });
      assert.ok(Number(s.grey) < 0.6, `charts greyed (opacity ${s.grey})`);
      const a = await page.textContent('#banner [data-kind="stale"]');
      await page.waitForTimeout(2100);
      const b = await page.textContent('#banner [data-kind="stale"]');
      const secs = (t) => Number(/for (\d+) s/.exec(t)[1]);
      assert.ok(secs(b) >= secs(a) + 1, `the silence counts up: "${a}" then "${b}"`);
    } finally {
      server.signal('SIGCONT');
    }
    await page.waitForFunction(() => document.body.dataset.conn === 'live', null, { timeout: 10000 });
    assert.equal(await page.$('#banner [data-kind="stale"]'), null);
    assert.equal(await page.textContent('#connection'), 'live');
    assert.notEqual(await page.textContent('#mode'), 'UNKNOWN');
    // The recovery is in the event log, as the stall was.
    const log = await page.textContent('#events');
    assert.match(log, /stream stalled/);
    assert.match(log, /frames flow again after \d+ s/);
  });

  test('SIGTERM: "server stopping" while it parks (not stale input), the final PARKED, then a countdown; a restart refetches the configuration', async () => {
    await page.waitForFunction(() => document.body.dataset.mode === 'ACTIVE', null, { timeout: 30000 });
    const stopped = server.stop();   // SIGTERM: the server parks, then exits
    const banner = await page.waitForSelector('#banner [data-kind="stopping"]', { timeout: 5000 });
    assert.match(await banner.textContent(), /SERVER STOPPING/);
    assert.equal(await page.$('#banner [data-kind="input"]'), null, 'not "STALE INPUT": the server says it is stopping');
    await stopped;
    await page.waitForSelector('#banner [data-kind="disconnected"]', { timeout: 5000 });
    // The server's final state reached the page before it closed the stream, and the log says why.
    assert.equal(await page.evaluate(() => window.otolith.last.mode), 'PARKED');
    const log = await page.textContent('#events');
    assert.match(log, /(ACTIVE|ENGAGING) → PARKING \(server stopping: it parks before it exits\)/);
    assert.match(log, /PARKING → PARKED \(neutral reached; the server exits now\)/);
    assert.match(log, /the server stopped \(its final state: PARKED\)/);
    assert.match(await page.textContent('#banner [data-kind="disconnected"]'), /SERVER STOPPED .*PARKED/);
    assert.equal(await page.textContent('#mode'), 'UNKNOWN');
    for (const id of ['#engage', '#park', '#algorithm']) assert.equal(await page.$eval(id, (e) => e.disabled), true, id);
    // The countdown moves: from a reading of at least 1 s it comes down by more than 0.1 s without
    // reaching 0 (polled for up to 3 s: a fixed 300 ms wait once read 1 s then 0.9 s in CI, the
    // page's timers late on a loaded machine).
    const retry = async () => Number(/retry in ([\d.]+) s/.exec(await page.textContent('#connection'))[1]);
    await poll('a retry countdown of at least 1 s', 20000, async () => (await retry()) >= 1.0, 100);
    const r1 = await retry();
    let r2 = r1;
    await poll(`the countdown to come down from ${r1} s`, 3000, async () => {
      r2 = await retry();
      return r2 < r1 - 0.1 && r2 > 0;
    }, 50);
    assert.ok(r2 < r1 - 0.1 && r2 > 0, `retry in ${r1} s, then ${r2} s`);
    // Restart with a different configuration: the page must show the new values, and say why.
    server.writeConfig(['algorithm: classical', 'algorithms:', '  classical:', '    translation_scale: [0.31, 0.32, 0.33]'].join('\n'));
    await server.start();
    await page.waitForFunction(() => document.body.dataset.conn === 'live', null, { timeout: 20000 });
    await page.waitForSelector('#config-table[data-algorithm="classical"]', { timeout: 10000 });
    const v = await page.$$eval('#config-table input[data-param="translation_scale"]', (e) => e.map((x) => Number(x.value)));
    assert.deepEqual(v, [0.31, 0.32, 0.33]);
    assert.match(await page.textContent('#config-message'), /Reloaded from the server/);
    assert.match(await page.textContent('#config-notice'), /lost when the\s+server restarts/);
    assert.match(await page.textContent('#config-file'), /otolith\.yaml$/);
    assert.match(await page.textContent('#events'), /reconnected/);
  });

  test('Export YAML: the effective parameters, which a new server loads back to the same values', async () => {
    // A run-time edit first, so that the export differs from the file.
    const put = await fetch(server.base + '/api/config', { method: 'PUT', headers: { 'Content-Type': 'application/json' },
      body: JSON.stringify({ algorithms: { optimal: { tilt_weight: [7.5, 6.5] } } }), signal: AbortSignal.timeout(5000) });
    assert.equal(put.status, 200, await put.text());
    // A change by another client shows in the page (the stream's config revision): the value of the
    // table's own algorithm too, logged, and Undo offered.
    const byOther = await fetch(server.base + '/api/config', { method: 'PUT', headers: { 'Content-Type': 'application/json' },
      body: JSON.stringify({ algorithms: { classical: { translation_scale: [0.31, 0.32, 0.34] } } }), signal: AbortSignal.timeout(5000) });
    assert.equal(byOther.status, 200, await byOther.text());
    await poll('the page to show the other client\'s value', 5000, async () =>
      (await page.$$eval('#config-table input[data-param="translation_scale"]', (e) => e.map((x) => Number(x.value)))).join() === '0.31,0.32,0.34');
    await page.waitForSelector('#undo-config:not([disabled])', { timeout: 5000 });
    assert.match(await page.textContent('#events'), /changed elsewhere .*classical\.translation_scale = \[0\.31, 0\.32, 0\.34\]/);
    const [download] = await Promise.all([page.waitForEvent('download'), page.click('#export-config')]);
    const file = await download.path();
    const yaml = fs.readFileSync(file, 'utf8');
    assert.match(yaml, /^algorithm: "classical"$/m);
    assert.match(yaml, /^    tilt_weight: \{roll: 7\.5, pitch: 6\.5\}$/m);  // by name: its order changed
    const expected = await server.getJson('/api/config');
    const slot = await pickSlot([213], [18343]);
    const other = new Server({ ...slot, extraYaml: yaml });
    try {
      await other.start();
      const got = await other.getJson('/api/config');
      assert.equal(got.algorithm, 'classical');
      for (const [name, params] of Object.entries(expected.parameters)) {
        for (const p of params) {
          const q = got.parameters[name].find((x) => x.name === p.name);
          assert.deepEqual(q.value, p.value, `${name}.${p.name}`);
        }
      }
    } finally {
      await other.stop();
      other.cleanup();
    }
  });

  test('no vehicle input: a STALE INPUT banner while the server itself is live', async () => {
    const slot = await pickSlot([213], [18343]);
    const quiet = new Server({ ...slot, scenario: null });
    let p = null;
    try {
      await quiet.start();
      ({ page: p } = await openPage(browser, quiet.base, { width: 1366, height: 768 }));
      await p.waitForSelector('#banner [data-kind="input"]', { timeout: 15000 });
      assert.match(await p.textContent('#banner [data-kind="input"]'), /STALE INPUT: no VehicleState has arrived yet/);
      assert.equal(await p.evaluate(() => document.body.dataset.conn), 'live', 'the link itself is fine');
      assert.equal(await p.$('#banner [data-kind="disconnected"], #banner [data-kind="stale"]'), null);
    } finally {
      if (p) await p.close();
      await quiet.stop();
      quiet.cleanup();
    }
  });

  test('small things: no "-0.0", Engage while ACTIVE is not offered, Space neither scrolls nor presses', async () => {
    const pose = await page.textContent('#pose-text');
    assert.doesNotMatch(pose, /-0\.0(?!\d)/);
    await poll('ACTIVE', 20000, async () => (await server.getJson('/api/status')).mode === 'ACTIVE');
    await page.waitForFunction(() => document.querySelector('#engage').disabled, null, { timeout: 5000 });
    // Space on a focused Park button does nothing (no action by Space), and the page does not scroll.
    await page.focus('#park');
    await page.keyboard.press('Space');
    await page.waitForTimeout(600);
    assert.equal((await server.getJson('/api/status')).mode, 'ACTIVE');
    await page.evaluate(() => { document.activeElement.blur(); window.scrollTo(0, 0); });
    await page.keyboard.press('Space');
    await page.waitForTimeout(200);
    assert.equal(await page.evaluate(() => window.scrollY), 0);
    await shot(page, 'dashboard-laptop.png');
    const unexpected = errors.filter((e) => !(/status of 400/.test(e.text) && /\/api\/config/.test(e.url)) &&
      !/ERR_CONNECTION_REFUSED|WebSocket connection/.test(e.text));
    assert.deepEqual(unexpected, []);
  });
});
