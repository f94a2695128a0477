// The live dashboard in a real browser against the real server running its demo.
//
//   OTOLITH_BINARY=build/otolith OTOLITH_WEB_MODULES=build/web/node_modules \
//   OTOLITH_SOURCE_DIR=$PWD OTOLITH_ARTIFACTS=/tmp/dash node --test tests/browser/dashboard.test.mjs
//
// Run it in a network namespace of its own (docs/guide/development.md#testing-recipes): nothing
// leaves loopback anyway, the DDS profile is loopback-only and the domain is picked per run.
import { describe, test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { createRequire } from 'node:module';
import fs from 'node:fs';
import path from 'node:path';

import { CHROMIUM, CHROMIUM_ARGS, webModules, artifacts, skipReason, sleep, poll, pickSlot, Server } from './harness.mjs';

const skip = skipReason();

describe('dashboard in a real browser', { skip, timeout: 115000 }, () => {
  let server = null;
  let browser = null;
  let page = null;
  let base = '';
  let screenshotTaken = false;
  const consoleErrors = [];      // {text, url}
  let expectedRejections = 0;    // 400s this test provokes on purpose (Chromium logs each one)

  async function getJson(p) {
    const r = await fetch(base + p, { signal: AbortSignal.timeout(3000) });
    if (!r.ok) throw new Error(`GET ${p}: HTTP ${r.status}: ${await r.text()}`);
    return r.json();
  }
  async function status() { return getJson('/api/status'); }
  async function waitForMode(mode, timeoutMs) {
    return poll(`mode ${mode}`, timeoutMs, async () => (await status()).mode === mode);
  }
  function unexpectedConsoleErrors() {
    let allowed = expectedRejections;
    return consoleErrors.filter((e) => {
      if (allowed > 0 && /status of 400/.test(e.text) && /\/api\/config/.test(e.url)) { allowed--; return false; }
      // A switch within a second of the previous one is answered 429 and the page sends it again
      // (the browser logs the 429 itself); the round-trip assertions check that it then went through.
      if (/status of 429/.test(e.text) && /\/api\/(config|algorithm)$/.test(e.url)) return false;
      return true;
    });
  }
  async function screenshot() {
    fs.mkdirSync(artifacts, { recursive: true });
    await page.evaluate(() => window.scrollTo(0, 0));   // the sticky header belongs at the top
    await page.screenshot({ path: path.join(artifacts, 'dashboard.png'), fullPage: true, timeout: 15000 });
    screenshotTaken = true;
  }

  before(async () => {
    const first = process.pid % 10;
    const domains = Array.from({ length: 10 }, (_, k) => 80 + ((first + k) % 10));
    const { domain, port } = await pickSlot(domains, domains.map((d) => 18080 + d));
    server = new Server({ domain, port });
    await server.start();
    base = server.base;

    const require = createRequire(import.meta.url);
    const { chromium } = require(path.join(webModules, 'playwright-core'));
    browser = await chromium.launch({ executablePath: CHROMIUM, args: CHROMIUM_ARGS, headless: true, timeout: 30000 });
    page = await browser.newPage({ viewport: { width: 1600, height: 1000 } });
    page.setDefaultTimeout(15000);
    page.on('console', (m) => {
      if (m.type() === 'error') consoleErrors.push({ text: m.text(), url: (m.location() || {}).url || '' });
    });
    page.on('pageerror', (e) => consoleErrors.push({ text: 'pageerror: ' + e.message, url: '' }));
    await page.goto(base + '/', { waitUntil: 'load', timeout: 20000 });
  });

  after(async () => {
    try {
      if (page && !screenshotTaken) await screenshot().catch(() => {});
      if (browser) await browser.close().catch(() => {});
    } finally {
      if (server) {
        await server.stop();
        server.cleanup();
      }
    }
  });

  test('loads without errors and the live charts receive frames', async () => {
    await page.waitForFunction(() => window.otolithFrames > 20, null, { timeout: 20000 });
    const charts = await page.evaluate(() => document.querySelectorAll('.uplot').length);
    assert.ok(charts >= 12, `${charts} uPlot charts`);
    await page.waitForFunction(() => document.querySelector('#connection').classList.contains('conn-open'),
      null, { timeout: 5000 });
    // The algorithm list and the configuration have arrived.
    await page.waitForFunction(() => document.querySelectorAll('#algorithm option').length >= 2, null, { timeout: 10000 });
    await page.waitForSelector('#config-table tbody tr[data-param]', { timeout: 10000 });
    const mode = await page.textContent('#mode');
    assert.match(mode, /^(PARKED|ENGAGING|ACTIVE|PARKING|FAULT)$/);
    assert.deepEqual(unexpectedConsoleErrors(), []);
  });

  test('switching the algorithm in the page switches it on the server', async () => {
    await page.selectOption('select#algorithm', 'optimal');
    await poll('GET /api/algorithms to report optimal', 10000,
      async () => (await getJson('/api/algorithms')).active === 'optimal');
    await page.waitForSelector('#config-table[data-algorithm="optimal"]', { timeout: 10000 });
    assert.equal(await page.inputValue('select#algorithm'), 'optimal');
  });

  test('a configuration edit round-trips, and a rejected one shows the server\'s reason', async () => {
    const config = await getJson('/api/config');
    const alg = config.algorithm || 'optimal';
    assert.equal(alg, 'optimal', 'GET /api/config names the active algorithm');
    const params = config.parameters[alg];
    assert.ok(Array.isArray(params) && params.length > 0, `${alg} has parameters`);
    const numeric = params.filter((p) => (p.type === 'number' || p.type === 'vector') &&
      typeof (Array.isArray(p.value) ? p.value[0] : p.value) === 'number');
    assert.ok(numeric.length > 0, `${alg} has a numeric parameter`);
    const boundAt = (b, i) => (Array.isArray(b) ? b[i] : b);
    const inside = (p, v) => (typeof boundAt(p.min, 0) !== 'number' || v > boundAt(p.min, 0)) &&
      (typeof boundAt(p.max, 0) !== 'number' || v < boundAt(p.max, 0));
    const round = (v) => Number(v.toPrecision(6));
    const input = (p) => `#config-table input[data-param="${p.name}"][data-index="0"]`;

    // Out of bounds first: the server refuses and the page says which field and why.
    const bounded = numeric.find((p) => typeof boundAt(p.max, 0) === 'number');
    if (bounded) {
      const tooBig = boundAt(bounded.max, 0) * 10 + 1;
      await page.fill(input(bounded), String(tooBig));
      expectedRejections++;
      await page.click('#save-config');
      await page.waitForSelector('#config-message.message-error', { timeout: 10000 });
      const text = await page.textContent('#config-message');
      assert.ok(text.includes(bounded.name), `the refusal names the field: "${text}"`);
      const after = (await getJson('/api/config')).parameters[alg].find((p) => p.name === bounded.name);
      assert.deepEqual(after.value, bounded.value, 'nothing changed on a refusal');
      await page.click('#reset-config');
    }

    // Then a small change inside the bounds. A cross-field rule may still refuse one parameter:
    // then the next one is tried.
    let saved = null;
    for (const p of numeric.slice(0, 4)) {
      const v0 = Array.isArray(p.value) ? p.value[0] : p.value;
      const candidates = v0 === 0 ? [0.01, -0.01, 0.1] : [round(v0 * 1.05), round(v0 * 0.95)];
      const v = candidates.find((c) => c !== v0 && inside(p, c));
      if (v === undefined) continue;
      await page.fill(input(p), String(v));
      await page.click('#save-config');
      await page.waitForSelector('#config-message.message-ok, #config-message.message-error', { timeout: 10000 });
      if (await page.$('#config-message.message-ok')) { saved = { p, v }; break; }
      expectedRejections++;
      await page.click('#reset-config');
    }
    assert.ok(saved, 'some parameter edit was accepted');
    const got = await poll(`GET /api/config to show ${saved.p.name} = ${saved.v}`, 10000, async () => {
      const q = (await getJson('/api/config')).parameters[alg].find((x) => x.name === saved.p.name);
      const v = Array.isArray(q.value) ? q.value[0] : q.value;
      return Math.abs(v - saved.v) <= 1e-9 * Math.max(1, Math.abs(saved.v)) ? q : null;
    });
    if (Array.isArray(saved.p.value)) {
      assert.deepEqual(got.value.slice(1), saved.p.value.slice(1), 'the other components are unchanged');
    }
    assert.equal(await page.inputValue(input(saved.p)), String(saved.v), 'the page shows the saved value');
  });

  test('a session appears after engage and park', async () => {
    await page.click('#park');
    await waitForMode('PARKED', 45000);
    const before = new Set((await getJson('/api/sessions')).map((x) => x.id));
    await page.click('#engage');
    await waitForMode('ACTIVE', 15000);
    await sleep(3000);
    assert.equal((await status()).mode, 'ACTIVE');
    await screenshot();
    await page.click('#park');
    await waitForMode('PARKED', 45000);
    const session = await poll('GET /api/sessions to list the new session', 15000, async () => {
      const list = await getJson('/api/sessions');
      assert.ok(Array.isArray(list), 'GET /api/sessions is an array');
      return list.find((x) => !before.has(x.id) && !x.recording);
    });
    assert.ok(session.samples > 0, `the session has samples (${session.samples})`);
    const row = await page.waitForSelector(`#sessions tr[data-session="${session.id}"]`, { timeout: 15000 });
    // False cues next to the felt score, the server's counts (channel-samples, as otolith eval).
    const fc = session.metrics.false_cues;
    const by = fc.by_channel;
    assert.equal(fc.specific_force, by.f_x + by.f_y + by.f_z);
    assert.equal(fc.rotation, by.w_x + by.w_y + by.w_z);
    // (the table shows them once it has listed the session closed)
    await page.waitForFunction((id) => {
      const td = document.querySelector(`#sessions tr[data-session="${id}"] td.false-cues`);
      return td && td.textContent !== '—';
    }, session.id, { timeout: 15000 });
    assert.equal(await page.$eval(`#sessions tr[data-session="${session.id}"] td.false-cues`, (td) => td.textContent),
      `${fc.specific_force} / ${fc.rotation}`);
    const href = await row.$eval('a', (a) => a.getAttribute('href'));
    assert.equal(href, `/api/sessions/${encodeURIComponent(session.id)}/samples.csv`);
    const csv = await fetch(base + href, { signal: AbortSignal.timeout(5000) });
    assert.equal(csv.status, 200, 'the download link answers');
    await csv.body.cancel();
    // The MCAP link appears once the table shows the session closed (its summary is written then).
    const mcapLink = await page.waitForSelector(`#sessions tr[data-session="${session.id}"] a.mcap`, { timeout: 15000 });
    const mcapHref = await mcapLink.getAttribute('href');
    assert.equal(mcapHref, `/api/sessions/${encodeURIComponent(session.id)}/session.mcap`);
    const mcap = new Uint8Array(await (await fetch(base + mcapHref, { signal: AbortSignal.timeout(5000) })).arrayBuffer());
    assert.deepEqual([...mcap.subarray(0, 8)], [0x89, 0x4d, 0x43, 0x41, 0x50, 0x30, 0x0d, 0x0a], 'the MCAP link gives an MCAP file');
  });

  test('no console errors during the whole run', () => {
    assert.deepEqual(unexpectedConsoleErrors(), []);
  });
});
