// One timeline for the charts and the 3-D view: the live stream, the page's kept history (pan and
// scrub back over it: the slider, ← → Home, Esc back to live) and a recorded session replayed
// through the same charts and 3-D view at 0.25–4× (its rows as frames, on the session's own time
// axis: the slider then seeks in the session). The header and the banners stay live throughout:
// a replay is never shown as the server's state.
import { $, KEEP_S, state } from './state.js';
import { fixed } from './format.js';
import { append, clearHistory, createHistory, live } from './history.js';
import { chartSource, charts, drawCharts, liveWindow, redrawCharts, setChartSource, setPaused } from './charts.js';

const SCRUB_STEPS = 1000;
const replay = { history: createHistory('replay'), rows: null, id: null, speed: 1, clock: 0, next: 0, running: false,
  frame: null, n: 0, lastNow: 0 };

// The 3-D view draws latestFrame() when asked (view3d.js).
function updateView3d(now) {
  if (state.view3d && state.view3d.update) state.view3d.update(now);
}

// ---------------------------------------------------------------- pan and scrub

function extent() {
  const h = chartSource();
  if (h === replay.history && replay.rows) return { t0: replay.rows[0].t, t1: replay.rows[replay.rows.length - 1].t };
  const t = h.buf.t;
  return t.length ? { t0: t[0], t1: t[t.length - 1] } : null;
}
function span() { return state.paused && state.view ? state.view.max - state.view.min : state.windowS; }

// Shows [end − span, end] (pausing the live charts), clamped to what exists.
export function panTo(end) {
  const e = extent();
  if (!e) return;
  const s = span();
  if (chartSource() === replay.history) { seek(end); return; }
  const clamped = Math.min(e.t1, Math.max(e.t0 + Math.min(s, e.t1 - e.t0), end));
  if (!state.paused) setPaused(true);
  state.view = { min: clamped - s, max: clamped };
  for (const c of charts) c.u.setScale('x', state.view);
  renderTimeline();
}
export function panBy(fraction) {
  const end = state.paused && state.view ? state.view.max : liveWindow().max;
  panTo(end + fraction * span());
}

export function renderTimeline() {
  const e = extent();
  const range = $('scrub');
  if (!e || !(e.t1 > e.t0)) { range.disabled = true; return; }
  range.disabled = false;
  const end = chartSource() === replay.history ? replay.clock : state.paused && state.view ? state.view.max : e.t1;
  const v = Math.round(((end - e.t0) / (e.t1 - e.t0)) * SCRUB_STEPS);
  if (Number(range.value) !== v) range.value = String(Math.max(0, Math.min(SCRUB_STEPS, v)));
  range.setAttribute('aria-valuetext', 't ' + fixed(end, 1) + ' s of ' + fixed(e.t0, 1) + '–' + fixed(e.t1, 1) + ' s');
  $('scrub-text').textContent = (chartSource() === replay.history ? 'session ' : state.paused ? '' : 'now ') + 't ' + fixed(end, 1) + ' s';
}

// ---------------------------------------------------------------- replay of a recorded session

// The rows of a session's CSV (parseCsv) as frames the page's history and 3-D view take.
export function rowsAsFrames(csv) {
  const c = csv.col;
  const n = (r, k) => Number(r[c[k]]);
  const v3 = (r, a, b, d) => [n(r, a), n(r, b), n(r, d)];
  return csv.rows.map((r) => ({
    t: n(r, 't'), mode: r[c.mode], algorithm: r[c.algorithm],
    felt: { vehicle: { f: v3(r, 'fv_x', 'fv_y', 'fv_z'), w: v3(r, 'wv_x', 'wv_y', 'wv_z') },
      platform: { f: v3(r, 'fp_x', 'fp_y', 'fp_z'), w: v3(r, 'wp_x', 'wp_y', 'wp_z') } },
    command: { pose: ['x', 'y', 'z', 'roll', 'pitch', 'yaw'].map((k) => n(r, k)),
      velocity: ['vx', 'vy', 'vz', 'droll', 'dpitch', 'dyaw'].map((k) => n(r, k)),
      acceleration: ['ax', 'ay', 'az', 'ddroll', 'ddpitch', 'ddyaw'].map((k) => n(r, k)) },
    limiter_active: r[c.limiter_active] === '1',
  }));
}

// The replay's history from KEEP_S before `t` up to `t`.
function seek(t) {
  const rows = replay.rows;
  const target = Math.max(rows[0].t, Math.min(rows[rows.length - 1].t, t));
  clearHistory(replay.history);
  let k = 0;
  while (k < rows.length && rows[k].t < target - KEEP_S) k++;
  for (; k < rows.length && rows[k].t <= target; k++) append(rows[k], replay.history);
  replay.next = k;
  replay.clock = target;
  replay.frame = rows[Math.max(0, k - 1)];
  replay.n++;
  if (state.paused) setPaused(false);
  redrawCharts();
  updateView3d();
  renderReplay();
}

function step(now) {
  if (!replay.rows) return;
  if (replay.running) {
    const dt = Math.min(0.25, (now - replay.lastNow) / 1000) * replay.speed;
    replay.clock += dt;
    const rows = replay.rows;
    let added = false;
    while (replay.next < rows.length && rows[replay.next].t <= replay.clock) {
      append(rows[replay.next], replay.history);
      replay.frame = rows[replay.next];
      replay.next++;
      added = true;
    }
    if (added) { replay.n++; drawCharts(now); updateView3d(now); }
    if (replay.next >= rows.length) replay.running = false;
    renderReplay();
  }
  replay.lastNow = now;
  requestAnimationFrame(step);
}

export function startReplay(id, csv) {
  replay.rows = rowsAsFrames(csv);
  if (!replay.rows.length) return;
  replay.id = id;
  replay.speed = Number($('replay-speed').value) || 1;
  setChartSource(replay.history);
  document.body.classList.add('replaying');
  $('replay-bar').hidden = false;
  seek(replay.rows[0].t);
  replay.running = true;
  replay.lastNow = performance.now();
  requestAnimationFrame(step);
}
export function stopReplay() {
  if (!replay.rows) return;
  replay.rows = null;
  replay.running = false;
  replay.frame = null;
  clearHistory(replay.history);
  setChartSource(live);
  document.body.classList.remove('replaying');
  $('replay-bar').hidden = true;
  renderTimeline();
}
function renderReplay() {
  if (!replay.rows) return;
  const rows = replay.rows;
  $('replay-text').textContent = 'REPLAY of session ' + replay.id + ' at ' + replay.speed + '× · t ' + fixed(replay.clock, 1) + ' s (' +
    fixed(rows[0].t, 1) + '–' + fixed(rows[rows.length - 1].t, 1) + ' s)' + (replay.running ? '' : ' · paused') +
    (replay.frame ? ' · ' + replay.frame.mode + ', ' + replay.frame.algorithm : '');
  $('replay-toggle').textContent = replay.running ? 'Pause replay' : 'Play';
  renderTimeline();
}

// For the 3-D view: the frame to draw, the replay's while it runs.
export function latestFrame() {
  return replay.rows ? { n: -1 - replay.n, f: replay.frame } : { n: state.frames, f: state.last };
}
export function replayState() {
  return replay.rows ? { id: replay.id, speed: replay.speed, clock: replay.clock, running: replay.running, rows: replay.rows.length,
    shown: replay.history.buf.t.length, next: replay.next, pose: replay.frame ? replay.frame.command.pose.slice() : null } : null;
}

export function startTimeline() {
  $('scrub').addEventListener('input', () => {
    const e = extent();
    if (!e) return;
    panTo(e.t0 + (Number($('scrub').value) / SCRUB_STEPS) * (e.t1 - e.t0));
  });
  $('replay-speed').addEventListener('change', () => { replay.speed = Number($('replay-speed').value) || 1; renderReplay(); });
  $('replay-toggle').addEventListener('click', () => {
    if (!replay.rows) return;
    if (!replay.running && replay.next >= replay.rows.length) seek(replay.rows[0].t);
    replay.running = !replay.running;
    replay.lastNow = performance.now();
    renderReplay();
  });
  $('replay-stop').addEventListener('click', stopReplay);
  document.addEventListener('keydown', (e) => {
    const t = e.target;
    if (t && (t.tagName === 'INPUT' || t.tagName === 'TEXTAREA' || t.tagName === 'SELECT' || t.isContentEditable || (t.closest && t.closest('#view3d')))) return;
    if (e.ctrlKey || e.metaKey || e.altKey) return;
    if (e.key === 'ArrowLeft') { panBy(e.shiftKey ? -1 : -0.25); e.preventDefault(); }
    else if (e.key === 'ArrowRight') { panBy(e.shiftKey ? 1 : 0.25); e.preventDefault(); }
    else if (e.key === 'Home') { const x = extent(); if (x) panTo(x.t0 + span()); e.preventDefault(); }
  });
  setInterval(renderTimeline, 500);
}
