// A false cue provoked by a crafted drive (issue 12, expected 3). The drive: at rest for 4 s, then
// f_x steps to +2.5 m/s² (0.2 s ramps) for 4 s, then rest to 20 s; nothing else moves. Under the
// classical washout the surge is sustained by tilt coordination (≈ 8° of pitch, g·sin 8° ≈ 1.36
// m/s² felt forward); when the car stops accelerating its felt f_x falls below the otolith threshold
// (0.17 m/s²) and then goes negative (the otoliths' after-effect), while the tilt may only come back
// at the canal-guarded rate (under 0.8 × 3.6 °/s), so the platform keeps being felt forward for
// about 2 s: a false f_x cue, first "felt where the car is not", then "opposite". `otolith eval
// --csv` of the same file (the evaluator, separate code from the page's live detector) must find
// it; the live run plays the CSV through `otolith sim --csv` into the real server, whose recorded
// session (every tick's felt signals) must show the same event, and the page's shading must be
// where the session's rows put it. Times are relative to the car's own threshold crossing at the step.
//
//   OTOLITH_BINARY=build/otolith OTOLITH_WEB_MODULES=build/web/node_modules OTOLITH_SOURCE_DIR=$PWD \
//   node --test tests/browser/dashboard_falsecue.test.mjs
// (inside a network namespace: docs/guide/development.md#testing-recipes)
import { describe, test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawn } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';
import { skipReason, binary, pickSlot, poll, Server, launch, openPage, shot, parseFeltCsv } from './harness.mjs';

const skip = skipReason();
const TH = [0.17, 0.17, 0.28, ...[3.0, 3.6, 2.6].map((d) => (d * Math.PI) / 180)];   // docs/design/vestibular.md#perception-thresholds
const RATE = 100, END_S = 20;
const ramp = (t, a, b) => (t <= a ? 0 : t >= b ? 1 : (t - a) / (b - a));
const driveFx = (t) => 2.5 * (ramp(t, 4.0, 4.2) - ramp(t, 8.0, 8.2));

function run(args) {
  return new Promise((resolve, reject) => {
    const p = spawn(path.resolve(binary), args, { stdio: ['ignore', 'pipe', 'pipe'] });
    let out = '';
    p.stdout.on('data', (c) => { out += c; });
    p.stderr.on('data', (c) => { out += c; });
    p.once('exit', (code) => (code === 0 ? resolve(out) : reject(new Error(`otolith ${args[0]} exited ${code}:\n${out}`))));
  });
}

const falseCue = (car, plat, th) => Math.abs(plat) > th && (Math.abs(car) <= th || (car > 0) !== (plat > 0));
function runsOf(t, flags) {   // [[t_first, t_last], …] of consecutive flagged samples
  const runs = [];
  flags.forEach((f, i) => {
    if (!f) return;
    if (i > 0 && flags[i - 1] && runs.length) runs[runs.length - 1][1] = t[i];
    else runs.push([t[i], t[i]]);
  });
  return runs;
}

describe('dashboard: a false cue provoked by a crafted drive', { skip, timeout: 240000 }, () => {
  let server = null;
  let browser = null;
  let page = null;
  let errors = [];
  let csv = '';
  let expected = null;   // from the evaluator: {cross, runs[6]}

  before(async () => {
    const slot = await pickSlot([227, 228], [18444, 18445]);
    server = new Server({ ...slot, scenario: null });
    csv = path.join(server.tmp, 'step.csv');
    const lines = ['t,f_x,f_y,f_z,w_x,w_y,w_z'];
    for (let k = 0; k <= END_S * RATE; k++) lines.push(`${(k / RATE).toFixed(2)},${driveFx(k / RATE).toFixed(6)},0,-9.81,0,0,0`);
    fs.writeFileSync(csv, lines.join('\n') + '\n');
    // The evaluator on the same file and configuration, every sample (the live detector has no window).
    const samples = path.join(server.tmp, 'eval-samples.csv');
    await run(['eval', '--csv', csv, '--algorithm', 'classical', '--config', server.config, '--window', 'all', '--samples-out', samples]);
    const { t, felt } = parseFeltCsv(fs.readFileSync(samples, 'utf8'));
    const car = felt.slice(0, 6), plat = felt.slice(6);
    const cross = t[car[0].findIndex((v) => v > TH[0])];
    expected = { cross, runs: TH.map((th, ch) => runsOf(t, t.map((_, i) => falseCue(car[ch][i], plat[ch][i], th)))) };
    // What the drive was crafted for: one false f_x cue after the step ends, none on the other channels.
    assert.equal(expected.runs[0].length, 1, `evaluator's f_x false cues ${JSON.stringify(expected.runs[0])}`);
    const [a, b] = expected.runs[0][0];
    assert.ok(a > 8.2 && b - a > 1.0, `the false cue follows the step's end: ${a}–${b} s`);
    for (let ch = 1; ch < 6; ch++) assert.deepEqual(expected.runs[ch], [], `evaluator: no false cue on channel ${ch}`);

    await server.start();
    browser = await launch();
    ({ page, errors } = await openPage(browser, server.base, { width: 1366, height: 768 }));
    await page.waitForFunction(() => window.otolithFrames > 10 && document.body.dataset.conn === 'live', null, { timeout: 20000 });
    await page.selectOption('#window', '30');
  });

  after(async () => {
    if (browser) await browser.close().catch(() => {});
    if (server) { await server.stop(); server.cleanup(); }
  });

  test('the false-cue shading appears on the f_x chart where the evaluator puts it, and nowhere else', async (t) => {
    const known = new Set((await server.getJson('/api/sessions')).map((x) => x.id));
    await run(['sim', '--csv', csv, '--domain', String(server.domain), '--config', server.config]);
    await page.waitForTimeout(1000);
    await page.click('#pause');
    const view = await page.evaluate(() => window.otolith.charts.filter((c) => c.kind !== 'command').map((c) => ({
      kind: c.kind, index: c.index, t: c.data[0], car: c.data[1], cue: c.data[c.data.length - 1] })));
    const fx = view.find((c) => c.kind === 'force' && c.index === 0);

    // What the server cued, every tick: the session it recorded of this run (closed once it parks,
    // 1 s after the sim's last sample). The sim plays the file in real time; on a loaded machine a
    // stall holds a sample for a while and the server cues a slightly different drive than the
    // evaluator's, so the page is held to the server's own felt signals and the evaluator, on the
    // file, to the same event within a looser bound.
    const session = await poll('the run\'s session to close', 30000, async () =>
      (await server.getJson('/api/sessions')).find((x) => !known.has(x.id) && !x.recording));
    const text = await (await fetch(`${server.base}/api/sessions/${encodeURIComponent(session.id)}/samples.csv`,
      { signal: AbortSignal.timeout(5000) })).text();
    const recorded = parseFeltCsv(text);
    const st = recorded.t;
    const active = recorded.mode.map((m) => m === 'ACTIVE');
    const sCar = recorded.felt.slice(0, 6), sPlat = recorded.felt.slice(6);
    const sCross = st[sCar[0].findIndex((v) => v > TH[0])];
    const sRuns = TH.map((th, ch) => runsOf(st, st.map((_, i) => active[i] && falseCue(sCar[ch][i], sPlat[ch][i], th))));
    const firstActive = st[active.indexOf(true)], lastActive = st[active.lastIndexOf(true)];
    t.diagnostic(`server: ${JSON.stringify(sRuns[0].map((r) => r.map((v) => +(v - sCross + expected.cross).toFixed(3))))}, ` +
      `evaluator: ${JSON.stringify(expected.runs[0])} (s of the drive)`);
    assert.equal(sRuns[0].length, 1, `the server: one false f_x cue, at ${JSON.stringify(sRuns[0])}`);
    for (let ch = 1; ch < 6; ch++) assert.deepEqual(sRuns[ch], [], `the server: no false cue on channel ${ch}`);
    // The same event as the evaluator's: 1 s of slack for what a stalled replay may shift.
    const [sa, sb] = sRuns[0][0].map((v) => v - sCross + expected.cross);
    assert.ok(Math.abs(sa - expected.runs[0][0][0]) <= 1.0 && Math.abs(sb - expected.runs[0][0][1]) <= 1.0,
      `the server's false cue ${sa.toFixed(2)}–${sb.toFixed(2)} s, the evaluator's ${expected.runs[0][0].map((v) => v.toFixed(2)).join('–')} s`);

    // The step on the page's axis: the car's felt f_x crossing its threshold (frames at 25/s).
    const i0 = fx.car.findIndex((v) => v > TH[0]);
    assert.ok(i0 > 0, 'the step reached the page');
    const offset = fx.t[i0] - sCross;   // page time = session time + offset
    const drive = [offset + firstActive, offset + lastActive];   // the run while ACTIVE (after its engage fade)
    const [ea, eb] = sRuns[0][0].map((v) => v + offset);
    const inDrive = (t) => t >= drive[0] && t <= drive[1];
    for (const c of view) {
      const runs = runsOf(c.t, c.cue.map((v, i) => v === 1 && inDrive(c.t[i])));
      if (c === fx) {
        t.diagnostic(`page: ${JSON.stringify(runs.map((r) => r.map((v) => +(v - offset - sCross + expected.cross).toFixed(3))))} (s of the drive)`);
        assert.equal(runs.length, 1, `one false f_x cue, at ${JSON.stringify(runs)} (server: ${ea.toFixed(2)}–${eb.toFixed(2)})`);
        // 25 frames/s on the page: its run may start and end up to a frame later; 0.25 s of slack.
        assert.ok(Math.abs(runs[0][0] - ea) <= 0.25, `starts at ${runs[0][0].toFixed(2)}, server ${ea.toFixed(2)}`);
        assert.ok(Math.abs(runs[0][1] - eb) <= 0.25, `ends at ${runs[0][1].toFixed(2)}, server ${eb.toFixed(2)}`);
      } else {
        assert.deepEqual(runs, [], `no false cue on ${c.kind}[${c.index}]`);
      }
    }
    // Drawn: the shaded band's tint in the middle of the run on the f_x chart, and none on f_y there.
    const tint = await page.evaluate(([mid]) => {
      const at = (c) => {
        const x = Math.round(c.u.valToPos(mid, 'x', true));
        const px = c.u.ctx.getImageData(x, Math.round(c.u.bbox.top + 3), 1, 1).data;
        return [px[0], px[1], px[2]];
      };
      const charts = window.otolith.charts;
      return { fx: at(charts.find((c) => c.kind === 'force' && c.index === 0)), fy: at(charts.find((c) => c.kind === 'force' && c.index === 1)) };
    }, [(ea + eb) / 2]);
    assert.ok(tint.fx[0] > tint.fx[1] + 15 && tint.fx[0] > tint.fx[2] + 15, `f_x: reddish band ${tint.fx}`);
    assert.ok(!(tint.fy[0] > tint.fy[1] + 15 && tint.fy[0] > tint.fy[2] + 15), `f_y: no band ${tint.fy}`);
    await shot(page, 'dashboard-false-cue-step.png');
    await page.click('#pause');
    assert.deepEqual(errors.filter((e) => !/status of 429/.test(e.text)), []);
  });

  // Failed before compare.js's carMotion sampled a uniform grid: the step 0.41 s apart (3.66 s in
  // A, 4.07 s in B), the decimation drifting with the loop's jitter.
  test('the same drive under another algorithm compares as the same motion, aligned by the car\'s motion', async () => {
    const sessions = async () => (await server.getJson('/api/sessions')).filter((x) => !x.recording);
    const first = (await sessions()).at(-1);
    assert.ok(first, 'the first run\'s session');
    assert.equal((await server.post('/api/algorithm', { name: 'optimal' })).status, 200);
    await run(['sim', '--csv', csv, '--domain', String(server.domain), '--config', server.config]);
    const second = await poll('the second run\'s session to close', 30000, async () =>
      (await sessions()).find((x) => x.id !== first.id && x.algorithms.includes('optimal')));
    // Where the car's felt f_x crosses its threshold (the step) in each session's own time.
    const crossing = async (id) => {
      const c = parseFeltCsv(await (await fetch(`${server.base}/api/sessions/${encodeURIComponent(id)}/samples.csv`)).text());
      return c.t[c.felt[0].findIndex((v) => v > TH[0])];
    };
    const [ta, tb] = [await crossing(first.id), await crossing(second.id)];
    for (const id of [first.id, second.id]) await page.check(`#sessions input.compare-pick[data-session="${id}"]`, { timeout: 15000 });
    await page.click('#compare-sessions');
    await page.waitForFunction(() => document.querySelectorAll('#compare-charts .uplot').length === 6, null, { timeout: 15000 });
    const warning = await page.$eval('#compare-warning', (e) => ({ same: e.dataset.same, text: e.textContent }));
    assert.equal(warning.same, 'true', warning.text);
    assert.match(warning.text, /^Same motion/);
    const c = await page.evaluate(() => ({ align: window.otolith.compare.align, origins: window.otolith.compare.origins, a: window.otolith.compare.a }));
    assert.equal(c.align, 'motion');
    const [oa, ob] = c.a === first.id ? c.origins : [c.origins[1], c.origins[0]];
    // The step at the same place of the shared axis (10 Hz alignment steps: 0.15 s of slack).
    assert.ok(Math.abs((ta - oa) - (tb - ob)) <= 0.15, `the step at ${(ta - oa).toFixed(2)} s (A) and ${(tb - ob).toFixed(2)} s (B)`);
    assert.deepEqual(errors.filter((e) => !/status of 429/.test(e.text)), []);
  });
});
