// Two recorded sessions compared in the page (issue 12, expected 4): two sessions recorded by the
// real server under different algorithms, picked in the Sessions table and overlaid; the charts'
// series checked against the sessions' own CSVs (read here, not by the page) and the metrics shown
// against the server's JSON.
//
//   OTOLITH_BINARY=build/otolith OTOLITH_WEB_MODULES=build/web/node_modules OTOLITH_SOURCE_DIR=$PWD \
//   node --test tests/browser/dashboard_compare.test.mjs
// (inside a network namespace: docs/guide/development.md#testing-recipes)
import { describe, test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { skipReason, poll, pickSlot, Server, launch, openPage, shot, sleep, parseFeltCsv, FELT_COLUMNS } from './harness.mjs';

const skip = skipReason();
const CHANNELS = ['f_x', 'f_y', 'f_z', 'w_x', 'w_y', 'w_z'];
describe('dashboard: two sessions compared', { skip, timeout: 170000 }, () => {
  let server = null;
  let browser = null;
  let page = null;
  let errors = [];
  const rec = {};   // algorithm -> {info, csv}

  async function recordSession(algorithm) {
    if ((await server.getJson('/api/algorithms')).active !== algorithm) {
      const r = await server.post('/api/algorithm', { name: algorithm });
      assert.equal(r.status, 200, r.body);
    }
    const before = new Set((await server.getJson('/api/sessions')).map((s) => s.id));
    await server.post('/api/engage');
    await poll('ACTIVE under ' + algorithm, 30000, async () => (await server.getJson('/api/status')).mode === 'ACTIVE');
    await sleep(4000);
    await server.post('/api/park');
    await poll('PARKED', 40000, async () => (await server.getJson('/api/status')).mode === 'PARKED');
    const info = await poll('the ' + algorithm + ' session closed', 15000, async () =>
      (await server.getJson('/api/sessions')).find((s) => !before.has(s.id) && !s.recording));
    assert.deepEqual(info.algorithms, [algorithm]);
    const r = await fetch(server.base + '/api/sessions/' + encodeURIComponent(info.id) + '/samples.csv');
    rec[algorithm] = { info: await server.getJson('/api/sessions/' + encodeURIComponent(info.id)), csv: parseFeltCsv(await r.text()) };
  }

  before(async () => {
    const slot = await pickSlot([225, 228], [18440, 18441]);
    server = new Server(slot);
    await server.start();
    // The demo engages by itself: the first session is closed by the park below.
    await poll('ACTIVE', 30000, async () => (await server.getJson('/api/status')).mode === 'ACTIVE');
    await server.post('/api/park');
    await poll('PARKED', 40000, async () => (await server.getJson('/api/status')).mode === 'PARKED');
    await recordSession('classical');
    await recordSession('optimal');
    browser = await launch();
    ({ page, errors } = await openPage(browser, server.base, { width: 1366, height: 768 }));
    await page.waitForFunction(() => window.otolithFrames > 5, null, { timeout: 20000 });
  });

  after(async () => {
    if (browser) await browser.close().catch(() => {});
    if (server) { await server.stop(); server.cleanup(); }
  });

  test('two picked sessions are overlaid on the same charts, each series exactly its CSV, aligned at ACTIVE', async () => {
    const a = rec.classical, b = rec.optimal;
    assert.ok(a.info.rows > 300 && b.info.rows > 300, `rows ${a.info.rows}, ${b.info.rows}`);
    assert.equal(a.csv.t.length, a.info.rows);
    assert.equal(b.csv.t.length, b.info.rows);
    assert.equal(await page.isDisabled('#compare-sessions'), true, 'nothing to compare before two are picked');
    await page.check(`#sessions input.compare-pick[data-session="${a.info.id}"]`);
    assert.equal(await page.isDisabled('#compare-sessions'), true, 'one is not enough');
    await page.check(`#sessions input.compare-pick[data-session="${b.info.id}"]`);
    await page.click('#compare-sessions');
    await page.waitForFunction(() => document.querySelectorAll('#compare-charts .uplot').length === 6, null, { timeout: 15000 });
    // Two 4-s stretches of the demo drive one after the other. The demo repeats its 10-s drive on the
    // server's clock, so whether they cover the same motion follows from their times alone: the most
    // the two overlap once B is moved by whole periods. Clearly more than half the shorter session:
    // the page must say "same motion" with B moved by those periods; clearly less: NOT THE SAME MOTION
    // (in between: reported, not asserted).
    const warning = await page.$eval('#compare-warning', (e) => ({ same: e.dataset.same, text: e.textContent }));
    const PERIOD_S = 10;   // thesis-lane-change-brake (controllers/vehicle/scenarios.cpp)
    const [a0, a1, b0, b1] = [a.csv.t[0], a.csv.t.at(-1), b.csv.t[0], b.csv.t.at(-1)];
    let best = { overlap: -Infinity, k: 0 };
    for (let k = -20; k <= 20; k++) {
      const overlap = Math.min(a1, b1 + k * PERIOD_S) - Math.max(a0, b0 + k * PERIOD_S);
      if (overlap > best.overlap) best = { overlap, k };
    }
    const shorter = Math.min(a1 - a0, b1 - b0);
    if (best.overlap >= 0.6 * shorter) {
      assert.equal(warning.same, 'true', `${warning.text} (overlap ${best.overlap.toFixed(1)} s of ${shorter.toFixed(1)} s with B moved by ${best.k * PERIOD_S} s)`);
      const shift = Number(/shifted by (-?[\d.]+) s/.exec(warning.text)[1]);
      assert.ok(Math.abs(shift - best.k * PERIOD_S) < 0.5, `${warning.text}: expected B moved by ${best.k * PERIOD_S} s`);
    } else if (best.overlap <= 0.4 * shorter) {
      assert.equal(warning.same, 'false', warning.text);
      assert.match(warning.text, /NOT THE SAME MOTION/);
    } else {
      console.log(`# compare: overlap ${best.overlap.toFixed(1)} s of ${shorter.toFixed(1)} s, between the two rules: "${warning.text}"`);
    }
    assert.equal(await page.inputValue('#compare-align'), 'motion');
    await page.selectOption('#compare-align', 'active');
    await page.waitForFunction(() => window.otolith.compare && window.otolith.compare.align === 'active');
    const view = await page.evaluate(() => window.otolith.compare.charts.map((u) => ({
      title: u.series.length, n: u.series.length, x: u.data[0],
      s: u.data.slice(1).map((d) => d.map((v) => (v === undefined ? 'u' : v))) })));
    assert.equal(view.length, 6);
    for (const [name, s, first] of [['A', a, 1], ['B', b, 3]]) {
      const k0 = s.csv.mode.indexOf('ACTIVE');
      assert.ok(k0 >= 0, name + ' has ACTIVE rows');
      const x = s.csv.t.map((t) => t - s.csv.t[k0]);
      view.forEach((c, ch) => {
        assert.equal(c.n, 5, 't, A car, A platform, B car, B platform');
        const scale = ch < 3 ? 1 : 180 / Math.PI;
        for (const [series, col] of [[first, ch], [first + 1, ch + 6]]) {
          const xs = [], ys = [];
          c.s[series - 1].forEach((v, i) => { if (v !== 'u' && v !== null) { xs.push(c.x[i]); ys.push(v); } });
          assert.equal(ys.length, s.info.rows, `${name} ${FELT_COLUMNS[col]}: one point per CSV row`);
          xs.forEach((v, i) => assert.ok(Math.abs(v - x[i]) < 1e-9, `${name} x[${i}] = ${v}, expected ${x[i]}`));
          ys.forEach((v, i) => assert.ok(Math.abs(v - s.csv.felt[col][i] * scale) < 1e-9 * Math.max(1, Math.abs(v)),
            `${name} ${FELT_COLUMNS[col]}[${i}] = ${v}, CSV ${s.csv.felt[col][i]}`));
        }
      });
    }
    await shot(page, 'dashboard-compare.png');
    // At each session's start instead: both series then begin at 0.
    await page.selectOption('#compare-align', 'start');
    const starts = await page.evaluate(() => window.otolith.compare.charts[0].data.slice(1).map((d, i) =>
      window.otolith.compare.charts[0].data[0][d.findIndex((v) => v !== undefined && v !== null)]));
    assert.deepEqual(starts.map((v) => Math.abs(v) < 1e-12), [true, true, true, true], `first x of each series ${starts}`);
    await page.selectOption('#compare-align', 'active');
  });

  test('the metrics shown side by side are the server\'s, and their difference B − A', async () => {
    const ma = rec.classical.info.metrics, mb = rec.optimal.info.metrics;
    const rows = await page.$$eval('#compare-metrics tbody tr', (trs) => trs.map((tr) => [...tr.cells].map((c) => c.textContent)));
    const expected = [['felt score', ma.felt_score, mb.felt_score, 1, 4]];
    CHANNELS.forEach((ch, i) => expected.push([ch + ' RMSE', ma[ch].rmse, mb[ch].rmse, i < 3 ? 1 : 180 / Math.PI, i < 3 ? 4 : 3]));
    CHANNELS.forEach((ch) => expected.push([ch + ' correlation', ma[ch].correlation, mb[ch].correlation, 1, 3]));
    assert.equal(rows.length, expected.length);
    rows.forEach((r, i) => {
      const [label, va, vb, scale, digits] = expected[i];
      const half = 0.5 * 10 ** -digits + 1e-12;
      assert.ok(r[0].replace('ω', 'w').startsWith(label.split(' ')[0]), `row ${i}: ${r[0]} is ${label}`);
      assert.ok(Math.abs(Number(r[1]) - va * scale) <= half, `${label} A: shown ${r[1]}, server ${va * scale}`);
      assert.ok(Math.abs(Number(r[2]) - vb * scale) <= half, `${label} B: shown ${r[2]}, server ${vb * scale}`);
      assert.ok(Math.abs(Number(r[3]) - (vb - va) * scale) <= half, `${label} B − A: shown ${r[3]}, server ${(vb - va) * scale}`);
    });
    assert.ok(Math.abs(ma.felt_score - mb.felt_score) > 1e-3, 'two algorithms, two different felt scores');
    // One algorithm per session: its one segment's felt score (the page's, from the CSV) is the server's.
    const segs = await page.$$eval('#compare-segments tbody tr', (trs) => trs.map((tr) => [...tr.cells].map((c) => c.textContent)));
    assert.equal(segs.length, 2);
    assert.equal(segs[0][2], 'classical');
    assert.equal(segs[1][2], 'optimal');
    for (const [row, m] of [[segs[0], ma], [segs[1], mb]])
      assert.ok(Math.abs(Number(row[4]) - m.felt_score) <= 5e-4 * m.felt_score + 5e-5, `segment felt score ${row[4]} vs ${m.felt_score}`);
    assert.deepEqual(errors.filter((e) => !/status of 429/.test(e.text)), []);
  });
});
