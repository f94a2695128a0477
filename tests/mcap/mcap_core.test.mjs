// Otolith's MCAP files read back by an independent reader: @mcap/core (Foxglove's TypeScript MCAP
// library, from npm) with McapIndexedReader (summary, chunk indexes, seeking; it checks the
// summary CRC and every chunk's CRC) and McapStreamReader (every record of the file in order).
// The files: `otolith eval --mcap-out` (with its --samples-out CSV) and a real `serve --demo`
// session downloaded over HTTP (GET /api/sessions/ID/session.mcap, next to samples.csv).
//
//   OTOLITH_BINARY=build/otolith OTOLITH_WEB_MODULES=build/web/node_modules \
//   OTOLITH_SOURCE_DIR=$PWD node --test tests/mcap/mcap_core.test.mjs
//
// Run it in a network namespace of its own (docs/guide/development.md#testing-recipes); DDS domains
// 200-204, ports 18320-18324.
import { describe, test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawn, spawnSync } from 'node:child_process';
import { createRequire } from 'node:module';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';

import { binary, sourceDir, webModules, sleep, poll, pickSlot } from '../browser/harness.mjs';

function skipReason() {
  if (!binary || !fs.existsSync(binary)) return 'OTOLITH_BINARY is not set or does not exist';
  if (!fs.existsSync(path.join(webModules, '@mcap/core'))) return '@mcap/core is not installed in ' + webModules;
  return false;
}
const skip = skipReason();
const requireWeb = skip ? null : createRequire(path.join(webModules, 'package.json'));
const { McapIndexedReader, McapStreamReader } = skip ? {} : requireWeb('@mcap/core');
const { crc32 } = skip ? {} : requireWeb('@foxglove/crc');

function readCsv(text) {
  const lines = text.trim().split('\n');
  const header = lines[0].split(',');
  return lines.slice(1).map((line) => {
    const f = line.split(',');
    assert.equal(f.length, header.length, `CSV row of ${f.length} fields: ${line}`);
    return Object.fromEntries(header.map((h, i) => [h, f[i]]));
  });
}

// Both readers over the whole file; returns what the checks need.
async function readBoth(bytes) {
  // Stream: every record, in file order, the magic at both ends, done() only after a valid footer.
  const stream = new McapStreamReader({ validateCrcs: true });
  stream.append(bytes);
  const records = [];
  for (let r; (r = stream.nextRecord());) records.push(r);
  assert.ok(stream.done(), 'the stream reader reached a valid footer and the trailing magic');
  assert.equal(stream.bytesRemaining(), 0);
  assert.equal(records[0].type, 'Header');
  assert.equal(records[records.length - 1].type, 'Footer');
  const types = new Set(records.map((r) => r.type));
  for (const t of ['Schema', 'Channel', 'Message', 'MessageIndex', 'DataEnd', 'Statistics', 'ChunkIndex', 'SummaryOffset'])
    assert.ok(types.has(t), `a ${t} record`);
  const streamMessages = records.filter((r) => r.type === 'Message');

  // Indexed: the summary (its CRC is checked by Initialize), chunk indexes, statistics.
  const readable = {
    size: async () => BigInt(bytes.length),
    read: async (offset, size) => bytes.subarray(Number(offset), Number(offset + size)),
  };
  const indexed = await McapIndexedReader.Initialize({ readable });
  assert.notEqual(indexed.footer.summaryCrc, 0, 'the summary has a CRC');
  // The data section's CRC, computed here over every byte before Data End.
  const dataEnd = records.find((r) => r.type === 'DataEnd');
  assert.equal(dataEnd.dataSectionCrc, crc32(bytes.subarray(0, Number(indexed.dataEndOffset))));
  const stats = indexed.statistics;
  assert.ok(stats, 'statistics in the summary');
  assert.equal(Number(stats.messageCount), streamMessages.length);
  assert.equal(stats.chunkCount, indexed.chunkIndexes.length);
  assert.equal(stats.channelCount, indexed.channelsById.size);
  assert.equal(stats.schemaCount, indexed.schemasById.size);
  assert.ok(indexed.chunkIndexes.length >= 2, `${indexed.chunkIndexes.length} chunks`);
  const indexedMessages = [];
  for await (const m of indexed.readMessages()) indexedMessages.push(m);
  assert.equal(indexedMessages.length, streamMessages.length);
  for (let i = 1; i < indexedMessages.length; i++)
    assert.ok(indexedMessages[i].logTime >= indexedMessages[i - 1].logTime, 'readMessages yields in log-time order');

  const byTopic = new Map();
  for (const m of streamMessages) {
    const channel = indexed.channelsById.get(m.channelId);
    assert.ok(channel, `channel ${m.channelId} is in the summary`);
    assert.equal(channel.messageEncoding, 'json');
    const schema = indexed.schemasById.get(channel.schemaId);
    assert.equal(schema.encoding, 'jsonschema');
    if (!byTopic.has(channel.topic)) byTopic.set(channel.topic, []);
    byTopic.get(channel.topic).push(m);
  }
  for (const [id, count] of stats.channelMessageCounts)
    assert.equal(Number(count), (byTopic.get(indexed.channelsById.get(id).topic) || []).length);
  // Every message is JSON with the properties its schema declares; log times increase per channel.
  const decoded = new Map();
  for (const [topic, list] of byTopic) {
    const channel = [...indexed.channelsById.values()].find((c) => c.topic === topic);
    const schema = JSON.parse(new TextDecoder().decode(indexed.schemasById.get(channel.schemaId).data));
    const keys = Object.keys(schema.properties);
    const values = list.map((m) => {
      const v = JSON.parse(new TextDecoder().decode(m.data));
      for (const k of keys) assert.ok(k in v, `${topic}: field ${k}`);
      return v;
    });
    for (let i = 1; i < list.length; i++) {
      assert.ok(list[i].logTime > list[i - 1].logTime, `${topic}: log time increases at message ${i}`);
      assert.equal(list[i].sequence, list[i - 1].sequence + 1);
    }
    decoded.set(topic, { messages: list, values });
  }
  // Seeking: a window in the middle, through the chunk indexes, gives exactly the stream's messages in it.
  const all = decoded.get('/vehicle_input').messages;
  const start = all[Math.floor(all.length / 3)].logTime, end = all[Math.floor(all.length / 2)].logTime;
  let seeked = 0;
  for await (const m of indexed.readMessages({ startTime: start, endTime: end })) {
    assert.ok(m.logTime >= start && m.logTime <= end);
    seeked++;
  }
  assert.equal(seeked, streamMessages.filter((m) => m.logTime >= start && m.logTime <= end).length);
  assert.ok(seeked > 0);
  return { indexed, decoded, streamMessages };
}

// The number of /events a run of rows should give: the first row and each change of mode or algorithm.
function expectedEvents(rows) {
  let n = 0;
  rows.forEach((r, i) => { if (i === 0 || r.mode !== rows[i - 1].mode || r.algorithm !== rows[i - 1].algorithm) n++; });
  return n;
}
function close(a, b, what) {
  assert.ok(Math.abs(a - b) <= 5e-6 * Math.abs(b) + 1e-12, `${what}: ${a} vs ${b}`);
}

describe('MCAP files read by @mcap/core', { skip, timeout: 170000 }, () => {
  let tmp = '';
  before(() => { tmp = fs.mkdtempSync(path.join(os.tmpdir(), 'otolith-mcap-')); });
  after(() => { if (tmp) fs.rmSync(tmp, { recursive: true, force: true }); });

  test('otolith eval --mcap-out: every record, counts per channel = CSV rows, values = the CSV', async () => {
    const mcapFile = path.join(tmp, 'eval.mcap'), csvFile = path.join(tmp, 'eval.csv');
    const run = spawnSync(binary, ['eval', '--scenario', 'step-brake', '--algorithm', 'classical,adaptive',
      '--config', path.join(sourceDir, 'config/otolith.yaml'), '--samples-out', csvFile, '--mcap-out', mcapFile],
    { encoding: 'utf8', timeout: 120000 });
    assert.equal(run.status, 0, run.stderr);
    const bytes = new Uint8Array(fs.readFileSync(mcapFile));
    const { decoded } = await readBoth(bytes);
    const rows = readCsv(fs.readFileSync(csvFile, 'utf8'));
    for (const algorithm of ['classical', 'adaptive']) {
      const mine = rows.filter((r) => r.algorithm === algorithm);
      assert.ok(mine.length > 500, `${mine.length} rows of ${algorithm}`);
      for (const topic of ['felt/platform', 'platform_command', 'legs'])
        assert.equal(decoded.get(`/${algorithm}/${topic}`).values.length, mine.length, `/${algorithm}/${topic}`);
      assert.equal(decoded.get(`/${algorithm}/events`).values.length, expectedEvents(mine));
      const command = decoded.get(`/${algorithm}/platform_command`);
      mine.forEach((r, k) => {
        const v = command.values[k];
        assert.equal(v.mode, r.mode);
        close(v.pose.x, Number(r.x), `${algorithm} x at row ${k}`);
        close(v.pose.pitch, Number(r.pitch), `${algorithm} pitch at row ${k}`);
        close(v.t, Number(r.t), `${algorithm} t at row ${k}`);
        assert.equal(command.messages[k].logTime, BigInt(Math.round(Number(r.t) * 1e9)));
      });
      const legs = decoded.get(`/${algorithm}/legs`).values;
      mine.forEach((r, k) => close(legs[k].length[0], Number(r.leg1), `${algorithm} leg1 at row ${k}`));
    }
    const first = rows.filter((r) => r.algorithm === 'classical');
    assert.equal(decoded.get('/vehicle_input').values.length, first.length);
    assert.equal(decoded.get('/felt/vehicle').values.length, first.length);
    const felt = decoded.get('/felt/vehicle').values;
    first.forEach((r, k) => close(felt[k].specific_force.x, Number(r.fv_x), `fv_x at row ${k}`));
    // The brake is in the input: a negative surge specific force of several m/s² somewhere.
    const minFx = Math.min(...decoded.get('/vehicle_input').values.map((v) => v.specific_force.x));
    assert.ok(minFx < -3, `min input f_x ${minFx}`);
  });

  test('a serve --demo session downloaded over HTTP: counts = CSV rows, values = the CSV, 409 while recording', async () => {
    const { domain, port } = await pickSlot([200, 201, 202, 203, 204], [18320, 18321, 18322, 18323, 18324]);
    const base = `http://127.0.0.1:${port}`;
    const config = path.join(tmp, 'otolith.yaml');
    fs.writeFileSync(config, [
      'dds:', `  domain: ${domain}`,
      `  profile_file: ${JSON.stringify(path.join(sourceDir, 'config/dds-loopback.xml'))}`,
      '  profile: otolith_loopback',
      'engage:', '  engage_time_s: 0.5',
      'http:', `  sessions_dir: ${JSON.stringify(path.join(tmp, 'sessions'))}`, ''].join('\n'));
    const server = spawn(path.resolve(binary), ['serve', '--config', config, '--demo', 'thesis-lane-change-brake',
      '--http', base.slice(7), '--domain', String(domain)], { cwd: tmp, stdio: ['ignore', 'pipe', 'pipe'] });
    let output = '';
    server.stderr.on('data', (c) => { output = (output + c).slice(-20000); });
    server.stdout.on('data', (c) => { output = (output + c).slice(-20000); });
    const exited = new Promise((resolve) => server.once('exit', resolve));
    const get = async (p) => fetch(base + p, { signal: AbortSignal.timeout(5000) });
    const post = async (p) => fetch(base + p, { method: 'POST', signal: AbortSignal.timeout(5000) });
    try {
      await poll('ACTIVE', 40000, async () => (await (await get('/api/status')).json()).mode === 'ACTIVE')
        .catch((e) => { throw new Error(`${e.message}\n${output}`); });
      await sleep(8000);  // eight seconds of the drive
      assert.equal((await post('/api/park')).status, 200);
      // The session just parked: the longest closed one (on a loaded machine the demo's input can go
      // stale for a moment and an earlier, short session close on its own).
      const session = await poll('the parked session', 40000, async () => {
        const list = await (await get('/api/sessions')).json();
        if (list.some((s) => s.recording) || (await (await get('/api/status')).json()).mode !== 'PARKED') return null;
        return list.filter((s) => s.metrics).sort((a, b) => b.rows - a.rows)[0];
      });
      assert.ok(session.rows > 300, `${session.rows} rows`);
      assert.equal(session.mcap, true);
      const mcapResponse = await get(`/api/sessions/${session.id}/session.mcap`);
      assert.equal(mcapResponse.status, 200);
      assert.match(mcapResponse.headers.get('content-disposition'), /\.mcap"/);
      const bytes = new Uint8Array(await mcapResponse.arrayBuffer());
      const rows = readCsv(await (await get(`/api/sessions/${session.id}/samples.csv`)).text());
      assert.equal(rows.length, session.rows);

      // A new session while it records: its MCAP is not complete yet.
      assert.equal((await post('/api/engage')).status, 200);
      const open = await poll('a recording session', 20000, async () =>
        (await (await get('/api/sessions')).json()).find((s) => s.recording));
      assert.equal((await get(`/api/sessions/${open.id}/session.mcap`)).status, 409);

      const { decoded } = await readBoth(bytes);
      for (const topic of ['/vehicle_input', '/felt/vehicle', '/felt/platform', '/platform_command', '/legs'])
        assert.equal(decoded.get(topic).values.length, rows.length, topic);
      assert.equal(decoded.get('/events').values.length, expectedEvents(rows));
      assert.ok(decoded.get('/events').values.some((e) => e.mode === 'ACTIVE'));
      const command = decoded.get('/platform_command');
      const t0 = Number(rows[0].t), log0 = command.messages[0].logTime;
      rows.forEach((r, k) => {
        // The same doubles printed the same way (6 significant digits): equal.
        const v = command.values[k];
        assert.equal(v.mode, r.mode);
        assert.equal(v.algorithm, r.algorithm);
        assert.equal(v.pose.x, Number(r.x), `x at row ${k}`);
        assert.equal(v.acceleration.yaw, Number(r.ddyaw), `ddyaw at row ${k}`);
        assert.equal(v.limiter_active, r.limiter_active === '1');
        assert.equal(decoded.get('/felt/vehicle').values[k].specific_force.x, Number(r.fv_x), `fv_x at row ${k}`);
        assert.equal(decoded.get('/felt/platform').values[k].angular_velocity.y, Number(r.wp_y), `wp_y at row ${k}`);
        // Log time: the session's wall-clock start plus the row's t (the CSV's t has 1 ms).
        const dt = Number(command.messages[k].logTime - log0) * 1e-9;
        assert.ok(Math.abs(dt - (Number(r.t) - t0)) < 1.5e-3, `log time at row ${k}: ${dt} vs ${Number(r.t) - t0}`);
      });
      const startNs = Date.parse(session.start) * 1e6;
      assert.ok(Math.abs(Number(log0) - startNs) < 2e9, 'log times are UTC wall-clock time');
      const input = decoded.get('/vehicle_input').values;
      assert.ok(input.filter((v, k) => rows[k].mode === 'ACTIVE').every((v) => v.fresh), 'fresh input while ACTIVE');
      console.log(`session ${session.id}: ${rows.length} rows, ${(session.duration_s).toFixed(1)} s, MCAP ${bytes.length} bytes ` +
        `(${(bytes.length / session.duration_s * 60 / 1e6).toFixed(2)} MB/min)`);
    } finally {
      server.kill('SIGTERM');
      const killer = setTimeout(() => server.kill('SIGKILL'), 30000);
      await exited;
      clearTimeout(killer);
    }
  });
});
