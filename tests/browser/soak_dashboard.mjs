// The dashboard's cost over a long run, in the real Chromium against `otolith serve --demo`: the
// page's CPU (CDP TaskDuration per second of wall time, and the renderers' and GPU process's CPU
// time), its JS heap after a forced GC every minute (flat, or growing by how much per minute), and
// how often every live chart is redrawn.
// A measurement, not a test (ctest does not run it):
//
//   OTOLITH_BINARY=build/otolith OTOLITH_WEB_MODULES=build/web/node_modules OTOLITH_SOURCE_DIR=$PWD \
//   node tests/browser/soak_dashboard.mjs MINUTES [3d|no3d]     (inside a network namespace, docs/guide/development.md#testing-recipes)
import fs from 'node:fs';
import { pickSlot, Server, launch, openPage, skipReason } from './harness.mjs';

const minutes = Number(process.argv[2] || 10);
const with3d = process.argv[3] !== 'no3d';
if (skipReason()) { console.error(skipReason()); process.exit(2); }
const server = new Server(await pickSlot([219, 224], [18350, 18351]));
await server.start();
const browser = await launch();
try {
  const { page } = await openPage(browser, server.base, { width: 1366, height: 768 });
  await page.waitForFunction(() => window.otolithFrames > 25 && window.otolith.charts.length === 12, null, { timeout: 30000 });
  if (!with3d) await page.evaluate(() => { if (window.otolith.view3d) window.otolith.view3d.off = true; });
  // Count the redraws of every live chart.
  await page.evaluate(() => {
    window.__draws = window.otolith.charts.map(() => 0);
    window.otolith.charts.forEach((c, i) => c.u.hooks.draw.push(() => { window.__draws[i]++; }));
  });
  const cdp = await page.context().newCDPSession(page);
  await cdp.send('Performance.enable');
  await cdp.send('HeapProfiler.enable');
  const metrics = async () => Object.fromEntries((await cdp.send('Performance.getMetrics')).metrics.map((m) => [m.name, m.value]));
  // CPU time of the renderers and the GPU process (TaskDuration is the main thread's busy wall time).
  const sys = await browser.newBrowserCDPSession();
  const cpu = async () => (await sys.send('SystemInfo.getProcessInfo')).processInfo
    .filter((p) => p.type === 'renderer' || p.type === 'GPU').reduce((a, p) => a + p.cpuTime, 0);
  const heap = async () => { await cdp.send('HeapProfiler.collectGarbage'); return (await metrics()).JSHeapUsedSize / 1e6; };
  const samples = [];
  let m0 = await metrics();
  let p0 = await cpu();
  let d0 = await page.evaluate(() => window.__draws.slice());
  const start = Date.now();
  samples.push({ min: 0, heap_mb: await heap() });
  for (let k = 1; k <= minutes; k++) {
    await new Promise((r) => setTimeout(r, 60000));
    const m1 = await metrics();
    const p1 = await cpu();
    const d1 = await page.evaluate(() => window.__draws.slice());
    const wall = m1.Timestamp - m0.Timestamp;
    const draws = d1.map((v, i) => (v - d0[i]) / wall);
    samples.push({ min: k, heap_mb: +(await heap()).toFixed(2), cpu_core: +((m1.TaskDuration - m0.TaskDuration) / wall).toFixed(3),
      script_core: +((m1.ScriptDuration - m0.ScriptDuration) / wall).toFixed(3),
      process_cpu_core: +((p1 - p0) / wall).toFixed(3), load: fs.readFileSync('/proc/loadavg', 'utf8').split(' ')[0],
      redraws_per_s_min: +Math.min(...draws).toFixed(2), redraws_per_s_max: +Math.max(...draws).toFixed(2),
      frames: await page.evaluate(() => window.otolithFrames) });
    console.log(JSON.stringify(samples[samples.length - 1]));
    m0 = await metrics();
    p0 = await cpu();
    d0 = await page.evaluate(() => window.__draws.slice());
  }
  // Least-squares slope of the heap over the minutes after the first (the history fills in 3 min).
  const tail = samples.filter((s) => s.min >= Math.min(4, minutes));
  const n = tail.length, mx = tail.reduce((a, s) => a + s.min, 0) / n, my = tail.reduce((a, s) => a + s.heap_mb, 0) / n;
  const slope = tail.reduce((a, s) => a + (s.min - mx) * (s.heap_mb - my), 0) / Math.max(1e-9, tail.reduce((a, s) => a + (s.min - mx) ** 2, 0));
  console.log(JSON.stringify({ minutes, with3d, heap_slope_mb_per_min: +slope.toFixed(4), heap_first: samples[0].heap_mb,
    heap_last: samples.at(-1).heap_mb, wall_s: (Date.now() - start) / 1000 }));
} finally {
  await browser.close();
  await server.stop();
  server.cleanup();
}
