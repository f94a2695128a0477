// The live history the charts draw: every frame's felt signals, false cues and command, kept for
// KEEP_S seconds (pause, zoom and scroll back over it).
import { KEEP_S, RAD2DEG, state } from './state.js';
import { at, num } from './format.js';
import { appendDerived, appendSignals, clearSignals, createSignals, dropSignals } from './signals.js';
import { headroom } from './wall.js';

const DROP_BATCH_S = 5;   // the oldest rows are dropped 5 s at a time (not a splice of every column per frame)

// Perception thresholds (docs/design/evaluation.md#false-cues, the evaluator's false-cue detector): a felt
// signal above its threshold is perceived. A false cue: perceived on the platform but not in the
// car, or perceived in both with opposite signs (a missing cue is not a false one).
export const F_THRESHOLD = [0.17, 0.17, 0.28];   // m/s²
export const W_THRESHOLD = [3.0, 3.6, 2.6];      // deg/s
// The server's thresholds (GET /api/config "perception": its vestibular parameters), f in m/s² and
// w in deg/s; the defaults above until the configuration has arrived.
export function thresholds() {
  const p = state.config && state.config.perception;
  if (!p || !Array.isArray(p.specific_force_m_s2) || !Array.isArray(p.angular_velocity_rad_s)) return { f: F_THRESHOLD, w: W_THRESHOLD };
  return { f: p.specific_force_m_s2, w: p.angular_velocity_rad_s.map((v) => v * RAD2DEG) };
}
export function falseCue(car, plat, th) {
  if (car === null || plat === null) return false;
  if (Math.abs(plat) <= th) return false;
  if (Math.abs(car) <= th) return true;
  return (car > 0) !== (plat > 0);
}

// One history: the time axis and the columns the standard charts draw (buf), and every signal of
// the stream (signals.js). The page keeps two: the live one, and a replay of a recorded session
// that goes through the same charts (timeline.js).
export function createHistory(name) {
  return {
    name: name,
    tmax: null,
    falseCues: 0,
    onsets: [],              // false-cue onsets of the last 60 s
    buf: {
      t: [],
      carF: [[], [], []], platF: [[], [], []],
      carW: [[], [], []], platW: [[], [], []],
      cueF: [[], [], []], cueW: [[], [], []],   // 1 where a false cue is felt, else 0
      pose: [[], [], [], [], [], []],
    },
    signals: createSignals(),
  };
}
export const live = createHistory('live');
export const buf = live.buf;   // the live history's columns
function allSeries(h) {
  const b = h.buf;
  return [b.t].concat(b.carF, b.platF, b.carW, b.platW, b.cueF, b.cueW, b.pose);
}
export function clearHistory(h = live) {
  for (const a of allSeries(h)) a.length = 0;
  clearSignals(h.signals);
  h.onsets.length = 0;
  h.tmax = null;
  if (h === live) state.tmax = null;
}

// Appends frame f to history h (the live one by default); false when it is older than what is
// kept by more than a second (the server restarted: the caller clears the history and says so).
export function append(f, h = live) {
  const buf = h.buf;
  const t = num(f.t);
  if (t === null) return true;
  if (h.tmax !== null && t < h.tmax - 1) return false;
  h.tmax = t;
  if (h === live) state.tmax = t;
  const felt = f.felt || {};
  const car = felt.vehicle || {};
  const plat = felt.platform || {};
  const pose = (f.command && f.command.pose) || [];
  const n = buf.t.length;
  const th = thresholds();
  buf.t.push(t);
  for (let i = 0; i < 3; i++) {
    const cf = at(car.f, i), pf = at(plat.f, i);
    buf.carF[i].push(cf);
    buf.platF[i].push(pf);
    const cw = at(car.w, i), pw = at(plat.w, i);
    const cwd = cw === null ? null : cw * RAD2DEG, pwd = pw === null ? null : pw * RAD2DEG;
    buf.carW[i].push(cwd);
    buf.platW[i].push(pwd);
    const fcF = falseCue(cf, pf, th.f[i]) ? 1 : 0;
    const fcW = falseCue(cwd, pwd, th.w[i]) ? 1 : 0;
    if ((fcF && !(n && buf.cueF[i][n - 1])) || (fcW && !(n && buf.cueW[i][n - 1]))) { h.falseCues++; h.onsets.push(t); }
    buf.cueF[i].push(fcF);
    buf.cueW[i].push(fcW);
  }
  for (let i = 0; i < 6; i++) {
    const p = at(pose, i);
    buf.pose[i].push(p === null ? null : (i >= 3 ? p * RAD2DEG : p));
  }
  appendSignals(h.signals, f, n);
  while (h.onsets.length && h.onsets[0] < t - 60) h.onsets.shift();
  const room = headroom(f);
  appendDerived(h.signals, n, { headroom: room ? Math.max(0, room.fraction) * 100 : null, falseCueRate: h.onsets.length });
  if (h === live) state.falseCues = h.falseCues;
  // Drop what is older than the kept history (the charts hold copies while paused), in batches.
  if (buf.t[0] < t - KEEP_S - DROP_BATCH_S) {
    let drop = 0;
    while (drop < buf.t.length && buf.t[drop] < t - KEEP_S) drop++;
    for (const a of allSeries(h)) a.splice(0, drop);
    dropSignals(h.signals, drop);
  }
  return true;
}
