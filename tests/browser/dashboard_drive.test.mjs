// The dashboard's Motion controller panel and banner, through the real binaries: `otolith serve
// --demo` and an `otolith drive` sending Motion4Sim direct frames to a UDP socket of this test. The
// panel shows the drive as its DriveStatus says (via /api/status `drives`); when the socket goes
// away (the controller's port unreachable: ECONNREFUSED) the page says LINK DOWN, and when it is
// back, the drive parks from where the controller was and follows again.
//
//   OTOLITH_BINARY=build/otolith OTOLITH_WEB_MODULES=build/web/node_modules OTOLITH_SOURCE_DIR=$PWD \
//   node --test tests/browser/dashboard_drive.test.mjs      (inside a network namespace, docs/guide/development.md)
import { describe, test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import dgram from 'node:dgram';
import { spawn } from 'node:child_process';
import path from 'node:path';
import { skipReason, poll, pickSlot, Server, launch, openPage, shot, binary } from './harness.mjs';

const skip = skipReason();

function listen(port) {
  return new Promise((resolve, reject) => {
    const socket = dgram.createSocket('udp4');
    socket.frames = 0;
    socket.on('message', (m) => { if (m.length === 28 && m[0] === 255 && m[1] === 255) socket.frames++; });
    socket.once('error', reject);
    socket.bind(port, '127.0.0.1', () => resolve(socket));
  });
}

describe('dashboard: motion controller', { skip, timeout: 170000 }, () => {
  let server = null, drive = null, browser = null, page = null, errors = [], udp = null, driveOutput = '';
  let udpPort = 0;

  before(async () => {
    const slot = await pickSlot([232, 209], [18446, 18447]);
    udpPort = slot.port + 100;
    server = new Server({ ...slot, scenario: 'slalom', extraYaml: 'drive:\n  ramp_fraction: 0.5\n  rearm_s: 0.5\n' });
    await server.start();
    udp = await listen(udpPort);
    drive = spawn(path.resolve(binary), ['drive', '--protocol', 'motion4sim-direct', '--udp', `127.0.0.1:${udpPort}`,
      '--config', server.config, '--domain', String(slot.domain)], { stdio: ['ignore', 'pipe', 'pipe'] });
    const keep = (chunk) => { driveOutput = (driveOutput + chunk).slice(-20000); };
    drive.stdout.on('data', keep);
    drive.stderr.on('data', keep);
    browser = await launch();
    ({ page, errors } = await openPage(browser, server.base, { width: 1366, height: 900 }));
  });

  after(async () => {
    if (browser) await browser.close().catch(() => {});
    if (drive && drive.exitCode === null) drive.kill('SIGKILL');
    if (udp) udp.close();
    if (server) { await server.stop(); server.cleanup(); }
  });

  const row = () => page.$$eval('#drives tbody tr', (rows) => rows.map((r) => ({ cls: r.className,
    cells: [...r.cells].map((c) => c.textContent) })));

  test('the drive appears in the panel, following the server, at its rate', async () => {
    const rows = await poll('the drive following in the panel', 60000, async () => {
      const r = await row();
      return r.length === 1 && r[0].cells[1] === 'FOLLOW' ? r : null;
    }).catch((e) => { throw new Error(`${e.message}\ndrive:\n${driveOutput}`); });
    assert.match(rows[0].cells[0], new RegExp(`^motion4sim-direct · udp 127\\.0\\.0\\.1:${udpPort}$`));
    assert.match(rows[0].cells[2], /\(100\) Hz$/);
    assert.equal(rows[0].cls, '');
    const status = await server.getJson('/api/status');
    assert.equal(status.drives.length, 1);
    assert.equal(status.drives[0].link_up, true);
    assert.ok(udp.frames > 100, `frames received: ${udp.frames}`);
    await shot(page, 'dashboard-drive.png');
  });

  test('the controller unreachable: LINK DOWN in the panel and a banner; back: it parks, then follows', async () => {
    udp.close();
    udp = null;
    try {
      // The drive holds on its first failed write and marks the link down once it has tried to reopen
      // it: the banner may read "HOLD: output link lost" for a status period before LINK DOWN. Every
      // banner shown on the way must be one of the two (CI saw the first one: the assertion raced it).
      const seen = new Set();
      await poll('LINK DOWN in the banner', 20000, async () => {
        const b = await page.$$eval('#banner .banner-item[data-kind="drive"]', (e) => e.map((x) => x.textContent));
        for (const text of b) seen.add(text);
        return b.length === 1 && /^MOTION CONTROLLER LINK DOWN: /.test(b[0]) ? b : null;
      }, 50);
      for (const text of seen)
        assert.match(text, /^MOTION CONTROLLER (LINK DOWN: |HOLD: output link lost )/, [...seen].join('\n'));
      const r = await poll('LINK DOWN in the panel', 10000, async () => {
        const rows = await row();
        return rows.length === 1 && /LINK DOWN/.test(rows[0].cells[0]) ? rows : null;
      });
      assert.equal(r[0].cls, 'warn');
    } finally {
      // Back whatever the outcome: a controller left unreachable held the next test's homing for
      // minutes.
      udp = await listen(udpPort);
    }
    await poll('the drive following again', 60000, async () => {
      const s = await server.getJson('/api/status');
      return s.drives[0] && s.drives[0].link_up && s.drives[0].state === 'FOLLOW' ? s : null;
    }).catch((e) => { throw new Error(`${e.message}\ndrive:\n${driveOutput}`); });
    const s = await server.getJson('/api/status');
    assert.ok(s.drives[0].write_errors >= 1);
    assert.ok(s.drives[0].holds >= 1);
    assert.equal(s.drives[0].last_hold_reason, 'output link lost');
    assert.deepEqual(errors, []);
  });

  test('SIGTERM: the drive brings the legs home and exits 0', async () => {
    const exited = new Promise((resolve) => drive.once('exit', (code, signal) => resolve({ code, signal })));
    drive.kill('SIGTERM');
    assert.deepEqual(await exited, { code: 0, signal: null }, driveOutput);
    assert.match(driveOutput, /DONE/);
  });
});
