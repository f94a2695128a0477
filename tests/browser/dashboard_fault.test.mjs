// The FAULT banner (issue 12, broken today 1 / expected 2), provoked through the real binary:
// OTOLITH_FAILPOINT=step:SECONDS (server/serve/cueing_server.hpp) makes the control step throw once
// at the first ACTIVE tick after SECONDS, as an algorithm's update that threw would; the loop catches
// it and the engine goes to FAULT, returns to neutral and holds there until Engage.
//
//   OTOLITH_BINARY=build/otolith OTOLITH_WEB_MODULES=build/web/node_modules OTOLITH_SOURCE_DIR=$PWD \
//   node --test tests/browser/dashboard_fault.test.mjs
// (inside a network namespace: docs/guide/development.md#testing-recipes)
import { describe, test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { skipReason, poll, pickSlot, Server, launch, openPage, shot } from './harness.mjs';

const skip = skipReason();
const REASON = 'the control step threw an exception';   // CueingServer's loop, fail_safe()

describe('dashboard: FAULT', { skip, timeout: 150000 }, () => {
  let server = null;
  let browser = null;
  let page = null;
  let errors = [];

  before(async () => {
    const slot = await pickSlot([226, 228], [18442, 18443]);
    server = new Server({ ...slot, env: { OTOLITH_FAILPOINT: 'step:15' } });
    await server.start();
    browser = await launch();
    ({ page, errors } = await openPage(browser, server.base, { width: 1366, height: 768 }));
  });

  after(async () => {
    if (browser) await browser.close().catch(() => {});
    if (server) { await server.stop(); server.cleanup(); }
  });

  test('a throwing control step: the FAULT banner with its reason, the event in the log, Engage offered and Park not', async () => {
    // The demo engages by itself; the failpoint fires at its first ACTIVE tick from 15 s on (after the page has seen ACTIVE).
    await page.waitForFunction(() => document.body.dataset.mode === 'ACTIVE', null, { timeout: 30000 });
    await page.waitForFunction(() => document.body.dataset.mode === 'FAULT', null, { timeout: 30000 });
    const status = await server.getJson('/api/status');
    assert.equal(status.mode, 'FAULT');
    assert.equal(status.fault, REASON, 'the server\'s own reason');
    // (the banners are redrawn with the header, a few times a second)
    await page.waitForSelector('#banner .banner-item[data-kind="fault"]', { timeout: 5000 });
    const banner = await page.$$eval('#banner .banner-item', (e) => e.map((x) => ({ kind: x.dataset.kind, text: x.textContent })));
    const fault = banner.find((b) => b.kind === 'fault');
    assert.ok(fault, `a FAULT banner among ${JSON.stringify(banner)}`);
    assert.equal(fault.text.startsWith('FAULT: ' + REASON), true, fault.text);
    assert.equal(await page.isHidden('#banner'), false);
    assert.equal(await page.textContent('#mode'), 'FAULT');
    assert.match(await page.textContent('#events'), new RegExp('ACTIVE → FAULT: ' + REASON));
    // The banner says "Engage to recover": Engage is offered; Park has nothing to do (the engine
    // ignores it in FAULT: the platform is already returning to neutral and stays there).
    assert.equal(await page.isDisabled('#engage'), false, 'Engage offered in FAULT');
    assert.equal(await page.evaluate(() => document.getElementById('engage').classList.contains('primary')), true);
    assert.equal(await page.isDisabled('#park'), true, 'Park disabled in FAULT');
    assert.match(await page.getAttribute('#park', 'title'), /FAULT/);
  });

  test('once the server is back at neutral the page still says FAULT, with the platform at neutral', async () => {
    await poll('the platform at neutral', 30000, async () => {
      const s = await server.getJson('/api/status');
      return s.mode === 'FAULT' && s.command.pose.every((v) => v === 0) && s.command.velocity.every((v) => v === 0);
    });
    const shown = await poll('the page showing neutral', 10000, () => page.evaluate(() => {
      const f = window.otolith.usageFrame;
      if (!f || f.mode !== 'FAULT' || !f.command.pose.every((v) => v === 0)) return null;
      return { mode: document.getElementById('mode').textContent,
        banner: [...document.querySelectorAll('#banner .banner-item')].map((x) => x.dataset.kind),
        used: [...document.querySelectorAll('#position-usage tbody tr .used')].map((x) => x.textContent),
        engage: document.getElementById('engage').disabled, park: document.getElementById('park').disabled };
    }));
    assert.equal(shown.mode, 'FAULT', 'FAULT is not PARKED: only Engage leaves it');
    assert.ok(shown.banner.includes('fault'));
    assert.equal(shown.used.length, 6);
    for (const u of shown.used) assert.equal(Number(u.replace(/[+ %]/g, '')), 0, `usage at neutral: ${shown.used}`);
    assert.deepEqual([shown.engage, shown.park], [false, true]);
    await shot(page, 'dashboard-fault.png');
  });

  test('Engage recovers: ENGAGING then ACTIVE, the banner gone', async () => {
    await page.click('#engage');
    await page.waitForFunction(() => document.body.dataset.mode === 'ACTIVE', null, { timeout: 30000 });
    assert.equal((await server.getJson('/api/status')).fault, '');
    assert.equal(await page.$$eval('#banner .banner-item[data-kind="fault"]', (e) => e.length), 0);
    assert.match(await page.textContent('#events'), /FAULT → ENGAGING \(engage requested from this page\)/);
    assert.equal(await page.isDisabled('#park'), false);
    assert.deepEqual(errors.filter((e) => !/status of 429/.test(e.text)), []);
  });
});
