// Shared by the browser tests: the real `otolith serve --demo` in a temporary directory, and
// Debian's Chromium through playwright-core. Each test file gets its own DDS domain and HTTP port
// from the range it is given (docs/guide/development.md#testing-recipes), so ctest can run the
// files in parallel.
import { spawn } from 'node:child_process';
import { createRequire } from 'node:module';
import fs from 'node:fs';
import net from 'node:net';
import os from 'node:os';
import path from 'node:path';

export const CHROMIUM = '/usr/bin/chromium';
export const CHROMIUM_ARGS = ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
  '--disable-background-networking', '--disable-component-update', '--disable-sync'];
export const binary = process.env.OTOLITH_BINARY;
export const sourceDir = path.resolve(process.env.OTOLITH_SOURCE_DIR ||
  path.join(path.dirname(new URL(import.meta.url).pathname), '../..'));
export const webModules = path.resolve(process.env.OTOLITH_WEB_MODULES || path.join(sourceDir, 'build/web/node_modules'));
export const artifacts = process.env.OTOLITH_ARTIFACTS || path.join(os.tmpdir(), 'otolith-dashboard-artifacts');
// Screenshots kept in the repository (web/screenshots/) are written here when OTOLITH_SCREENSHOTS is set.
export const screenshotsDir = process.env.OTOLITH_SCREENSHOTS || artifacts;

export function skipReason() {
  if (!binary || !fs.existsSync(binary)) return 'OTOLITH_BINARY is not set or does not exist';
  if (!fs.existsSync(CHROMIUM)) return CHROMIUM + ' is absent';
  if (!fs.existsSync(path.join(webModules, 'playwright-core'))) return 'playwright-core is not installed in ' + webModules;
  return false;
}

export const sleep = (ms) => new Promise((resolve) => setTimeout(resolve, ms));

// Polls fn until it returns a truthy value; throws with `what` after timeoutMs, or at once when fn
// throws an error marked `fatal`.
export async function poll(what, timeoutMs, fn, intervalMs = 200) {
  const deadline = Date.now() + timeoutMs;
  let last;
  for (;;) {
    try {
      const v = await fn();
      if (v) return v;
      last = v;
    } catch (e) {
      if (e.fatal) throw e;
      last = e;
    }
    if (Date.now() > deadline) {
      throw new Error(`timed out after ${timeoutMs} ms waiting for ${what}` +
        (last instanceof Error ? ` (last error: ${last.message})` : ''));
    }
    await sleep(intervalMs);
  }
}

function portIsFree(port) {
  return new Promise((resolve) => {
    const s = net.createServer();
    s.once('error', () => resolve(false));
    s.listen(port, '127.0.0.1', () => s.close(() => resolve(true)));
  });
}

// A free (domain, port) pair: domain = domains[k], port = ports[k].
export async function pickSlot(domains, ports) {
  for (let k = 0; k < domains.length; k++) if (await portIsFree(ports[k])) return { domain: domains[k], port: ports[k] };
  throw new Error(`no free port among ${ports.join(', ')}`);
}

// `otolith serve --demo SCENARIO` with a config of its own. extraYaml: more top-level YAML text.
export class Server {
  constructor({ domain, port, scenario = 'thesis-lane-change-brake', extraYaml = '', args = [], env = {} }) {
    // scenario null: no built-in simulator, so no VehicleState at all. env: more environment
    // variables for the server (e.g. OTOLITH_FAILPOINT, server/serve/cueing_server.hpp).
    this.domain = domain;
    this.port = port;
    this.scenario = scenario;
    this.args = args;
    this.env = env;
    this.base = `http://127.0.0.1:${port}`;
    this.tmp = fs.mkdtempSync(path.join(os.tmpdir(), 'otolith-browser-'));
    this.output = '';
    this.writeConfig(extraYaml);
  }
  writeConfig(extraYaml = '') {
    this.config = path.join(this.tmp, 'otolith.yaml');
    fs.writeFileSync(this.config, [
      'dds:',
      `  domain: ${this.domain}`,
      `  profile_file: ${JSON.stringify(path.join(sourceDir, 'config/dds-loopback.xml'))}`,
      '  profile: otolith_loopback',
      'engage:',
      '  engage_time_s: 0.5',
      'loop:',
      '  park_timeout_s: 10',
      // The in-process demo vehicle can stall for more than the default 100 ms on a loaded CI runner;
      // stale input parking the platform is tested in cueing_engine_test and bridge_test, not here.
      '  input_timeout_ms: 1000',
      'http:',
      `  sessions_dir: ${JSON.stringify(path.join(this.tmp, 'sessions'))}`,
      extraYaml,
      '',
    ].join('\n'));
  }
  async start() {
    this.proc = spawn(path.resolve(binary), ['serve', '--config', this.config, ...(this.scenario ? ['--demo', this.scenario] : []),
      '--http', `127.0.0.1:${this.port}`, '--domain', String(this.domain), ...this.args],
    { cwd: this.tmp, env: { ...process.env, ...this.env }, stdio: ['ignore', 'pipe', 'pipe'] });
    const keep = (chunk) => { this.output = (this.output + chunk).slice(-20000); };
    this.proc.stdout.on('data', keep);
    this.proc.stderr.on('data', keep);
    let exited = null;
    this.exited = new Promise((resolve) => this.proc.once('exit', (code, signal) => { exited = { code, signal }; resolve(exited); }));
    await poll('GET /api/status to answer', 30000, async () => {
      if (exited) throw Object.assign(new Error(`server exited (${JSON.stringify(exited)})`), { fatal: true });
      return (await fetch(this.base + '/api/status', { signal: AbortSignal.timeout(1000) })).ok;
    }, 250).catch((e) => { throw new Error(`${e.message}\nserver output:\n${this.output}`); });
  }
  running() { return this.proc && this.proc.exitCode === null && this.proc.signalCode === null; }
  signal(sig) { if (this.running()) this.proc.kill(sig); }
  async stop() {
    if (!this.running()) return;
    this.proc.kill('SIGCONT');
    this.proc.kill('SIGTERM');
    const killer = setTimeout(() => this.proc.kill('SIGKILL'), 30000);
    await this.exited;
    clearTimeout(killer);
  }
  async getJson(p) {
    const r = await fetch(this.base + p, { signal: AbortSignal.timeout(3000) });
    if (!r.ok) throw new Error(`GET ${p}: HTTP ${r.status}: ${await r.text()}`);
    return r.json();
  }
  async post(p, body) {
    const r = await fetch(this.base + p, { method: 'POST', headers: { 'Content-Type': 'application/json' },
      body: body === undefined ? undefined : JSON.stringify(body), signal: AbortSignal.timeout(5000) });
    return { status: r.status, body: await r.text() };
  }
  cleanup() { fs.rmSync(this.tmp, { recursive: true, force: true }); }
}

export async function launch() {
  const require = createRequire(import.meta.url);
  const { chromium } = require(path.join(webModules, 'playwright-core'));
  // A page fulfilled by the test (OTOLITH_WEB_OVERRIDE) has no address space of its own: Chromium
  // would then refuse its WebSocket to 127.0.0.1 as a local-network access.
  const args = process.env.OTOLITH_WEB_OVERRIDE ? CHROMIUM_ARGS.concat(['--disable-features=LocalNetworkAccessChecks']) : CHROMIUM_ARGS;
  return chromium.launch({ executablePath: CHROMIUM, args, headless: true, timeout: 30000 });
}

// A page that records console errors. OTOLITH_WEB_OVERRIDE=DIR serves the dashboard's built files
// from DIR instead of the binary (a development aid: edit, `node web/build.mjs --out DIR`, rerun,
// no rebuild of the binary; never set in ctest).
export async function openPage(browser, base, viewport = { width: 1366, height: 768 }, options = {}) {
  const page = await browser.newPage({ viewport, ...options });
  page.setDefaultTimeout(15000);
  const errors = [];
  page.on('console', (m) => { if (m.type() === 'error') errors.push({ text: m.text(), url: (m.location() || {}).url || '' }); });
  page.on('pageerror', (e) => errors.push({ text: 'pageerror: ' + e.message, url: '' }));
  const override = process.env.OTOLITH_WEB_OVERRIDE;
  if (override) {
    const types = { '.js': 'text/javascript', '.css': 'text/css', '.html': 'text/html' };
    await page.route(/\/([\w.-]+\.(js|css|html))?(\?.*)?$/, (route) => {
      const u = new URL(route.request().url());
      const name = u.pathname === '/' ? 'index.html' : u.pathname.slice(1);
      const file = override.split(':').map((d) => path.join(d, name)).find((f) => fs.existsSync(f));
      if (!file) return route.continue();
      return route.fulfill({ status: 200, contentType: types[path.extname(file)], body: fs.readFileSync(file) });
    });
  }
  await page.goto(new URL(base).href, { waitUntil: 'load', timeout: 20000 });   // base: the server, or a page of it
  return { page, errors };
}

// The felt signals of a session's samples.csv or of `otolith eval --samples-out`: t, mode (the
// session's; undefined for eval), felt[0..5] the car's (fv_x .. wv_z), felt[6..11] the platform's.
export const FELT_COLUMNS = ['fv_x', 'fv_y', 'fv_z', 'wv_x', 'wv_y', 'wv_z', 'fp_x', 'fp_y', 'fp_z', 'wp_x', 'wp_y', 'wp_z'];
export function parseFeltCsv(text) {
  const lines = text.trim().split('\n');
  const head = lines.shift().split(',');
  const rows = lines.map((l) => l.split(','));
  const col = (name) => rows.map((r) => r[head.indexOf(name)]);
  return { t: col('t').map(Number), mode: col('mode'), felt: FELT_COLUMNS.map((n) => col(n).map(Number)) };
}

export async function shot(page, name, fullPage = false) {
  fs.mkdirSync(screenshotsDir, { recursive: true });
  await page.screenshot({ path: path.join(screenshotsDir, name), fullPage, timeout: 15000 });
}
