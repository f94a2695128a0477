// Config that persists on purpose, and the operator's markers and notes (issue 12, expected 6 and 4):
// Save/Discard next to the edited row, Save to file (the file changes only then, comments kept, a
// backup that restores), an invalid edit or a hand-broken file that leaves the file byte-identical,
// Undo, presets that fill rows without applying them; a marker on every live chart and in the event
// log of every page, kept with the session and shown again when the session is opened; note text
// escaped; the state-changing requests under the same Origin rule as the others.
//
//   OTOLITH_BINARY=build/otolith OTOLITH_WEB_MODULES=build/web/node_modules OTOLITH_SOURCE_DIR=$PWD \
//   node --test tests/browser/dashboard_config.test.mjs
// (inside a network namespace: docs/guide/development.md#testing-recipes)
import { describe, test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { skipReason, poll, pickSlot, Server, launch, openPage, shot } from './harness.mjs';

const skip = skipReason();
const MARKER_RGB = [0xb5, 0x17, 0x9e];   // EVENT_COLORS.marker in app.js
// rotation_scale is the code's default (ClassicalWashout::specs): the 'defaults' preset below must
// leave that line as it is.
const DOCUMENTED = [
  '# Parameters as the engineers documented them (the save must keep these lines).',
  'algorithm: classical',
  'algorithms:',
  '  classical:',
  '    tilt_tracking_gain_1_s: 5.0      # 1/s: keep this comment',
  '    rotation_scale: [0.5, 0.5, 0.23]  # (roll, pitch, yaw)',
  '  # the MPC as shipped',
  '  mpc:',
  '    weights_preset: custom',
  'dashboard:',
  '  alerts:',
  '    - {name: platform parking, signal: mode, above: 2.5}   # PARKING (3) or FAULT (4)',
].join('\n');

// Clicks `button` and waits for #file-message to leave its "…ing" state: {kind, text}.
async function fileAction(page, button) {
  await page.$eval('#file-message', (e) => { e.textContent = ''; e.className = 'inline-message'; });
  await page.click(button);
  const h = await page.waitForFunction(() => {
    const e = document.getElementById('file-message');
    const kind = (/message-(ok|error|warn)/.exec(e.className) || [])[1];
    return kind ? { kind: kind, text: e.textContent } : null;
  }, null, { timeout: 20000 });
  return h.jsonValue();
}

const row = (p) => `#config-table tr[data-param="${p}"]`;
const input = (p, i) => `#config-table input[data-param="${p}"][data-index="${i}"], #config-table select[data-param="${p}"]`;
const backupsIn = (dir) => fs.readdirSync(dir).filter((n) => /^otolith\.yaml\.bak-\d{8}-\d{6}(-\d+)?$/.test(n)).sort();

// Whether the marker's colour is drawn in the pixel column at server time t of every chart in `which`.
async function markerDrawn(page, which, t) {
  return page.evaluate(({ which, t, rgb }) => {
    const charts = which === 'live' ? window.otolith.charts.map((c) => c.u) : window.otolith.sessionCharts;
    return charts.map((u) => {
      if (t < u.scales.x.min || t > u.scales.x.max) return 'out of view';
      const x = Math.round(u.valToPos(t, 'x', true));
      const col = u.ctx.getImageData(x, Math.round(u.bbox.top), 1, Math.round(u.bbox.height)).data;
      for (let i = 0; i < col.length; i += 4)
        if (Math.abs(col[i] - rgb[0]) < 30 && Math.abs(col[i + 1] - rgb[1]) < 30 && Math.abs(col[i + 2] - rgb[2]) < 30) return true;
      return false;
    });
  }, { which, t, rgb: MARKER_RGB });
}

describe('dashboard: config saved to the file, markers and notes', { skip, timeout: 175000 }, () => {
  let server = null;
  let browser = null;
  let page = null;
  let errors = [];
  let original = '';
  let dir = '';

  const fileText = () => fs.readFileSync(server.config, 'utf8');
  const running = async (alg, p) => (await server.getJson('/api/config')).parameters[alg].find((x) => x.name === p).value;

  before(async () => {
    // Domains 229–231: the 240–245 this work was given are beyond Fast DDS's 232 (dds.domain refuses them).
    const slot = await pickSlot([229, 230, 231], [18420, 18421, 18422]);
    server = new Server({ ...slot, extraYaml: DOCUMENTED });
    await server.start();
    original = fileText();
    dir = path.dirname(server.config);
    browser = await launch();
    ({ page, errors } = await openPage(browser, server.base, { width: 1366, height: 900 }));
    await page.waitForFunction(() => window.otolithFrames > 10 && document.body.dataset.conn === 'live', null, { timeout: 20000 });
    await page.waitForSelector('#config-table[data-algorithm="classical"]');
  });

  after(async () => {
    if (browser) await browser.close().catch(() => {});
    if (server) { await server.stop(); server.cleanup(); }
  });

  test('each vector element is labelled by the name the parameter declares (no guessing)', async () => {
    const labels = (p) => page.$$eval(row(p) + ' .el-name', (els) => els.map((e) => e.textContent));
    // The washouts' tilt vectors are (roll, pitch) since 2026-12-24, (pitch, roll) before
    // (docs/design/classical.md#vector-order): the page takes the order from the spec.
    assert.deepEqual(await labels('tilt_rate_limit_deg_s'), ['roll', 'pitch']);
    assert.deepEqual(await labels('tilt_scale'), ['roll', 'pitch']);
    assert.deepEqual(await labels('rotation_scale'), ['roll', 'pitch', 'yaw']);
    assert.deepEqual(await labels('translation_scale'), ['x', 'y', 'z']);
  });

  test('Save/Discard sit next to the edited row; a run-time edit does not touch the file', async () => {
    assert.equal(await page.$eval(row('tilt_scale') + ' .row-actions', (e) => e.hidden), true, 'no buttons on an unedited row');
    await page.fill(input('tilt_scale', 0), '0.5');
    assert.equal(await page.$eval(row('tilt_scale') + ' .row-actions', (e) => e.hidden), false);
    // Discard puts the server's value back into that row only.
    await page.click(row('tilt_scale') + ' .row-discard');
    assert.equal(await page.$eval(input('tilt_scale', 0), (e) => e.value), '0.6');
    assert.equal(await page.$eval(row('tilt_scale'), (e) => e.classList.contains('changed')), false);
    assert.deepEqual(await running('classical', 'tilt_scale'), [0.6, 0.6]);
    // Two rows edited, one saved by its own button: that one is applied, the other stays pending.
    await page.fill(input('tilt_scale', 0), '0.5');
    await page.fill(input('tilt_tracking_gain_1_s', 0), '6');
    await page.$eval(row('tilt_scale'), (e) => e.scrollIntoView({ block: 'center' }));
    await shot(page, 'dashboard-config-row.png');
    await page.click(row('tilt_scale') + ' .row-save');
    await page.waitForSelector('#config-message.message-ok');
    assert.deepEqual(await running('classical', 'tilt_scale'), [0.5, 0.6]);
    assert.equal(await running('classical', 'tilt_tracking_gain_1_s'), 5);
    assert.equal(await page.$eval(input('tilt_tracking_gain_1_s', 0), (e) => e.value), '6', 'the other edit is still there');
    await page.click(row('tilt_tracking_gain_1_s') + ' .row-discard');
    assert.equal(fileText(), original, 'the file is unchanged by run-time edits');
    assert.deepEqual(backupsIn(dir), []);
  });

  test('an invalid edit is refused in its row and leaves the file byte-identical', async () => {
    await page.fill(input('tilt_tracking_gain_1_s', 0), '1000');   // max 100
    await page.click(row('tilt_tracking_gain_1_s') + ' .row-save');
    const err = await page.waitForSelector(row('tilt_tracking_gain_1_s') + ' .row-error:not([hidden])');
    assert.match(await err.textContent(), /tilt_tracking_gain_1_s/);
    assert.equal(await running('classical', 'tilt_tracking_gain_1_s'), 5);
    await page.click(row('tilt_tracking_gain_1_s') + ' .row-discard');
    assert.equal(fileText(), original);
  });

  test('Save to file writes the running values into the file in place, with a backup; it survives a restart', async () => {
    const m = await fileAction(page, '#save-file');
    assert.equal(m.kind, 'ok', m.text);
    assert.match(m.text, /Saved 1 value to .*otolith\.yaml/);
    // Expected text derived from the file as written: the one new line under classical, the rest kept.
    const expected = original.replace('rotation_scale: [0.5, 0.5, 0.23]  # (roll, pitch, yaw)',
      'rotation_scale: [0.5, 0.5, 0.23]  # (roll, pitch, yaw)\n    tilt_scale: {roll: 0.5, pitch: 0.6}');
    assert.notEqual(expected, original);
    assert.equal(fileText(), expected);
    const backups = backupsIn(dir);
    assert.equal(backups.length, 1);
    assert.equal(fs.readFileSync(path.join(dir, backups[0]), 'utf8'), original, 'the backup is the file before the save');
    assert.equal(await page.$$eval('#backup-select option', (o) => o.filter((x) => x.value).length), 1);
    await shot(page, 'dashboard-config-save.png');
    // The saved value is what a restarted server runs.
    await server.stop();
    await server.start();
    await page.waitForFunction(() => document.body.dataset.conn === 'live', null, { timeout: 25000 });
    await poll('the page to show the restarted server\'s value', 15000, async () =>
      (await page.$eval(input('tilt_scale', 0), (e) => e.value)) === '0.5');
    assert.deepEqual(await running('classical', 'tilt_scale'), [0.5, 0.6]);
  });

  test('Restore puts the backup back (and keeps the saved file as a backup too)', async () => {
    const saved = fileText();
    await page.waitForSelector('#restore-backup:not([disabled])');
    const m = await fileAction(page, '#restore-backup');
    assert.equal(m.kind, 'ok', m.text);
    assert.match(m.text, /^Restored otolith\.yaml\.bak-/);
    assert.equal(fileText(), original, 'the file before the save, byte for byte');
    const backups = backupsIn(dir);
    assert.equal(backups.length, 2);
    assert.ok(backups.some((b) => fs.readFileSync(path.join(dir, b), 'utf8') === saved), 'the saved file is kept');
    assert.match(m.text, /running values are unchanged/);
  });

  test('a file broken by hand since start-up is never overwritten; the error names the field', async () => {
    const broken = original.replace('tilt_tracking_gain_1_s: 5.0', 'tilt_tracking_gain_1_s: fast');
    fs.writeFileSync(server.config, broken);
    try {
      const before = backupsIn(dir);
      const m = await fileAction(page, '#save-file');
      assert.equal(m.kind, 'error', m.text);
      assert.match(m.text, /algorithms\.classical\.tilt_tracking_gain_1_s/);
      assert.equal(fileText(), broken, 'byte-identical');
      assert.deepEqual(backupsIn(dir), before, 'no backup either');
    } finally {
      fs.writeFileSync(server.config, original);
    }
  });

  test('Undo takes back the last run-time change', async () => {
    await page.fill(input('tilt_tracking_gain_1_s', 0), '7');
    await page.click(row('tilt_tracking_gain_1_s') + ' .row-save');
    await poll('the change to be applied', 10000, async () => (await running('classical', 'tilt_tracking_gain_1_s')) === 7);
    await page.waitForSelector('#undo-config:not([disabled])');
    await page.click('#undo-config');
    await poll('the undo', 10000, async () => (await running('classical', 'tilt_tracking_gain_1_s')) === 5);
    await poll('the row to show it', 5000, async () => (await page.$eval(input('tilt_tracking_gain_1_s', 0), (e) => e.value)) === '5');
    assert.equal(fileText(), original);
  });

  test('a preset fills the rows as unsaved edits; only Save applies it (the MPC\'s weights preset too)', async () => {
    await page.selectOption('#preset', 'defaults');
    // tilt_scale runs at [0.5, 0.6] (from the restarted file): the defaults preset puts 0.6 back in the row only.
    assert.equal(await page.$eval(input('tilt_scale', 0), (e) => e.value), '0.6');
    assert.equal(await page.$eval(row('tilt_scale'), (e) => e.classList.contains('changed')), true);
    assert.deepEqual(await running('classical', 'tilt_scale'), [0.5, 0.6], 'not applied yet');
    // The message counts (and names) exactly the rows it highlights.
    const said = await page.textContent('#config-message');
    const highlighted = await page.$$eval('#config-table tr.changed', (e) => e.map((x) => x.dataset.param));
    assert.ok(highlighted.includes('tilt_scale'), `highlighted: ${highlighted}`);
    assert.equal(Number((/changed (\d+) rows?/.exec(said) || [])[1]), highlighted.length, `"${said}" vs highlighted ${highlighted}`);
    await page.click('#save-config');
    await poll('the preset to be applied', 10000, async () => JSON.stringify(await running('classical', 'tilt_scale')) === '[0.6,0.6]');
    // Now every value is the default: the preset says so, and highlights nothing.
    await page.selectOption('#preset', '');
    await page.selectOption('#preset', 'defaults');
    assert.match(await page.textContent('#config-message'), /every row already holds its value/);
    assert.deepEqual(await page.$$eval('#config-table tr.changed', (e) => e.length), 0);
    // The MPC: its named weights (the thesis' Tables 4.5/4.6) as a preset of the page.
    await page.selectOption('#algorithm', 'mpc');
    await page.waitForSelector('#config-table[data-algorithm="mpc"]', { timeout: 20000 });
    await poll('the MPC presets in the selector', 5000, async () =>
      (await page.$$eval('#preset option', (o) => o.map((x) => x.value))).includes('weights_preset: platform'));
    await page.selectOption('#preset', 'weights_preset: platform');
    assert.equal(await page.$eval('#config-table select[data-param="weights_preset"]', (e) => e.value), 'platform');
    assert.equal(await running('mpc', 'weights_preset'), 'custom', 'not applied before Save');
    await page.click('#save-config');
    await poll('weights_preset applied', 15000, async () => (await running('mpc', 'weights_preset')) === 'platform');
    const m = await fileAction(page, '#save-file');
    assert.equal(m.kind, 'ok', m.text);
    assert.equal(fileText(), original.replace('    weights_preset: custom', '    weights_preset: platform'));
  });

  let markerT = null;
  const NOTE = '<img src=x onerror="window.__xss=1"> brake point';

  test('a marker appears on every live chart and in the event log of every page, as text', async () => {
    await poll('ACTIVE (a session recording)', 30000, async () => (await server.getJson('/api/status')).mode === 'ACTIVE');
    await page.fill('#marker-text', NOTE);
    await page.click('#add-marker');
    const li = await page.waitForSelector('#events li.ev-marker', { timeout: 10000 });
    assert.match(await li.textContent(), /<img src=x onerror="window.__xss=1"> brake point/);
    assert.equal(await page.$$eval('#events img', (e) => e.length), 0, 'the note is text, not markup');
    assert.equal(await page.evaluate(() => window.__xss), undefined);
    markerT = await page.evaluate(() => window.otolith.events.filter((e) => e.kind === 'marker').at(-1).t);
    assert.equal(typeof markerT, 'number');
    await page.waitForTimeout(300);
    const drawn = await markerDrawn(page, 'live', markerT);
    assert.deepEqual(drawn, drawn.map(() => true), `the marker on every live chart: ${drawn}`);
    await shot(page, 'dashboard-marker.png');
    // Another operator's page (opened after the marker) has it too, and the session's events it
    // could not have seen itself (the server's, with their reasons).
    const other = await openPage(browser, server.base, { width: 1366, height: 768 });
    const li2 = await other.page.waitForSelector('#events li.ev-marker', { timeout: 15000 });
    assert.match(await li2.textContent(), /brake point/);
    await other.page.waitForFunction(() => /ENGAGING → ACTIVE \(engage fade complete\) \(the server’s, session/.test(document.getElementById('events').textContent),
      null, { timeout: 10000 });
    await other.page.close();
    // Bounds: too long, empty.
    const long = await server.post('/api/markers', { text: 'x'.repeat(281) });
    assert.equal(long.status, 400);
    assert.match(long.body, /at most 280/);
    assert.equal((await server.post('/api/markers', { text: '  ' })).status, 400);
  });

  test('the marker is kept with the session and shown when it is opened; a note added to it survives reopening', async () => {
    await page.click('#park');
    await poll('PARKED', 40000, async () => (await server.getJson('/api/status')).mode === 'PARKED');
    const session = await poll('the closed session with the marker', 15000, async () =>
      (await server.getJson('/api/sessions')).find((s) => !s.recording && s.notes_count === 1));
    const sidecar = JSON.parse(fs.readFileSync(path.join(dir, 'sessions', session.id + '.json'), 'utf8'));
    assert.equal(sidecar.notes.length, 1);
    // The session's own events are kept with it, with their reasons and times.
    const texts = sidecar.events.map((e) => e.text);
    assert.match(texts[0], /^the session begins: ENGAGING under classical$/);
    assert.ok(texts.includes('mode ENGAGING → ACTIVE (engage fade complete)'), JSON.stringify(texts));
    assert.ok(texts.includes('mode ACTIVE → PARKING (park requested)'), JSON.stringify(texts));
    assert.equal(texts.at(-1), 'mode PARKING → PARKED (neutral reached)');
    assert.ok(sidecar.events.every((e, i) => typeof e.t_s === 'number' && (i === 0 || e.t_s >= sidecar.events[i - 1].t_s)));
    // The alert rule of the configuration file (dashboard.alerts) was raised by the park.
    assert.match(await page.textContent('#alert-rules'), /platform parking — mode > 2\.5 \(configuration file\)/);
    assert.match(await page.textContent('#events'), /platform parking: mode \(0 PARKED.*\) = 3(\.000)? above 2\.5/);
    assert.equal(sidecar.notes[0].text, NOTE);
    assert.equal(sidecar.notes[0].t_s, markerT);
    // A marker needs a recording session.
    assert.equal((await server.post('/api/markers', { text: 'late' })).status, 409);
    const open = async (p) => {
      await (await p.waitForSelector(`#sessions button.open-session[data-session="${session.id}"]`, { timeout: 15000 })).click();
      await p.waitForSelector('#session-notes li.session-note', { timeout: 15000 });
      await p.waitForFunction(() => (window.otolith.sessionCharts || []).length === 6);
    };
    await open(page);
    assert.match(await page.textContent('#session-notes'), /brake point/);
    await page.waitForFunction(() => /mode ACTIVE → PARKING \(park requested\)/.test(document.getElementById('session-events').textContent));
    assert.equal(await page.$$eval('#session-notes img', (e) => e.length), 0);
    await page.waitForTimeout(300);
    let drawn = await markerDrawn(page, 'session', markerT);
    assert.deepEqual(drawn, drawn.map(() => true), `the marker on every session chart: ${drawn}`);
    // A note on the recorded session, at a time of it.
    const t2 = Math.round((markerT - 1) * 10) / 10;
    await page.fill('#session-note-text', 'felt a late pitch here');
    await page.fill('#session-note-t', String(t2));
    await page.click('#add-session-note');
    await page.waitForSelector('#session-note-message.message-ok');
    await poll('two notes', 5000, async () => (await page.$$eval('#session-notes li.session-note', (e) => e.length)) === 2);
    await shot(page, 'dashboard-session-notes.png');
    // A new page, the session opened again: both notes and both markers are there.
    await page.reload({ waitUntil: 'load' });
    await open(page);
    await poll('two notes after reopening', 5000, async () => (await page.$$eval('#session-notes li.session-note', (e) => e.length)) === 2);
    assert.match(await page.textContent('#session-notes'), /felt a late pitch here/);
    await page.waitForTimeout(300);
    drawn = await markerDrawn(page, 'session', t2);
    assert.deepEqual(drawn, drawn.map(() => true), `the note's marker on every session chart: ${drawn}`);
    const again = JSON.parse(fs.readFileSync(path.join(dir, 'sessions', session.id + '.json'), 'utf8'));
    assert.deepEqual(again.notes.map((n) => n.text), [NOTE, 'felt a late pitch here']);
    assert.equal(again.complete, true, 'the sidecar is still a complete one');
  });

  test('the new state-changing requests obey the Origin rule; the file is untouched', async () => {
    const before = fileText();
    for (const p of ['/api/config/save', '/api/config/restore', '/api/config/undo', '/api/markers']) {
      const r = await fetch(server.base + p, { method: 'POST', headers: { Origin: 'http://evil.example', 'Content-Type': 'application/json' },
        body: JSON.stringify({ text: 'x' }) });
      assert.equal(r.status, 403, p);
    }
    assert.equal(fileText(), before);
    // Refused requests the tests provoked, and the connection refused while the server restarted.
    const unexpected = errors.filter((e) => !/status of (409|429|400)|ERR_CONNECTION_REFUSED/.test(e.text));
    assert.deepEqual(unexpected, []);
  });
});
