// Every numeric field the stream carries, as a signal that can be put on a chart: the catalogue
// (path, label, unit, the factor to the unit shown) and the kept history of each, column by column,
// on the time axis of history.js (buf.t). Booleans are 0/1, the mode its index in MODES.
import { MODES, RAD2DEG } from './state.js';

// The signals of one history: cols (path -> number[], null where a frame had no such field,
// aligned with its buf.t) and the catalogue of every signal seen (shared by all histories).
export const catalogue = new Map();   // path -> {path, label, unit, scale}
export function createSignals() { return { cols: new Map() }; }

const ANGULAR = /(^|\.)(w|angular_velocity)\[\d\]$/;
// The unit shown and the factor from the wire's SI value, from what the path says.
function describe(path) {
  const idx = /\[(\d)\]$/.exec(path);
  const i = idx ? Number(idx[1]) : -1;
  if (/^felt\.(vehicle|platform)\.f\[/.test(path)) return { unit: 'm/s²', scale: 1 };
  if (/^felt\.(vehicle|platform)\.w\[/.test(path) || /angular_velocity\[/.test(path)) return { unit: 'deg/s', scale: RAD2DEG };
  if (/angular_acceleration\[/.test(path)) return { unit: 'deg/s²', scale: RAD2DEG };
  if (/euler\[/.test(path)) return { unit: 'deg', scale: RAD2DEG };
  if (/^command\.pose\[/.test(path)) return i >= 3 ? { unit: 'deg', scale: RAD2DEG } : { unit: 'm', scale: 1 };
  if (/^command\.velocity\[/.test(path)) return i >= 3 ? { unit: 'deg/s', scale: RAD2DEG } : { unit: 'm/s', scale: 1 };
  if (/^command\.acceleration\[/.test(path)) return i >= 3 ? { unit: 'deg/s²', scale: RAD2DEG } : { unit: 'm/s²', scale: 1 };
  if (/usage/.test(path)) return { unit: '%', scale: 100 };
  if (/^legs\.length\[/.test(path)) return { unit: 'm', scale: 1 };
  if (/^legs\.velocity\[/.test(path)) return { unit: 'm/s', scale: 1 };
  if (/^legs\.acceleration\[/.test(path)) return { unit: 'm/s²', scale: 1 };
  if (/specific_force\[/.test(path)) return { unit: 'm/s²', scale: 1 };
  if (/velocity\[/.test(path)) return { unit: 'm/s', scale: 1 };
  if (/_us$/.test(path)) return { unit: 'µs', scale: 1 };
  if (/_hz$/.test(path)) return { unit: 'Hz', scale: 1 };
  if (/(_s|^t)$/.test(path)) return { unit: 's', scale: 1 };
  return { unit: '', scale: 1 };
}
const DOF_NAMES = ['x', 'y', 'z', 'roll', 'pitch', 'yaw'];
function label(path) {
  return path.replace(/^command\.(pose|velocity|acceleration)\[(\d)\]$/, (m, k, i) => 'command.' + k + '.' + DOF_NAMES[Number(i)])
    .replace(/^(usage|peak_usage)\.(\w+)\[(\d)\]$/, (m, a, k, i) => a + '.' + k + '.' + DOF_NAMES[Number(i)])
    .replace(/^legs\.(.*)\[(\d)\]$/, (m, k, i) => 'legs.' + k + '.leg ' + (Number(i) + 1));
}

// The numeric leaves of a frame: fn(path, value) (value already a number).
function leaves(v, path, fn) {
  if (typeof v === 'number') { if (isFinite(v)) fn(path, v); return; }
  if (typeof v === 'boolean') { fn(path, v ? 1 : 0); return; }
  if (Array.isArray(v)) { for (let i = 0; i < v.length; i++) leaves(v[i], path + '[' + i + ']', fn); return; }
  if (v && typeof v === 'object') for (const k of Object.keys(v)) leaves(v[k], path ? path + '.' + k : k, fn);
}

// Appends frame f as row n (the length of buf.t before it was appended).
export function appendSignals(sig, f, n) {
  const cols = sig.cols;
  const seen = new Set();
  leaves(f, '', (path, v) => {
    let col = cols.get(path);
    if (!col) {
      col = new Array(n).fill(null);
      cols.set(path, col);
      if (!catalogue.has(path)) {
        const d = describe(path);
        catalogue.set(path, { path: path, label: label(path), unit: d.unit, scale: d.scale });
      }
    }
    col.push(v * catalogue.get(path).scale);
    seen.add(path);
  });
  const mode = MODES.indexOf(f.mode);
  pushDerived(cols, 'mode', mode >= 0 ? mode : null, n, 'mode (0 PARKED, 1 ENGAGING, 2 ACTIVE, 3 PARKING, 4 FAULT)');
  seen.add('mode');
  seen.add('headroom');
  seen.add('false_cues_per_min');
  for (const [path, col] of cols) if (!seen.has(path)) col.push(null);
}
// Signals the page derives from the frame: the safety headroom (%) and the false-cue rate.
export function appendDerived(sig, n, values) {
  pushDerived(sig.cols, 'headroom', values.headroom, n, 'headroom: the smallest remaining fraction of a position limit or leg stroke', '%');
  pushDerived(sig.cols, 'false_cues_per_min', values.falseCueRate, n, 'false cues per minute (onsets, any channel, the last 60 s)', '1/min');
}
function pushDerived(cols, path, v, n, text, unit = '') {
  if (!cols.has(path)) {
    cols.set(path, new Array(n).fill(null));
    if (!catalogue.has(path)) catalogue.set(path, { path: path, label: text, unit: unit, scale: 1 });
  }
  cols.get(path).push(v);
}

export function dropSignals(sig, count) { for (const col of sig.cols.values()) col.splice(0, count); }
export function clearSignals(sig) { sig.cols.clear(); }

// The signals, grouped by their first path component (for a picker).
export function groupedSignals() {
  const groups = new Map();
  for (const s of catalogue.values()) {
    const g = s.path.split(/[.[]/)[0];
    if (!groups.has(g)) groups.set(g, []);
    groups.get(g).push(s);
  }
  return groups;
}
