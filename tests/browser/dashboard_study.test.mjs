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
import fs from 'node:fs';
import { skipReason, poll, pickSlot, Server, launch, openPage, shot, parseFeltCsv } from './harness.mjs';

const skip = skipReason();
// docs/design/vestibular.md#perception-thresholds: the perception thresholds (m/s², then deg/s
// converted to rad/s).
const TH_F = [0.17, 0.17, 0.28];
const TH_W = [3.0, 3.6, 2.6].map((d) => (d * Math.PI) / 180);

// A frame since the last PARKED → ENGAGING (the open session's) whose felt platform signal is 10 %
// beyond a perception threshold where the car's is not, or of the other sign.
function sessionFrameHasFalseCue(frames) {
  const ts = [...frames.keys()].sort((a, b) => a - b);
  let from = 0;
  for (let i = 1; i < ts.length; i++)
    if (frames.get(ts[i]).mode === 'ENGAGING' && frames.get(ts[i - 1]).mode === 'PARKED') from = i;
  for (let i = from; i < ts.length; i++) {
    const f = frames.get(ts[i]);
    for (const [key, th] of [['f', TH_F], ['w', TH_W]])
      for (let c = 0; c < 3; c++) {
        const car = f.felt.vehicle[key][c], plat = f.felt.platform[key][c];
        if (Math.abs(plat) > 1.1 * th[c] && (Math.abs(car) <= th[c] || Math.sign(car) !== Math.sign(plat))) return true;
      }
  }
  return false;
}

describe('dashboard: charts to study, events, false cues', { skip, timeout: 260000 }, () => {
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

  test('pan and scrub: ← → move the paused view by a quarter of its span, the slider reaches back to the first kept sample', async () => {
    if (await page.evaluate(() => window.otolith.paused)) await page.keyboard.press('Escape');
    await page.keyboard.press('1');   // a 10 s window: more is kept than is shown
    await poll('more kept than a window and a half', 20000, () => page.evaluate(() => window.otolith.buf.t.at(-1) - window.otolith.buf.t[0] > 16));
    await page.click('#pause');
    const v0 = await page.evaluate(() => [window.otolith.view.min, window.otolith.view.max]);
    await page.focus('#scrub');
    await page.evaluate(() => document.activeElement.blur());
    await page.keyboard.press('ArrowLeft');
    const v1 = await page.evaluate(() => [window.otolith.view.min, window.otolith.view.max, window.otolith.charts[5].u.scales.x.min]);
    const span = v0[1] - v0[0];
    assert.ok(Math.abs(v1[1] - (v0[1] - span / 4)) < 1e-6 && Math.abs(v1[0] - (v0[0] - span / 4)) < 1e-6, `panned ${v0} -> ${v1}`);
    assert.ok(Math.abs(v1[2] - v1[0]) < 1e-6, 'every chart follows');
    await page.$eval('#scrub', (e) => { e.value = '0'; e.dispatchEvent(new Event('input')); });
    const v2 = await page.evaluate(() => [window.otolith.view.min, window.otolith.buf.t[0], window.otolith.paused]);
    assert.ok(v2[2] && Math.abs(v2[0] - v2[1]) < 1e-6, `scrubbed to the start: view from ${v2[0]}, first sample ${v2[1]}`);
    await page.keyboard.press('Escape');
    assert.equal(await page.evaluate(() => window.otolith.paused), false);
    await page.keyboard.press('2');
  });

  test('any signal on a chart, its values the stream\'s; the layout in the address and in a file; an alert rule colours it and raises an event', async () => {
    await page.click('#add-chart');
    const card = '#charts-custom .custom-card:last-child';
    for (const signal of ['timing.step_us', 'legs.usage.length[2]']) {
      await page.click(card + ' .signal-picker');
      await page.selectOption(card + ' .signal-picker', signal);
      await page.click(card + ' .custom-tools button:text("Add signal")');
    }
    await page.waitForTimeout(600);
    const chart = await page.evaluate(() => {
      const c = window.otolith.charts.find((x) => x.kind === 'custom');
      return { paths: c.paths, t: c.data[0], step: c.data[1], leg: c.data[2], labels: c.u.series.map((s) => s.label) };
    });
    assert.deepEqual(chart.paths, ['timing.step_us', 'legs.usage.length[2]']);
    assert.match(chart.labels[2], /legs\.usage\.length\.leg 3 \[%\]/);
    let compared = 0;
    chart.t.forEach((t, i) => {
      const f = frames.get(t);
      if (!f) return;
      assert.equal(chart.step[i], f.timing.step_us, `step_us at ${t}`);
      assert.ok(Math.abs(chart.leg[i] - f.legs.usage.length[2] * 100) < 1e-9, `leg 3 usage at ${t}`);
      compared++;
    });
    assert.ok(compared > 100, `${compared} samples compared with the frames received`);
    // The address holds the layout: another page opened with it shows the same chart.
    const url = await page.evaluate(() => location.href);
    assert.match(url, /[?&]layout=/);
    const other = await openPage(browser, url, { width: 1366, height: 768 });
    try {
      await other.page.waitForFunction(() => window.otolith.charts.some((c) => c.kind === 'custom'), null, { timeout: 20000 });
      assert.deepEqual(await other.page.evaluate(() => window.otolith.charts.find((c) => c.kind === 'custom').paths), chart.paths);
    } finally {
      await other.page.close();
    }
    // A file: saved, then loaded into a page with no layout.
    const [download] = await Promise.all([page.waitForEvent('download'), page.click('#save-layout')]);
    const saved = JSON.parse(fs.readFileSync(await download.path(), 'utf8'));
    assert.deepEqual(saved.charts, [{ signals: chart.paths }]);
    const fresh = await openPage(browser, server.base, { width: 1366, height: 768 });
    try {
      assert.equal(await fresh.page.evaluate(() => window.otolith.charts.filter((c) => c.kind === 'custom').length), 0);
      await fresh.page.setInputFiles('#load-layout', await download.path());
      await fresh.page.waitForFunction(() => window.otolith.charts.some((c) => c.kind === 'custom'), null, { timeout: 20000 });
      assert.deepEqual(await fresh.page.evaluate(() => window.otolith.charts.find((c) => c.kind === 'custom').paths), chart.paths);
    } finally {
      await fresh.page.close();
    }
    // An alert on the step time, above a value it exceeds: an event, the header badge, the threshold
    // line in the chart's colour for alerts.
    const level = Math.min(...chart.step.filter((v) => typeof v === 'number')) / 2;
    await page.click('.alerts-details summary');
    await page.fill('#alert-signal', 'timing.step_us');
    await page.fill('#alert-value', String(level));
    await page.fill('#alert-name', 'slow step');
    await page.click('#add-alert');
    await page.waitForSelector('#events li.ev-alert', { timeout: 5000 });
    assert.match(await page.textContent('#events li.ev-alert'), new RegExp('slow step: timing\\.step_us = [\\d.]+ µs above ' + level));
    assert.equal(await page.isHidden('#alert-badge'), false);
    assert.match(await page.evaluate(() => location.href), /layout=/);
    const red = await page.evaluate((lv) => {
      const c = window.otolith.charts.find((x) => x.kind === 'custom');
      const u = c.u;
      const y = Math.round(u.valToPos(lv, 'y', true));
      if (y < u.bbox.top || y > u.bbox.top + u.bbox.height) return 'out of view';
      const d = u.ctx.getImageData(Math.round(u.bbox.left + u.bbox.width * 0.3), y - 1, 1, 3).data;
      for (let i = 0; i < d.length; i += 4) if (d[i] > 140 && d[i + 1] < 80 && d[i + 2] < 80) return true;
      return false;
    }, level);
    assert.ok(red === true || red === 'out of view', `the alert's threshold line: ${red}`);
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
    const view = await page.evaluate(() => window.otolith.charts.filter((c) => c.kind === 'force' || c.kind === 'rotation').map((c) => ({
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
        if (c.kind !== 'force' && c.kind !== 'rotation') continue;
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
    // The session engaged under classical and switched to optimal in the event-log test above. It
    // must hold a false cue for the shading check below: the page's count (the test above) covers
    // its whole history, the session before that engage too, so wait (the demo loops its drive)
    // until a frame since the session's engage shows one, 10 % beyond the threshold (the CSV's 6
    // digits agree then).
    await poll('a false cue in the open session', 60000, () => sessionFrameHasFalseCue(frames), 250);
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
    // The session charts carry the perception thresholds and shade the false cues of the CSV's rows
    // (the server's spans, against the rule applied here, by the test, to the session's own CSV; rows
    // within 1e-5 of a threshold may round either way in the CSV's 6 digits and are not compared).
    const csv = parseFeltCsv(await (await fetch(`${server.base}/api/sessions/${encodeURIComponent(session.id)}/samples.csv`)).text());
    const sc = await page.evaluate(() => window.otolith.sessionCharts.map((u) => ({ th: u.data[3][0], thMin: u.data[4][0],
      cue: u.cue, n: u.data[0].length, label: u.series[3].label })));
    let cueRows = 0;
    sc.forEach((c, ch) => {
      const th = ch < 3 ? TH_F[ch] : TH_W[ch - 3];
      const shown = ch < 3 ? th : (th * 180) / Math.PI;
      assert.ok(Math.abs(c.th - shown) < 1e-9 && Math.abs(c.thMin + shown) < 1e-9, `channel ${ch}: threshold ${c.th}, expected ${shown}`);
      assert.equal(c.n, csv.t.length);
      const expected = csv.t.map((_, i) => {
        const car = csv.felt[ch][i], plat = csv.felt[ch + 6][i];
        return Math.abs(plat) > th && (Math.abs(car) <= th || Math.sign(car) !== Math.sign(plat)) ? 1 : 0;
      });
      const near = (v) => Math.abs(Math.abs(v) - th) < 1e-5 * th;
      const differ = expected.map((e, i) => i).filter((i) => c.cue[i] !== expected[i] && !near(csv.felt[ch][i]) && !near(csv.felt[ch + 6][i]));
      assert.deepEqual(differ.map((i) => csv.t[i]), [], `channel ${ch}: rows shaded unlike the CSV's false cues`);
      cueRows += expected.reduce((a, v) => a + v, 0);
    });
    assert.ok(cueRows > 0, 'the session has false cues to shade');
    const tint = await page.evaluate(() => {
      for (const u of window.otolith.sessionCharts) {
        const t = u.data[0], cue = u.cue;
        for (let i = cue.indexOf(1); i >= 0; i = cue.indexOf(1, i + 1)) {
          let j = i;
          while (j + 1 < cue.length && cue[j + 1] === 1) j++;
          const x = Math.round(u.valToPos((t[i] + t[j]) / 2, 'x', true));
          if (j - i >= 3) {
            const px = u.ctx.getImageData(x, Math.round(u.bbox.top + 3), 1, 1).data;
            return [px[0], px[1], px[2]];
          }
          i = j;
        }
      }
      return null;
    });
    assert.ok(tint && tint[0] > tint[1] + 15 && tint[0] > tint[2] + 15, `a session chart: reddish band ${tint}`);
    // Every y tick label of every chart fits its axis (the minus sign of "−0.025" was cut off).
    const cut = await page.evaluate(() => {
      const cx = document.createElement('canvas').getContext('2d');
      const out = [];
      const all = window.otolith.charts.map((c) => [c.title, c.u]).concat(window.otolith.sessionCharts.map((u, i) => ['session ' + i, u]));
      for (const [title, u] of all) {
        const ax = u.axes[1];
        cx.font = Array.isArray(ax.font) ? ax.font[0] : ax.font;
        const room = ax._size - (ax.ticks && ax.ticks.show !== false ? ax.ticks.size : 0) - ax.gap - (ax.label ? ax.labelSize + (ax.labelGap || 0) : 0);
        for (const v of ax._values || []) if (cx.measureText(v).width > room + 0.5) out.push(`${title}: "${v}" ${cx.measureText(v).width.toFixed(1)} px in ${room} px`);
      }
      return out;
    });
    assert.deepEqual(cut, [], 'tick labels cut off');
    await shot(page, 'dashboard-session.png');
    const unexpected = errors.filter((e) => !/status of 429/.test(e.text));
    assert.deepEqual(unexpected, []);
  });

  // Was intermittent under load (a todo on 2026-12-24): the 3-D pose a row off the replayed one.
  // Cause: on a loaded machine the replay (a short session at 4×) had reached its end before the
  // pause click, and Play at the end starts it again from the beginning; the pose was then read
  // mid-run. The pause is now clicked only while the replay runs, in one step inside the page.
  test('a recorded session replayed through the same charts and the 3-D view at 4×; the header stays live', async (t) => {
    await page.selectOption('#replay-speed', '4');
    await page.click('#replay-session');
    await page.waitForSelector('#replay-bar:not([hidden])');
    const session = await page.evaluate(() => window.otolith.session.id);
    const csv = parseFeltCsv(await (await fetch(`${server.base}/api/sessions/${encodeURIComponent(session)}/samples.csv`)).text());
    await page.waitForFunction(() => window.otolith.replay && window.otolith.replay.shown > 100, null, { timeout: 15000 });
    const r = await page.evaluate(() => {
      const c = window.otolith.charts.find((x) => x.kind === 'force' && x.index === 1);
      return { replay: window.otolith.replay, t: c.data[0], car: c.data[1], text: document.getElementById('replay-text').textContent,
        mode: document.getElementById('mode').textContent, live: window.otolith.last.t, pose3d: window.otolith.view3d && window.otolith.view3d.pose };
    });
    assert.match(r.text, /^REPLAY of session .* at 4×/);
    // The charts show the session's rows: its times and its felt f_y of the car.
    // Keyed by the time to the millisecond on both sides (the CSV's times carry up to six digits).
    // Two rows can share a millisecond: a tick that woke late is followed at once by the next one
    // (seen under load: 44.574 s twice); the chart's row is then one of them.
    const byT = new Map();
    csv.t.forEach((t, i) => {
      const k = Number(t.toFixed(3));
      byT.set(k, (byT.get(k) || []).concat([csv.felt[1][i]]));
    });
    const matches = (t, v) => (byT.get(Number(t.toFixed(3))) || []).some((x) => Math.abs(x - v) < 1e-9);
    const where = `charts ${r.t[0]}–${r.t.at(-1)} s (${r.t.length} rows), the session ${csv.t[0]}–${csv.t.at(-1)} s, replay ${JSON.stringify(r.replay)}, live t ${r.live}`;
    r.t.forEach((t, i) => assert.ok(matches(t, r.car[i]), `row at ${t}: ${where}`));
    assert.ok(r.t.at(-1) <= csv.t.at(-1) + 1e-9 && r.t[0] >= csv.t[0] - 1e-9, 'within the session');
    assert.match(r.mode, /^(PARKED|ENGAGING|ACTIVE|PARKING|FAULT)$/, 'the header shows the live mode');
    // It runs (at 4×: the rate is reported, not asserted — the page's timers are late on a loaded machine).
    const [c0, w0] = await page.evaluate(() => [window.otolith.replay.clock, performance.now()]);
    await page.waitForTimeout(1000);
    const [c1, w1] = await page.evaluate(() => [window.otolith.replay.clock, performance.now()]);
    assert.ok(c1 > c0 && (await page.evaluate(() => window.otolith.replay.speed)) === 4, `the replay runs: ${c0} -> ${c1}`);
    t.diagnostic(`replay: ${((c1 - c0) / ((w1 - w0) / 1000)).toFixed(2)} s of the session per second at 4×`);
    // The 3-D view draws the replayed pose (paused, or at its end: the frame it shows stays).
    const wasRunning = await page.evaluate(() => {
      const running = window.otolith.replay.running;
      if (running) document.getElementById('replay-toggle').click();
      return running;
    });
    t.diagnostic(`replay ${wasRunning ? 'paused while running' : 'had reached its end before the pause'}`);
    assert.equal(await page.evaluate(() => window.otolith.replay.running), false, 'paused or at its end');
    await page.waitForTimeout(400);
    const p3 = await page.evaluate(() => ({ view: window.otolith.view3d && window.otolith.view3d.pose, replay: window.otolith.replay.pose }));
    if (p3.view) p3.replay.forEach((v, i) => assert.ok(Math.abs(p3.view[i] - v) < 1e-12, `3-D pose[${i}] ${p3.view[i]} vs the replayed ${v}`));
    await page.click('#replay-stop');
    assert.equal(await page.evaluate(() => window.otolith.replay), null);
    // The replay bar is gone with the replay (it was drawn while hidden: its display: flex beat the
    // hidden attribute, so a live page always showed "Pause replay" and "Back to live").
    assert.equal(await page.isVisible('#replay-bar'), false, 'no replay bar on the live page');
    await page.waitForTimeout(400);
    const back = await page.evaluate(() => [window.otolith.charts[0].data[0].at(-1), window.otolith.last.t]);
    assert.ok(Math.abs(back[0] - back[1]) < 1, `back to live: the charts end at ${back[0]}, the stream is at ${back[1]}`);
  });
});
