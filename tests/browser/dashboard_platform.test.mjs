// The platform as it moves (issue 12, expected 5): the three.js view of platform.kinematics, whose
// legs must have the lengths the server's own inverse kinematics gives (status `legs.length`), and
// the signed usage of each position limit with its headroom and the session peak as numbers. The
// cold load over a throttled link (issue 28: what arrives before the mode and the first chart, and
// in which order), zero axe-core violations in both themes with text alternatives for the charts
// and the 3-D view, and the wall/operator view readable from 3 m. Also measures the page's weight,
// its load times and its CPU cost in Chromium at the stream's 25 frames/s (printed as measurements,
// never asserted; what is asserted there is a count: every chart redrawn once per three frames), and
// that a chart out of view is not redrawn until it is back.
//
//   OTOLITH_BINARY=build/otolith OTOLITH_WEB_MODULES=build/web/node_modules OTOLITH_SOURCE_DIR=$PWD \
//   node --test tests/browser/dashboard_platform.test.mjs
// (inside a network namespace: docs/guide/development.md#testing-recipes)
import { describe, test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { skipReason, poll, pickSlot, Server, launch, openPage, shot, artifacts, webModules } from './harness.mjs';

const skip = skipReason();

describe('dashboard: 3-D platform and limit usage', { skip, timeout: 260000 }, () => {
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
    // The camera orbits: a drag on the view turns it about the rig; a double-click puts it back.
    const cam0 = await page.evaluate(() => window.otolith.view3d.camera());
    const box = await (await page.$('#view3d canvas')).boundingBox();
    await page.mouse.move(box.x + box.width * 0.5, box.y + box.height * 0.5);
    await page.mouse.down();
    await page.mouse.move(box.x + box.width * 0.8, box.y + box.height * 0.4, { steps: 6 });
    await page.mouse.up();
    const cam1 = await page.evaluate(() => ({ p: window.otolith.view3d.camera(), orbits: window.otolith.view3d.orbits }));
    const moved = Math.hypot(...cam1.p.map((v, i) => v - cam0[i]));
    assert.ok(cam1.orbits > 0 && moved > 0.1, `the camera moved ${moved} m (${cam1.orbits} changes)`);
    const r0 = Math.hypot(...cam0), r1 = Math.hypot(...cam1.p);
    await page.dblclick('#view3d canvas');
    const cam2 = await page.evaluate(() => window.otolith.view3d.camera());
    assert.ok(Math.hypot(...cam2.map((v, i) => v - cam0[i])) < 1e-9, `back to the first view: ${cam2} vs ${cam0} (${r0}, ${r1})`);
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
      await shot(wall, 'dashboard-wide.png');
    } finally {
      await wall.close();
    }
  });

  test('the wall/operator view (?view=wall): mode, algorithm, headroom and input in type readable from 3 m; switchable', async () => {
    const { page: wall } = await openPage(browser, server.base + '/?view=wall', { width: 1920, height: 1080 });
    try {
      await wall.waitForFunction(() => window.otolithFrames > 10 && document.body.dataset.conn === 'live', null, { timeout: 15000 });
      await wall.waitForTimeout(300);
      const w = await wall.evaluate(() => {
        const f = window.otolith.last;
        const el = (id) => document.getElementById(id);
        const shown = (e) => !!e && e.getClientRects().length > 0 && getComputedStyle(e).visibility !== 'hidden';
        const texts = [...document.querySelectorAll('#wall .wall-mode, #wall .wall-label, #wall .wall-value')].filter(shown)
          .map((e) => ({ text: e.textContent, px: parseFloat(getComputedStyle(e).fontSize) }));
        return { mode: el('wall-mode').textContent, frameMode: f.mode, algorithm: el('wall-algorithm').textContent, frameAlg: f.algorithm,
          headroom: el('wall-headroom').textContent, input: el('wall-input').textContent, texts, main: shown(document.querySelector('main')),
          scroll: document.documentElement.scrollWidth };
      });
      assert.equal(w.main, false, 'the full page is out of the way');
      assert.ok(['PARKED', 'ENGAGING', 'ACTIVE', 'PARKING', 'FAULT'].includes(w.mode), w.mode);
      assert.equal(w.algorithm, w.frameAlg);
      assert.match(w.headroom, /^\d+ % (x|y|z|roll|pitch|yaw|leg \d)$/);
      assert.match(w.input, /^\d+ ms · \d+ Hz$/);
      assert.ok(w.scroll <= 1920, `no sideways scroll (${w.scroll})`);
      // Every text's height (its font size) seen from 3 m: at least 15 arcmin (96 CSS px per inch).
      const arcmin = (px) => (2 * Math.atan((px * 25.4 / 96) / 2 / 3000) * 180 / Math.PI) * 60;
      assert.equal(w.texts.length, 9, JSON.stringify(w.texts));
      for (const t of w.texts) assert.ok(arcmin(t.px) >= 15, `"${t.text}": ${t.px} px is ${arcmin(t.px).toFixed(1)} arcmin at 3 m`);
      await shot(wall, 'dashboard-wall.png');
      // The header's button leaves it, and the address follows (shareable).
      await wall.click('#wall-toggle');
      assert.equal(await wall.evaluate(() => [location.search, document.querySelector('main').getClientRects().length > 0].join()), ',true');
      await wall.keyboard.press('w');
      assert.equal(await wall.evaluate(() => location.search), '?view=wall');
    } finally {
      await wall.close();
    }
  });

  test('accessibility: zero axe-core violations in both themes (the wall view too); text alternatives for the charts and the 3-D view', async () => {
    const axe = fs.readFileSync(path.join(webModules, 'axe-core/axe.min.js'), 'utf8');
    const run = async (p) => {
      await p.addScriptTag({ content: axe });
      return p.evaluate(async () => (await window.axe.run(document, { resultTypes: ['violations'] })).violations
        .map((v) => `${v.id} (${v.impact}): ${v.nodes.slice(0, 5).map((n) => n.target.join(' ') + ' ' + ((n.any[0] || {}).message || '')).join(' | ')}`));
    };
    for (const scheme of ['light', 'dark']) {
      const { page: p } = await openPage(browser, server.base, { width: 1366, height: 768 }, { colorScheme: scheme });
      try {
        await p.waitForFunction(() => window.otolithFrames > 30 && document.querySelector('#sessions tbody tr[data-session]') &&
          document.querySelector('#config-table tbody tr[data-param]'), null, { timeout: 20000 });
        await p.waitForTimeout(2500);   // the descriptions are refreshed every 2 s
        assert.deepEqual(await run(p), [], `${scheme}: axe violations`);
        const alt = await p.evaluate(() => ({
          charts: [...document.querySelectorAll('.charts-panel .chart')].map((c) => ({ role: c.getAttribute('role'), label: c.getAttribute('aria-label'),
            desc: (document.getElementById(c.getAttribute('aria-describedby')) || {}).textContent })),
          view3d: document.getElementById('view3d').getAttribute('aria-label'), views: document.getElementById('platform-view').getAttribute('aria-label'),
          role3d: document.getElementById('view3d').getAttribute('role'),
          // the pose of the frame the description was written from (it is refreshed every second)
          y: (() => { const t = Number(document.getElementById('view3d').dataset.t); const b = window.otolith.buf;
            const i = b.t.indexOf(t); return i >= 0 ? b.pose[1][i] : null; })() }));
        assert.equal(alt.charts.length, 12);
        for (const c of alt.charts) {
          assert.equal(c.role, 'figure');
          assert.match(c.label, /^(Felt specific force|Felt angular velocity|Motion command) /);
          assert.match(c.desc, c.label.startsWith('Motion') ? /command -?\d+\.\d+ (m|deg) .*limits/ : /car -?\d+\.\d+ .*platform -?\d+\.\d+ .*threshold ±\d/);
        }
        assert.equal(alt.role3d, 'img');
        // The pose in the text alternative is that of the frame it describes (to its rounding).
        const y = Number(/y (-?\d+\.\d) cm/.exec(alt.view3d)[1]);
        assert.ok(alt.y !== null && Math.abs(y - alt.y * 100) <= 0.051, `${alt.view3d} vs y = ${alt.y} m in that frame`);
        assert.match(alt.view3d, /legs \d\.\d{3} to \d\.\d{3} m long/);
        assert.match(alt.views, /^Side, rear and top views .* roll -?\d+\.\d°/);
        if (scheme === 'dark') {
          await p.click('#wall-toggle');
          await p.waitForTimeout(300);
          assert.deepEqual(await run(p), [], 'wall view (dark): axe violations');
        }
      } finally {
        await p.close();
      }
    }
  });

  test('measurement and structure: the cold load at 10 and 2 Mbit/s — compressed, the mode and the first chart before the 3-D view is fetched', async (t) => {
    const timings = {};
    for (const mbit of [10, 2]) {
      const context = await browser.newContext({ viewport: { width: 1366, height: 768 } });
      const p = await context.newPage();
      try {
        // When the page first shows a mode, first draws a live chart and first draws the 3-D view.
        await p.addInitScript(() => {
          const marks = (window.__load = {});
          const tick = () => {
            const m = document.getElementById('mode');
            if (!marks.mode && m && /^(PARKED|ENGAGING|ACTIVE|PARKING|FAULT)$/.test(m.textContent)) marks.mode = performance.now();
            const o = window.otolith;
            if (!marks.chart && o && o.charts && o.charts.length && o.charts[0].u && o.charts[0].u.data[0].length > 1) marks.chart = performance.now();
            if (!marks.view3d && o && o.view3d && o.view3d.frames > 0) marks.view3d = performance.now();
            if (!(marks.mode && marks.chart && marks.view3d)) requestAnimationFrame(tick);
          };
          requestAnimationFrame(tick);
        });
        const cdp = await context.newCDPSession(p);
        await cdp.send('Network.enable');
        await cdp.send('Network.setCacheDisabled', { cacheDisabled: true });
        await cdp.send('Network.emulateNetworkConditions', { offline: false, latency: 20,
          downloadThroughput: (mbit * 1e6) / 8, uploadThroughput: (mbit * 1e6) / 8 });
        const encodings = {};
        cdp.on('Network.responseReceived', (e) => {
          const h = Object.fromEntries(Object.entries(e.response.headers).map(([k, v]) => [k.toLowerCase(), v]));
          encodings[new URL(e.response.url).pathname] = h['content-encoding'] || 'identity';
        });
        await p.goto(server.base + '/', { waitUntil: 'load', timeout: 60000 });
        await p.waitForFunction(() => window.__load.mode && window.__load.chart && window.__load.view3d, null, { timeout: 60000 });
        const r = await p.evaluate(() => ({ marks: window.__load, nav: performance.getEntriesByType('navigation')[0].transferSize,
          resources: performance.getEntriesByType('resource').map((e) => ({ path: new URL(e.name).pathname, start: e.startTime,
            end: e.responseEnd, bytes: e.transferSize })) }));
        const view3d = r.resources.find((e) => e.path === '/view3d.js');
        const before = r.nav + r.resources.filter((e) => e.end <= r.marks.chart).reduce((a, e) => a + e.bytes, 0);
        timings[mbit + ' Mbit/s'] = { mode_ms: Math.round(r.marks.mode), first_chart_ms: Math.round(r.marks.chart),
          view3d_ms: Math.round(r.marks.view3d), bytes_before_first_chart: before,
          bytes_total: r.nav + r.resources.reduce((a, e) => a + e.bytes, 0), encodings };
        // The structure that makes it fast: the page's files compressed; only the live page's
        // code (tens of kB) before the first chart; three.js fetched after the first chart.
        for (const f of ['/', '/app.js', '/style.css', '/view3d.js']) assert.equal(encodings[f], 'br', `${f} compressed (${encodings[f]})`);
        assert.ok(view3d && view3d.start > r.marks.chart && view3d.start > r.marks.mode,
          `the 3-D view is fetched after the mode and the first chart (${JSON.stringify({ view3d, marks: r.marks })})`);
        assert.ok(before < 150000, `${before} bytes before the first chart`);
      } finally {
        await context.close();
      }
    }
    t.diagnostic('cold load: ' + JSON.stringify(timings));
    console.log('# dashboard cold load: ' + JSON.stringify(timings));
    fs.mkdirSync(artifacts, { recursive: true });
    fs.writeFileSync(path.join(artifacts, 'dashboard-load.json'), JSON.stringify(timings, null, 1));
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
    // CPU time of the renderers and the GPU process (software GL renders there): TaskDuration is the
    // main thread's busy wall time, which a loaded machine stretches by preempting it.
    const sys = await browser.newBrowserCDPSession();
    const cpu = async () => {
      const out = { renderer: 0, gpu: 0 };
      for (const p of (await sys.send('SystemInfo.getProcessInfo')).processInfo) {
        if (p.type === 'renderer') out.renderer += p.cpuTime;
        if (p.type === 'GPU') out.gpu += p.cpuTime;
      }
      return out;
    };
    // Every chart's redraws, counted.
    await page.evaluate(() => {
      window.__draws = window.otolith.charts.map(() => 0);
      window.otolith.charts.forEach((c, i) => c.u.hooks.draw.push(() => { window.__draws[i]++; }));
    });
    const f0 = await page.evaluate(() => window.otolithFrames);
    const d0 = await page.evaluate(() => window.__draws.slice());
    const c0 = await cpu();
    const a = await metric();
    await page.waitForTimeout(10000);
    const b = await metric();
    const c1 = await cpu();
    const f1 = await page.evaluate(() => window.otolithFrames);
    const d1 = await page.evaluate(() => window.__draws.slice());
    const load = fs.readFileSync('/proc/loadavg', 'utf8').split(' ').slice(0, 3).map(Number);
    const wall = b.Timestamp - a.Timestamp;
    const draws = d1.map((v, i) => v - d0[i]);
    const out = {
      page_bytes: bytes, by_url: byUrl,
      frames_per_s: (f1 - f0) / wall,
      task_s_per_s: (b.TaskDuration - a.TaskDuration) / wall,
      script_s_per_s: (b.ScriptDuration - a.ScriptDuration) / wall,
      layout_s_per_s: (b.LayoutDuration - a.LayoutDuration) / wall,
      renderer_cpu_core: (c1.renderer - c0.renderer) / wall,
      gpu_cpu_core: (c1.gpu - c0.gpu) / wall,
      chart_redraws_per_s_min: Math.min(...draws) / wall,
      js_heap_mb: b.JSHeapUsedSize / 1e6,
      load_average: load,
    };
    fs.mkdirSync(artifacts, { recursive: true });
    fs.writeFileSync(path.join(artifacts, 'dashboard-cost.json'), JSON.stringify(out, null, 1));
    console.log('# dashboard cost: ' + JSON.stringify(out));
    assert.ok(out.frames_per_s > 15, `frames arrive (${out.frames_per_s}/s)`);
    // The page draws every second frame (main.js): every chart (all twelve are within reach of the
    // 1366×768 view) is redrawn at least once for every three frames received, a count.
    const frames = f1 - f0;
    draws.forEach((n, i) => assert.ok(n >= Math.floor(frames / 3), `chart ${i} redrawn ${n} times for ${frames} frames`));
    assert.deepEqual(errors, []);
  });

  test('a chart out of view is not redrawn, and is drawn at once when it is back in view', async () => {
    await page.evaluate(() => {
      window.__seen = window.otolith.charts.map(() => 0);
      window.__drawnAt = window.otolith.charts.map(() => null);   // the newest frame's t at the chart's last redraw
      window.otolith.charts.forEach((c, i) => c.u.hooks.draw.push(() => { window.__seen[i]++; window.__drawnAt[i] = window.otolith.buf.t.at(-1); }));
      window.scrollTo(0, document.documentElement.scrollHeight);
    });
    await page.waitForTimeout(500);   // the IntersectionObserver reports
    const away = await page.evaluate(() => window.otolith.charts.map((c) => {
      const r = c.el.getBoundingClientRect();
      return r.bottom < -200 || r.top > window.innerHeight + 200;
    }));
    assert.ok(away.filter((x) => x).length >= 3, `charts out of view at the bottom of the page: ${away}`);
    const f0 = await page.evaluate(() => window.otolithFrames);
    const d0 = await page.evaluate(() => window.__seen.slice());
    await page.waitForFunction((f) => window.otolithFrames >= f + 50, f0, { timeout: 15000 });
    const d1 = await page.evaluate(() => window.__seen.slice());
    away.forEach((out, i) => {
      if (out) assert.equal(d1[i] - d0[i], 0, `chart ${i} out of view, redrawn`);
      else assert.ok(d1[i] - d0[i] >= 10, `chart ${i} in view, redrawn ${d1[i] - d0[i]} times for 50 frames`);
    });
    // Its data are kept (the live history's columns), and drawn as soon as it is back.
    const i = away.indexOf(true);
    const back = await page.evaluate((k) => {
      const c = window.otolith.charts[k];
      const stale = window.__drawnAt[k];
      window.scrollTo(0, 0);
      return { stale, kept: c.data[0].at(-1), t: window.otolith.buf.t.at(-1) };
    }, i);
    assert.equal(back.kept, back.t, 'the chart\'s data are the live history\'s');
    assert.ok(back.t - back.stale >= 1.5, `the chart out of view kept its old picture (${back.stale} vs ${back.t})`);
    await poll('the chart back in view drawn with the newest frames', 5000, () =>
      page.evaluate(({ k, t }) => window.__drawnAt[k] >= t, { k: i, t: back.t }));
    assert.deepEqual(errors, []);
  });
});
