// The live history the charts draw: every frame's felt signals, false cues and command, kept for
// KEEP_S seconds (pause, zoom and scroll back over it).
import { KEEP_S, RAD2DEG, state } from './state.js';
import { at, num } from './format.js';

// Perception thresholds (docs/design/evaluator.md, the evaluator's false-cue detector): a felt
// signal above its threshold is perceived. A false cue: perceived on the platform but not in the
// car, or perceived in both with opposite signs (a missing cue is not a false one).
export const F_THRESHOLD = [0.17, 0.17, 0.28];   // m/s²
export const W_THRESHOLD = [3.0, 3.6, 2.6];      // deg/s
export function falseCue(car, plat, th) {
  if (car === null || plat === null) return false;
  if (Math.abs(plat) <= th) return false;
  if (Math.abs(car) <= th) return true;
  return (car > 0) !== (plat > 0);
}

export const buf = {
  t: [],
  carF: [[], [], []], platF: [[], [], []],
  carW: [[], [], []], platW: [[], [], []],
  cueF: [[], [], []], cueW: [[], [], []],   // 1 where a false cue is felt, else 0
  pose: [[], [], [], [], [], []],
};
function allSeries() {
  return [buf.t].concat(buf.carF, buf.platF, buf.carW, buf.platW, buf.cueF, buf.cueW, buf.pose);
}
export function clearHistory() { for (const a of allSeries()) a.length = 0; }

// Appends frame f; false when it is older than what is kept by more than a second (the server
// restarted: the caller clears the history and says so).
export function append(f) {
  const t = num(f.t);
  if (t === null) return true;
  if (state.tmax !== null && t < state.tmax - 1) return false;
  state.tmax = t;
  const felt = f.felt || {};
  const car = felt.vehicle || {};
  const plat = felt.platform || {};
  const pose = (f.command && f.command.pose) || [];
  const n = buf.t.length;
  buf.t.push(t);
  for (let i = 0; i < 3; i++) {
    const cf = at(car.f, i), pf = at(plat.f, i);
    buf.carF[i].push(cf);
    buf.platF[i].push(pf);
    const cw = at(car.w, i), pw = at(plat.w, i);
    const cwd = cw === null ? null : cw * RAD2DEG, pwd = pw === null ? null : pw * RAD2DEG;
    buf.carW[i].push(cwd);
    buf.platW[i].push(pwd);
    const fcF = falseCue(cf, pf, F_THRESHOLD[i]) ? 1 : 0;
    const fcW = falseCue(cwd, pwd, W_THRESHOLD[i]) ? 1 : 0;
    if ((fcF && !(n && buf.cueF[i][n - 1])) || (fcW && !(n && buf.cueW[i][n - 1]))) state.falseCues++;
    buf.cueF[i].push(fcF);
    buf.cueW[i].push(fcW);
  }
  for (let i = 0; i < 6; i++) {
    const p = at(pose, i);
    buf.pose[i].push(p === null ? null : (i >= 3 ? p * RAD2DEG : p));
  }
  // Drop what is older than the kept history (the charts hold copies while paused).
  let drop = 0;
  while (drop < buf.t.length && buf.t[drop] < t - KEEP_S) drop++;
  if (drop > 0) for (const a of allSeries()) a.splice(0, drop);
  return true;
}
