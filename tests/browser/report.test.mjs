// The eval report (issue 12, "Broken today" 6) in a real browser: one colour per algorithm in every
// section and black only for the car, time labelled as time in the hover legend, felt rotation in
// deg/s like the dashboard (checked against `eval --json`'s rad/s), delays at the ±1 s search
// bound flagged. `otolith eval` is offline: no DDS, no network.
import { describe, test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { skipReason, binary, launch, screenshotsDir } from './harness.mjs';

const skip = skipReason();

describe('eval report in a real browser', { skip, timeout: 90000 }, () => {
  let browser = null, page = null, tmp = '', json = null;

  before(async () => {
    tmp = fs.mkdtempSync(path.join(os.tmpdir(), 'otolith-report-'));
    const report = path.join(tmp, 'report.html');
    const out = execFileSync(binary, ['eval', '--scenario', 'step-brake', '--algorithm', 'classical,optimal',
      '--report', report, '--json'], { encoding: 'utf8', timeout: 60000 });
    json = JSON.parse(out);
    browser = await launch();
    page = await browser.newPage({ viewport: { width: 1300, height: 900 } });
    await page.goto('file://' + report, { waitUntil: 'load' });
    await page.waitForFunction(() => window.reportCharts && window.reportCharts.length === 12);
  });

  after(async () => {
    if (browser) await browser.close().catch(() => {});
    if (tmp) fs.rmSync(tmp, { recursive: true, force: true });
  });

  test('one colour per algorithm across sections; black only for the car', async () => {
    const charts = await page.evaluate(() => window.reportCharts.map((c) => ({ section: c.section, title: c.title, unit: c.unit,
      series: c.u.series.slice(1).map((s) => ({ label: s.label, stroke: typeof s.stroke === 'function' ? s.stroke(c.u, 1) : s.stroke })),
      t: c.u.series[0].label, xLabel: c.u.axes[0].label })));
    const colour = {};
    for (const c of charts) {
      assert.equal(c.t, 't [s]', `${c.title}: the hover legend labels time`);
      assert.match(c.xLabel, /time/);
      for (const s of c.series) {
        if (s.label === 'min' || s.label === 'max') continue;
        if (s.label === 'car') { assert.equal(s.stroke, '#222', `${c.title}: the car is black`); continue; }
        assert.notEqual(s.stroke, '#222', `${c.title}: ${s.label} is not the car's black`);
        colour[s.label] = colour[s.label] || s.stroke;
        assert.equal(s.stroke, colour[s.label], `${c.title}: ${s.label} keeps its colour`);
      }
    }
    assert.deepEqual(Object.keys(colour).sort(), ['classical', 'optimal']);
    assert.notEqual(colour.classical, colour.optimal);
    const commands = charts.filter((c) => c.section === 'commands');
    assert.equal(commands.length, 6);
    assert.ok(commands.every((c) => c.series.some((s) => s.label === 'classical')));
  });

  test('felt rotation in deg/s, from eval\'s rad/s', async () => {
    const rot = await page.evaluate(() => window.reportCharts.filter((c) => c.section === 'felt-rotation').map((c) => c.unit));
    assert.deepEqual(rot, ['deg/s', 'deg/s', 'deg/s']);
    const text = await page.textContent('#scores');
    assert.ok(!text.includes('rad/s'), 'no rad/s left in the table');
    const rmse = json.results[0].channels.w_x.rmse * 180 / Math.PI;
    const row = await page.evaluate(() => [...document.querySelectorAll('#scores tr')].find((r) => /w_x RMSE \[deg\/s\]/.test(r.textContent)).cells[1].textContent);
    assert.ok(Math.abs(Number(row) - rmse) <= 0.0005 + 1e-9, `w_x RMSE ${row} deg/s vs ${rmse}`);
  });

  test('false cues next to the felt score: the specific-force and rotation totals of eval --json', async () => {
    const cells = await page.evaluate(() => [...[...document.querySelectorAll('#scores tr')]
      .find((r) => /false cues: specific force \/ rotation/.test(r.textContent)).cells].slice(1).map((c) => c.textContent));
    assert.equal(cells.length, json.results.length);
    for (const [i, r] of json.results.entries()) {
      const by = r.false_cues_by_channel;
      assert.equal(r.false_cues_specific_force, by.f_x + by.f_y + by.f_z, `${r.algorithm}: the force total`);
      assert.equal(r.false_cues_rotation, by.w_x + by.w_y + by.w_z, `${r.algorithm}: the rotation total`);
      assert.equal(cells[i], `${r.false_cues_specific_force} / ${r.false_cues_rotation}`, r.algorithm);
    }
    assert.ok(json.results.some((r) => r.false_cues_specific_force > 0), 'the step brake makes force false cues to show');
  });

  test('false cues while engaging: the ENGAGING counts of eval --json, by kind', async () => {
    const cells = await page.evaluate(() => [...[...document.querySelectorAll('#scores tr')]
      .find((r) => /false cues while engaging/.test(r.textContent)).cells].slice(1).map((c) => c.textContent));
    assert.equal(cells.length, json.results.length);
    for (const [i, r] of json.results.entries()) {
      const by = r.false_cues_engaging_by_channel;
      assert.equal(cells[i], `${by.f_x + by.f_y + by.f_z} / ${by.w_x + by.w_y + by.w_z}`, r.algorithm);
    }
  });

  test('a delay at the search bound is flagged, a measured one is not', async () => {
    const edges = [];
    for (const [i, r] of json.results.entries()) for (const [ch, m] of Object.entries(r.channels)) edges.push({ i, ch, edge: m.delay_at_window_edge === true });
    const cells = await page.evaluate(() => [...document.querySelectorAll('#scores tr')].filter((r) => /delay \[s\]/.test(r.textContent))
      .map((r) => ({ ch: r.cells[0].textContent.split(' ')[0], cells: [...r.cells].slice(1).map((c) => !!c.querySelector('.edge')) })));
    for (const e of edges) {
      const row = cells.find((c) => c.ch === e.ch);
      assert.equal(row.cells[e.i], e.edge, `${e.ch} of result ${e.i}`);
    }
    await page.screenshot({ path: path.join(screenshotsDir, 'eval-report.png'), fullPage: false });
  });
});
