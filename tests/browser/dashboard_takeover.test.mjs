// A takeover of the vehicle input is loud on the dashboard (issue 26 item 7), through the real
// binary and two real DDS publishers: `otolith sim` A drives the platform; A stops, the server
// parks; `otolith sim` B starts, and the shipped policy (dds.publisher_takeover: when_parked)
// follows it. Before: no INPUT TAKEN OVER badge, no takeover banner. After: both, naming B (the
// one followed now), A (the one it replaced) and the policy, as the server's status does; and the
// event in the log. Then A again, alongside B (the 2ND PUBLISHER badge), park, and the operator's
// POST /api/input/follow: the badge and banner say "chosen by an operator".
//
//   OTOLITH_BINARY=build/otolith OTOLITH_WEB_MODULES=build/web/node_modules OTOLITH_SOURCE_DIR=$PWD \
//   node --test tests/browser/dashboard_takeover.test.mjs
// (inside a network namespace: docs/guide/development.md#testing-recipes)
import { describe, test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawn } from 'node:child_process';
import path from 'node:path';
import { skipReason, binary, poll, pickSlot, Server, launch, openPage, shot } from './harness.mjs';

const skip = skipReason();

// `otolith sim` on the server's domain, at 100 Hz, looping until it is stopped.
function sim(server) {
  const p = spawn(path.resolve(binary), ['sim', '--scenario', 'slalom', '--loop', '--rate', '100',
    '--domain', String(server.domain), '--config', server.config], { stdio: ['ignore', 'pipe', 'pipe'] });
  p.output = '';
  p.stdout.on('data', (c) => { p.output = (p.output + c).slice(-4000); });
  p.stderr.on('data', (c) => { p.output = (p.output + c).slice(-4000); });
  p.exited = new Promise((resolve) => p.once('exit', resolve));
  return p;
}
async function stopSim(p) {
  if (!p || p.exitCode !== null || p.signalCode !== null) return;
  p.kill('SIGTERM');
  const killer = setTimeout(() => p.kill('SIGKILL'), 10000);
  await p.exited;
  clearTimeout(killer);
}

// What the page shows of the takeover: the badge (visible or not, its text and title) and the
// takeover banner's text (null: none).
const shown = (page) => page.evaluate(() => {
  const badge = document.getElementById('takeover-badge');
  const banner = document.querySelector('#banner .banner-item[data-kind="takeover"]');
  return { visible: !badge.hidden && badge.getClientRects().length > 0, text: badge.textContent, title: badge.title,
    banner: banner ? banner.textContent : null };
});

describe('dashboard: a takeover of the vehicle input', { skip, timeout: 240000 }, () => {
  let server = null;
  let browser = null;
  let page = null;
  let errors = [];
  let a = null;
  let b = null;

  before(async () => {
    const slot = await pickSlot([190, 191], [18490, 18491]);
    server = new Server({ ...slot, scenario: null });
    await server.start();
    browser = await launch();
    ({ page, errors } = await openPage(browser, server.base, { width: 1366, height: 768 }));
    await page.waitForFunction(() => window.otolithFrames > 5 && document.body.dataset.conn === 'live', null, { timeout: 20000 });
  });

  after(async () => {
    await stopSim(a);
    await stopSim(b);
    if (browser) await browser.close().catch(() => {});
    if (server) { await server.stop(); server.cleanup(); }
  });

  test('one publisher followed: no takeover badge, no takeover banner', async () => {
    a = sim(server);
    await page.waitForFunction(() => document.body.dataset.mode === 'ACTIVE', null, { timeout: 40000 });
    const status = await server.getJson('/api/status');
    assert.equal(status.input.takeover_policy, 'when_parked');
    assert.equal(status.input.last_takeover, null, JSON.stringify(status.input));
    assert.match(status.input.publisher, /^[0-9a-f]{16}$/);
    await page.waitForTimeout(1000);   // a few more frames drawn
    const before = await shown(page);
    assert.equal(before.visible, false, JSON.stringify(before));
    assert.equal(before.banner, null, JSON.stringify(before));
  });

  test('a second publisher followed after the first stopped: the badge and the banner say so, with both ids and the policy', async () => {
    const first = (await server.getJson('/api/status')).input.publisher;
    await stopSim(a);
    await poll('PARKED after the first publisher stopped', 60000, async () => (await server.getJson('/api/status')).mode === 'PARKED');
    assert.equal((await shown(page)).visible, false, 'no takeover yet: only silence');
    b = sim(server);
    const lt = await poll('the server following the second publisher', 30000, async () => (await server.getJson('/api/status')).input.last_takeover);
    assert.equal(lt.from, first);
    assert.notEqual(lt.to, first);
    assert.equal(lt.by, 'policy');
    const after = await poll('the badge on the page', 10000, async () => { const s = await shown(page); return s.visible && s.banner ? s : null; });
    assert.equal(after.text, 'INPUT TAKEN OVER');
    assert.match(after.title, new RegExp(`^Following ${lt.to} for \\d+ s \\(was ${first}; by the takeover policy when_parked\\)$`));
    assert.match(after.banner, new RegExp(`^INPUT TAKEN OVER \\d+ s ago: following ${lt.to} \\(was ${first}\\), by the takeover policy when_parked\\.$`));
    assert.match(await page.textContent('#events'), new RegExp(`vehicle input taken over: following ${lt.to} \\(was ${first}\\), by the takeover policy when_parked`));
    // The new publisher drives again (auto_engage): the badge stays while it does.
    await page.waitForFunction(() => document.body.dataset.mode === 'ACTIVE', null, { timeout: 40000 });
    assert.equal((await shown(page)).visible, true);
    await shot(page, 'dashboard-takeover.png');
  });

  test('the operator follows the other publisher again: the badge and the banner say it was chosen by an operator', async () => {
    const followed = (await server.getJson('/api/status')).input.publisher;
    a = sim(server);   // a publisher alongside the followed one: ignored, and shown as such
    const other = await poll('the second publisher in the status', 30000, async () => {
      const input = (await server.getJson('/api/status')).input;
      return input.foreign_publisher === true && input.last_foreign_publisher !== followed ? input.last_foreign_publisher : null;
    });
    await page.waitForFunction(() => !document.getElementById('foreign-badge').hidden, null, { timeout: 10000 });
    assert.equal((await server.post('/api/park')).status, 200);
    await poll('PARKED', 60000, async () => (await server.getJson('/api/status')).mode === 'PARKED');
    const chosen = await server.post('/api/input/follow', { publisher: other });
    assert.equal(chosen.status, 202, chosen.body);
    const lt = await poll('the operator\'s takeover in the status', 10000, async () => {
      const t = (await server.getJson('/api/status')).input.last_takeover;
      return t && t.by === 'operator' && t.to === other ? t : null;
    });
    assert.equal(lt.from, followed);
    const after = await poll('the page showing it', 10000, async () => {
      const s = await shown(page);
      return s.visible && s.banner && s.banner.includes(other) ? s : null;
    });
    assert.match(after.title, new RegExp(`^Following ${other} for \\d+ s \\(was ${followed}; chosen by an operator\\)$`));
    assert.match(after.banner, new RegExp(`^INPUT TAKEN OVER \\d+ s ago: following ${other} \\(was ${followed}\\), chosen by an operator\\.$`));
    assert.match(await page.textContent('#events'), new RegExp(`vehicle input taken over: following ${other} \\(was ${followed}\\), chosen by an operator`));
    assert.deepEqual(errors.filter((e) => !/status of 429/.test(e.text)), []);
  });
});
