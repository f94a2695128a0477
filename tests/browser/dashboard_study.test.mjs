// Live charts one can study (issue 12, expected 1–3): pause/resume, zoom, hover values, the time
// window; the event log with reasons and its markers on the charts; perception thresholds on the
// felt charts and false cues highlighted as they happen, checked against an independent detector
// fed with the WebSocket frames the browser itself received.
//
//   OTOLITH_BINARY=build/otolith OTOLITH_WEB_MODULES=build/web/node_modules OTOLITH_SOURCE_DIR=$PWD \
//   node --test tests/browser/dashboard_study.test.mjs
// (inside a network namespace: docs/guide/development.md#testing-recipes)
import { describe, test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { skipReason, poll, pickSlot, Server, launch, openPage, shot } from './harness.mjs';

const skip = skipReason();
// docs/design/vestibular.md#perception-thresholds: the perception thresholds (m/s², then deg/s
// converted to rad/s).
const TH_F = [0.17, 0.17, 0.28];
const TH_W = [3.0, 3.6, 2.6].map((d) => (d * Math.PI) / 180);

describe('dashboard: charts to study, events, false cues', { skip, timeout: 150000 }, () => {
  let server = null;
  let browser = null;
  let page = null;
  let errors = [];
  const frames = new Map();   // t -> frame, as the browser received them

  before(async () => {
    const slot = await pickSlot([214, 215, 216], [18344, 18345, 18346]);
    server = new Server(slot);
    await server.start();
    browser = await launch();
    const opened = openPage(browser, server.base, { width: 1366, height: 768 });
    ({ page, errors } = await opened);
    page.on('websocket', (ws) => ws.on('framereceived', (ev) => {
      try { const f = JSON.parse(ev.payload); if (typeof f.t === 'number') frames.set(f.t, f); } catch (e) { /* not a frame */ }
    }));
    await page.reload({ waitUntil: 'load' });
    await page.waitForFunction(() => window.otolithFrames > 10 && document.body.dataset.conn === 'live', null, { timeout: 20000 });
  });

  after(async () => {
    if (browser) await browser.close().catch(() => {});
    if (server) { await server.stop(); server.cleanup(); }
  });

  test('pause freezes the charts while the page keeps recording; resume catches up', async () => {
    await page.waitForTimeout(1500);
    await page.click('#pause');
    const frozen = await page.evaluate(() => window.otolith.charts.map((c) => c.u.data[0][c.u.data[0].length - 1]));
    const n0 = await page.evaluate(() => window.otolith.buf.t.length);
    await page.waitForTimeout(1500);
    const still = await page.evaluate(() => window.otolith.charts.map((c) => c.u.data[0][c.u.data[0].length - 1]));
    assert.deepEqual(still, frozen, 'paused charts do not move');
    assert.ok(await page.evaluate(() => window.otolith.buf.t.length) > n0 + 20, 'the page keeps recording while paused');
    assert.match(await page.textContent('#chart-state'), /paused/);
    await page.click('#pause');
    await page.waitForTimeout(400);
    const after = await page.evaluate(() => window.otolith.charts[0].u.data[0].at(-1));
    assert.ok(after > frozen[0] + 1, `resumed: ${after} after ${frozen[0]}`);
  });

  test('a drag zooms every chart to the same span (and pauses); double-click shows all that is kept', async () => {
    await page.waitForTimeout(1000);
    const chart = await page.$('.chart[data-kind="force"][data-index="1"] .u-over');
    const box = await chart.boundingBox();
    await page.mouse.move(box.x + box.width * 0.5, box.y + box.height * 0.5);
    await page.mouse.down();
    await page.mouse.move(box.x + box.width * 0.8, box.y + box.height * 0.5, { steps: 5 });
    await page.mouse.up();
    const z = await page.evaluate(() => ({ paused: window.otolith.paused,
      scales: window.otolith.charts.map((c) => [c.u.scales.x.min, c.u.scales.x.max]), window: window.otolith.windowS }));
    assert.equal(z.paused, true);
    const [lo, hi] = z.scales[0];
    // 30 % of a 20 s window (at most, while the window is still filling).
    assert.ok(hi - lo > 0.5 && hi - lo <= 0.31 * z.window, `zoomed span ${hi - lo}`);
    for (const s of z.scales) assert.deepEqual(s, z.scales[0], 'all charts show the same span');
    // Hover: the legend shows the values under the cursor.
    await page.mouse.move(box.x + box.width * 0.5, box.y + box.height * 0.4);
    await page.waitForTimeout(100);
    const legend = await page.$$eval('.chart[data-kind="force"][data-index="1"] .u-legend .u-value', (e) => e.map((x) => x.textContent));
    assert.match(legend[0], /^\d+\.\d\d$/, `t under the cursor: ${legend}`);
    assert.match(legend[1], /^-?\d+\.\d\d$/, `car f_y under the cursor: ${legend}`);
    await page.dblclick('.chart[data-kind="force"][data-index="1"] .u-over');
    const full = await page.evaluate(() => [window.otolith.charts[0].u.scales.x.min, window.otolith.charts[0].u.scales.x.max,
      window.otolith.charts[0].u.data[0][0]]);
    assert.ok(Math.abs(full[0] - full[2]) < 1e-6, 'double-click: from the first kept sample');
    await page.keyboard.press('Escape');
    assert.equal(await page.evaluate(() => window.otolith.paused), false);
  });

  test('the time window can be chosen (menu and keys 1–5)', async () => {
    await page.selectOption('#window', '60');
    await page.waitForTimeout(300);
    let span = await page.evaluate(() => window.otolith.charts[0].u.scales.x.max - window.otolith.charts[0].u.scales.x.min);
    assert.ok(Math.abs(span - 60) < 1e-6, `window ${span}`);
    await page.keyboard.press('1');
    await page.waitForTimeout(300);
    span = await page.evaluate(() => window.otolith.charts[0].u.scales.x.max - window.otolith.charts[0].u.scales.x.min);
    assert.ok(Math.abs(span - 10) < 1e-6, `window ${span}`);
    await page.keyboard.press('2');
  });

  test('the event log gives reasons, and its events are marked on the charts', async () => {
    await page.click('#park');
    await poll('PARKED', 40000, async () => (await server.getJson('/api/status')).mode === 'PARKED');
    await page.click('#engage');
    await poll('ACTIVE', 15000, async () => (await server.getJson('/api/status')).mode === 'ACTIVE');
    await page.selectOption('select#algorithm', 'optimal');
    await poll('optimal', 10000, async () => (await server.getJson('/api/algorithms')).active === 'optimal');
    await page.waitForTimeout(800);
    const log = await page.textContent('#events');
    // (the demo loops its drive: a park may meet it ENGAGING again after a loop's input gap)
    assert.match(log, /(ACTIVE|ENGAGING) → PARKING \(park requested from this page\)/);
    assert.match(log, /PARKING → PARKED \(neutral reached\)/);
    assert.match(log, /PARKED → ENGAGING \(engage requested from this page\)/);
    assert.match(log, /ENGAGING → ACTIVE \(engage fade complete\)/);
    assert.match(log, /algorithm \w+ → optimal/);
    // Markers: a dashed vertical line at each event's time, in the event's colour, on the charts.
    const marked = await page.evaluate(() => {
      const ev = window.otolith.events.filter((e) => e.kind === 'switch').at(-1);
      const c = window.otolith.charts.find((x) => x.kind === 'command' && x.index === 0);
      const u = c.u;
      const x = Math.round(u.valToPos(ev.t, 'x', true));
      const y = Math.round(u.bbox.top + u.bbox.height * 0.1);
      const px = u.ctx.getImageData(x - 1, y - 6, 3, 12).data;
      let hit = 0;
      for (let i = 0; i < px.length; i += 4) if (px[i + 2] > 150 && px[i] < 160 && px[i + 1] < 100) hit++;   // #7c3aed
      return hit;
    });
    assert.ok(marked > 0, 'the switch is marked on the x command chart');
  });

  test('thresholds are drawn on the felt charts and false cues are highlighted where an independent detector finds them', async () => {
    // The demo's lane change and brake, under the optimal washout, provoke false cues (checked below).
    await poll('a false cue in the page', 45000, () => page.evaluate(() => window.otolith.falseCues > 0), 250);
    await page.click('#pause');
    const view = await page.evaluate(() => window.otolith.charts.filter((c) => c.kind !== 'command').map((c) => ({
      kind: c.kind, index: c.index, t: c.data[0], cue: c.data[c.data.length - 1],
      th: c.u.series[3].label, thMax: c.data[3][0], thMin: c.data[4][0] })));
    let checked = 0, flagged = 0;
    for (const c of view) {
      const th = c.kind === 'force' ? TH_F[c.index] : TH_W[c.index];
      const thShown = c.kind === 'force' ? th : (th * 180) / Math.PI;
      assert.ok(Math.abs(c.thMax - thShown) < 1e-9 && Math.abs(c.thMin + thShown) < 1e-9, `${c.kind}${c.index} threshold line ${c.thMax}`);
      c.t.forEach((t, i) => {
        const f = frames.get(t);
        if (!f) return;
        const key = c.kind === 'force' ? 'f' : 'w';
        const car = f.felt.vehicle[key][c.index], plat = f.felt.platform[key][c.index];
        const expected = Math.abs(plat) > th && (Math.abs(car) <= th || Math.sign(car) !== Math.sign(plat)) ? 1 : 0;
        assert.equal(c.cue[i], expected, `${c.kind}[${c.index}] at t = ${t}: car ${car}, platform ${plat}`);
        checked++;
        flagged += expected;
      });
    }
    assert.ok(checked > 1000, `${checked} samples compared`);
    assert.ok(flagged > 0, 'the independent detector finds false cues too');
    // And the chart shows them: the shaded band's tint at the middle of a false-cue run.
    const tint = await page.evaluate(() => {
      for (const c of window.otolith.charts) {
        if (c.kind === 'command') continue;
        const t = c.data[0], cue = c.data[c.data.length - 1];
        for (let i = cue.indexOf(1); i >= 0; i = cue.indexOf(1, i + 1)) {
          let j = i;
          while (j + 1 < cue.length && cue[j + 1] === 1) j++;
          const mid = (t[i] + t[j]) / 2;
          if (j > i && mid > c.u.scales.x.min && mid < c.u.scales.x.max) {
            const x = Math.round(c.u.valToPos(mid, 'x', true));
            const px = c.u.ctx.getImageData(x, Math.round(c.u.bbox.top + 3), 1, 1).data;
            return { chart: c.title, rgb: [px[0], px[1], px[2]] };
          }
          i = j;
        }
      }
      return null;
    });
    assert.ok(tint, 'a false-cue run in view');
    assert.ok(tint.rgb[0] > tint.rgb[1] + 15 && tint.rgb[0] > tint.rgb[2] + 15, `${tint.chart}: reddish band ${tint.rgb}`);
    await shot(page, 'dashboard-false-cues.png');
    await page.click('#pause');
  });

  test('a recorded session opens in the page, per algorithm segment, consistent with the server\'s metrics', async () => {
    // The session engaged under classical and switched to optimal in the event-log test above.
    await page.click('#park');
    await poll('PARKED', 40000, async () => (await server.getJson('/api/status')).mode === 'PARKED');
    const session = await poll('the session with the switch', 15000, async () =>
      (await server.getJson('/api/sessions')).find((x) => !x.recording && x.algorithms.length === 2 && x.algorithms[1] === 'optimal'));
    const button = await page.waitForSelector(`#sessions button.open-session[data-session="${session.id}"]`, { timeout: 15000 });
    await button.click();
    await page.waitForSelector('#session-segments tbody tr[data-segment="1"]', { timeout: 15000 });
    const segs = await page.evaluate(() => window.otolith.session.segments.map((g) => ({ algorithm: g.algorithm, n: g.active,
      score: g.felt_score, rmse: g.rmse })));
    assert.deepEqual(segs.map((g) => g.algorithm), session.algorithms, 'one segment per algorithm, in order');
    // The segments together are the session: their pooled metrics must be the server's (C++, from
    // its own in-memory rows; the page reads the CSV's 6-digit values).
    const N = segs.reduce((a, g) => a + g.n, 0);
    const pooled = Math.sqrt(segs.reduce((a, g) => a + g.n * g.score * g.score, 0) / N);
    const m = session.metrics;
    assert.ok(Math.abs(pooled - m.felt_score) <= 5e-4 * m.felt_score + 1e-6, `felt score ${pooled} vs the server's ${m.felt_score}`);
    for (const [ch, i] of [['f_x', 0], ['f_y', 1], ['w_z', 5]]) {
      const r = Math.sqrt(segs.reduce((a, g) => a + g.n * g.rmse[i] * g.rmse[i], 0) / N);
      assert.ok(Math.abs(r - m[ch].rmse) <= 5e-4 * m[ch].rmse + 1e-6, `${ch} RMSE ${r} vs ${m[ch].rmse}`);
    }
    assert.equal(await page.$$eval('#session-charts .uplot', (e) => e.length), 6);
    await shot(page, 'dashboard-session.png');
    const unexpected = errors.filter((e) => !/status of 429/.test(e.text));
    assert.deepEqual(unexpected, []);
  });
});
