// The platform as it moves (issue 12, expected 5): the three.js view of platform.kinematics, whose
// legs must have the lengths the server's own inverse kinematics gives (status `legs.length`), and
// the signed usage of each position limit with its headroom and the session peak as numbers. Also
// measures the page's weight and its CPU cost in Chromium at the stream's 25 frames/s (printed as
// a measurement, never asserted).
//
//   OTOLITH_BINARY=build/otolith OTOLITH_WEB_MODULES=build/web/node_modules OTOLITH_SOURCE_DIR=$PWD \
//   node --test tests/browser/dashboard_platform.test.mjs
// (inside a network namespace: docs/guide/development.md#testing-recipes)
import { describe, test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { skipReason, poll, pickSlot, Server, launch, openPage, shot, artifacts } from './harness.mjs';

const skip = skipReason();

describe('dashboard: 3-D platform and limit usage', { skip, timeout: 120000 }, () => {
  let server = null;
  let browser = null;
  let page = null;
  let errors = [];
  let bytes = 0;
  const byUrl = {};

  before(async () => {
    const slot = await pickSlot([217, 218], [18347, 18348]);
    server = new Server(slot);
    await server.start();
    browser = await launch();
    ({ page, errors } = await openPage(browser, server.base, { width: 1366, height: 768 }));
    // The page's weight: every response body of a fresh load (cache off).
    const cdp = await page.context().newCDPSession(page);
    await cdp.send('Network.enable');
    await cdp.send('Network.setCacheDisabled', { cacheDisabled: true });
    const urls = {};
    cdp.on('Network.responseReceived', (e) => { urls[e.requestId] = e.response.url; });
    cdp.on('Network.loadingFinished', (e) => {
      bytes += e.encodedDataLength;
      const u = new URL(urls[e.requestId] || 'http://x/?').pathname;
      byUrl[u] = (byUrl[u] || 0) + e.encodedDataLength;
    });
    await page.reload({ waitUntil: 'load' });
    await page.waitForFunction(() => window.otolithFrames > 10 && document.body.dataset.conn === 'live', null, { timeout: 20000 });
    page.cdp = cdp;
  });

  after(async () => {
    if (browser) await browser.close().catch(() => {});
    if (server) { await server.stop(); server.cleanup(); }
  });

  test('the 3-D view draws the legs of platform.kinematics with the server\'s leg lengths', async () => {
    const ready = await page.waitForFunction(() => window.otolith.view3d && (window.otolith.view3d.frames > 5 || window.otolith.view3d.error),
      null, { timeout: 20000 });
    assert.ok(ready);
    const err = await page.evaluate(() => window.otolith.view3d.error);
    assert.equal(err, null, 'WebGL is available in this Chromium');
    await poll('the platform away from neutral', 30000, () => page.evaluate(() =>
      Math.abs(window.otolith.last.command.pose[1]) > 0.02), 200);
    // The page's legs (its own transform of the joints) against the frame's legs (server IK).
    // Both from the frame the view last drew.
    const r = await page.evaluate(() => ({ page: window.otolith.view3d.legLengths, server: window.otolith.view3d.frameLegs }));
    for (let i = 0; i < 6; i++) assert.ok(Math.abs(r.page[i] - r.server[i]) < 1e-9, `leg ${i + 1}: ${r.page[i]} vs ${r.server[i]}`);
    // The legs differ from each other (a moved platform), so the comparison is not trivially true.
    assert.ok(Math.max(...r.server) - Math.min(...r.server) > 0.005, `leg lengths ${r.server}`);
    // Something was drawn: the canvas is not one flat colour.
    const distinct = await page.evaluate(() => {
      const c = document.querySelector('#view3d canvas');
      const g = document.createElement('canvas');
      g.width = 64; g.height = 32;
      const x = g.getContext('2d');
      x.drawImage(c, 0, 0, 64, 32);
      const d = x.getImageData(0, 0, 64, 32).data;
      const s = new Set();
      for (let i = 0; i < d.length; i += 4) s.add((d[i] >> 4) + ',' + (d[i + 1] >> 4) + ',' + (d[i + 2] >> 4));
      return s.size;
    });
    assert.ok(distinct > 8, `${distinct} colours in the 3-D view`);
    const el = await page.$('.side .panel');
    await el.screenshot({ path: path.join(process.env.OTOLITH_SCREENSHOTS || artifacts, 'dashboard-3d.png') });
  });

  test('signed usage per position limit, with headroom and session peak, as numbers', async () => {
    const got = await page.evaluate(() => {
      const f = window.otolith.usageFrame;
      const rows = [...document.querySelectorAll('#position-usage tbody tr')].map((tr) => ({
        dof: tr.dataset.dof, used: tr.querySelector('.used').textContent, head: tr.querySelector('.head').textContent,
        peak: tr.querySelector('.peak').textContent, lim: tr.querySelector('.lim').textContent }));
      return { rows, pose: f.command.pose, peak: f.peak_usage.position, limits: window.otolith.config.limits };
    });
    const pitch = got.rows.find((r) => r.dof === 'pitch');
    // The default rig's pitch limits: −23° / +25° (config/otolith.yaml).
    assert.equal(pitch.lim, '[-23.0°, 25.0°]');
    for (const [i, dof] of ['x', 'y', 'z', 'roll', 'pitch', 'yaw'].entries()) {
      const l = got.limits[dof], q = got.pose[i], row = got.rows[i];
      const used = q >= 0 ? q / l.max : q / -l.min;
      const k = i >= 3 ? 180 / Math.PI : 100;
      assert.ok(Math.abs(Number(row.used.replace(/[+ %]/g, '')) - used * 100) <= 0.51, `${dof}: ${row.used} vs ${used * 100}`);
      const head = (q >= 0 ? l.max - q : q - l.min) * k;
      assert.ok(Math.abs(parseFloat(row.head) - head) <= 0.051, `${dof} headroom ${row.head} vs ${head}`);
      assert.ok(Math.abs(parseFloat(row.peak) - got.peak[i] * 100) <= 0.51, `${dof} peak ${row.peak} vs ${got.peak[i]}`);
      if (Math.abs(used) > 0.005) assert.equal(row.used.startsWith('-'), q < 0, `${dof}: the sign of ${row.used}`);
    }
  });

  test('a wall display (2560 px): six command charts in a row, taller charts, no sideways scroll', async () => {
    const { page: wall } = await openPage(browser, server.base, { width: 2560, height: 1440 });
    try {
      await wall.waitForFunction(() => window.otolithFrames > 10, null, { timeout: 15000 });
      const m = await wall.evaluate(() => {
        const tops = [...document.querySelectorAll('#charts-command .chart')].map((e) => Math.round(e.getBoundingClientRect().top));
        return { tops, doc: document.documentElement.scrollWidth, h: window.otolith.charts[0].u.height };
      });
      assert.equal(new Set(m.tops).size, 1, `command charts in one row: ${m.tops}`);
      assert.ok(m.doc <= 2560, `no sideways scroll (${m.doc})`);
      assert.ok(m.h > 170, `taller charts (${m.h})`);
      await wall.waitForTimeout(800);
      await shot(wall, 'dashboard-wall.png');
    } finally {
      await wall.close();
    }
  });

  test('dark mode follows prefers-color-scheme', async () => {
    const { page: dark } = await openPage(browser, server.base, { width: 1366, height: 768 }, { colorScheme: 'dark' });
    try {
      await dark.waitForFunction(() => window.otolithFrames > 10, null, { timeout: 15000 });
      const c = await dark.evaluate(() => ({ bg: getComputedStyle(document.body).backgroundColor,
        panel: getComputedStyle(document.querySelector('.panel')).backgroundColor,
        car: window.otolith.charts[0].u.series[1].stroke() }));
      const lum = (rgb) => { const [r, g, b] = rgb.match(/\d+/g).map(Number); return 0.2126 * r + 0.7152 * g + 0.0722 * b; };
      assert.ok(lum(c.bg) < 40 && lum(c.panel) < 60, `dark backgrounds ${c.bg}, ${c.panel}`);
      assert.equal(c.car, '#e4e7eb', 'the car\'s line is light on dark');
      await dark.waitForTimeout(1000);
      await shot(dark, 'dashboard-dark.png');
    } finally {
      await dark.close();
    }
  });

  test('measurement: page weight and CPU at 25 frames/s', async () => {
    const cdp = page.cdp;
    await cdp.send('Performance.enable');
    const metric = async () => Object.fromEntries((await cdp.send('Performance.getMetrics')).metrics.map((m) => [m.name, m.value]));
    const f0 = await page.evaluate(() => window.otolithFrames);
    const a = await metric();
    await page.waitForTimeout(10000);
    const b = await metric();
    const f1 = await page.evaluate(() => window.otolithFrames);
    const wall = b.Timestamp - a.Timestamp;
    const out = {
      page_bytes: bytes, by_url: byUrl,
      frames_per_s: (f1 - f0) / wall,
      task_s_per_s: (b.TaskDuration - a.TaskDuration) / wall,
      script_s_per_s: (b.ScriptDuration - a.ScriptDuration) / wall,
      layout_s_per_s: (b.LayoutDuration - a.LayoutDuration) / wall,
      js_heap_mb: b.JSHeapUsedSize / 1e6,
    };
    fs.mkdirSync(artifacts, { recursive: true });
    fs.writeFileSync(path.join(artifacts, 'dashboard-cost.json'), JSON.stringify(out, null, 1));
    console.log('# dashboard cost: ' + JSON.stringify(out));
    assert.ok(out.frames_per_s > 15, `frames arrive (${out.frames_per_s}/s)`);
    assert.deepEqual(errors, []);
  });
});
