// Two recorded sessions compared (docs/guide/dashboard.md#comparing-two-sessions): the operator
// ticks "compare" on two sessions of the Sessions table; their felt channels are overlaid on the
// same charts, on one time axis aligned at each session's first ACTIVE row (or at its start), with
// the server's metrics (GET /api/sessions/{id}) side by side and their difference, and the felt
// score of each algorithm segment as the single-session view computes it.
import uPlot from 'uplot';
import { $, COLORS as PAGE, RAD2DEG, state, on } from './state.js';
import { api, errorText } from './api.js';
import { fixed, fmt } from './format.js';
import { parseCsv, serverSegments, sessionRows } from './sessions.js';
import { axes, chartWidth, CHART_HEIGHT } from './charts.js';

const COLORS = { A: '#2563eb', B: '#d97706' };   // one colour per session, car felt dashed
const LABELS = ['f_x [m/s²]', 'f_y [m/s²]', 'f_z [m/s²]', 'ω_x [deg/s]', 'ω_y [deg/s]', 'ω_z [deg/s]'];
const CHANNELS = ['f_x', 'f_y', 'f_z', 'w_x', 'w_y', 'w_z'];
const picked = [];   // session ids, oldest pick first (at most two)
state.comparePicked = new Set();
const charts = [];
let loaded = null;   // {a, b}: {id, info (server JSON), csv (parsed), seg (segments)}

function syncPicks() {
  state.comparePicked = new Set(picked);
  for (const box of document.querySelectorAll('#sessions input.compare-pick')) box.checked = state.comparePicked.has(box.dataset.session);
  const b = $('compare-sessions');
  b.disabled = picked.length !== 2;
  b.title = picked.length === 2 ? 'compare ' + picked.join(' and ') : 'tick “compare” on two recorded sessions first';
}

function onPick(box) {
  const id = box.dataset.session;
  const i = picked.indexOf(id);
  if (box.checked && i < 0) {
    picked.push(id);
    if (picked.length > 2) picked.shift();   // the newest two picks
  } else if (!box.checked && i >= 0) picked.splice(i, 1);
  syncPicks();
}

async function loadOne(id) {
  const info = await api('GET', '/api/sessions/' + encodeURIComponent(id));
  if (!info.ok) throw new Error(id + ': ' + errorText(info));
  const r = await fetch('/api/sessions/' + encodeURIComponent(id) + '/samples.csv', { cache: 'no-store' });
  if (!r.ok) throw new Error(id + ': samples.csv HTTP ' + r.status);
  const csv = parseCsv(await r.text());
  const seg = sessionRows(csv);
  seg.segments = serverSegments(info.body);
  return { id: id, info: info.body, csv: csv, seg: seg };
}

// The time of a session's origin on its own axis (time since server start).
// The car's motion of a session on a uniform 10 Hz grid from its first ACTIVE row: {t, fx, fy}
// (the car's felt f_x, f_y), each grid point the last ACTIVE row at or before it. The grid must be
// uniform: a shift in samples is then a shift in time. (Taking "the first row 0.1 s after the last
// taken" drifted by up to a row per sample with the loop's jitter: 0.41 s over 4 s on a step drive.)
export function carMotion(s) {
  const t = [], fx = [], fy = [];
  let t0 = null, last = -1;
  const take = (k) => {
    t.push(t0 + 0.1 * t.length);
    fx.push(s.seg.felt[0][k]);
    fy.push(s.seg.felt[1][k]);
  };
  s.csv.rows.forEach((row, k) => {
    if (row[s.csv.col.mode] !== 'ACTIVE') return;
    const tk = s.seg.t[k];
    if (t0 === null) t0 = tk;
    // Grid points before this row take the row before it (sample and hold over gaps).
    while (last >= 0 && t.length < 3000 && t0 + 0.1 * t.length < tk - 1e-9) take(last);
    if (t.length < 3000 && t0 + 0.1 * t.length <= tk + 1e-9) take(k);
    last = k;
  });
  return { t: t, fx: fx, fy: fy };
}
function correlation(a, b) {
  const n = a.length;
  if (n < 3) return null;
  let ma = 0, mb = 0;
  for (let i = 0; i < n; i++) { ma += a[i]; mb += b[i]; }
  ma /= n; mb /= n;
  let sab = 0, saa = 0, sbb = 0;
  for (let i = 0; i < n; i++) { const x = a[i] - ma, y = b[i] - mb; sab += x * y; saa += x * x; sbb += y * y; }
  return saa > 0 && sbb > 0 ? sab / Math.sqrt(saa * sbb) : null;
}
// Aligns B to A by the car's motion: the shift (whole 0.1 s steps, overlap at least half the
// shorter session) at which the car's felt f_x and f_y of the two agree best. {shift (add to B's
// time to put it on A's), r (correlation over the overlap), overlap_s}. At most the first 5 min of
// each are searched.
export function alignByMotion(a, b) {
  const A = carMotion(a), B = carMotion(b);
  const na = Math.min(A.t.length, 3000), nb = Math.min(B.t.length, 3000);
  const minOverlap = Math.max(10, Math.floor(Math.min(na, nb) / 2));
  let best = null;
  for (let lag = -(nb - minOverlap); lag <= na - minOverlap; lag++) {   // A[i] with B[i - lag]
    const i0 = Math.max(0, lag), i1 = Math.min(na, nb + lag);
    if (i1 - i0 < minOverlap) continue;
    const xa = A.fx.slice(i0, i1).concat(A.fy.slice(i0, i1));
    const xb = B.fx.slice(i0 - lag, i1 - lag).concat(B.fy.slice(i0 - lag, i1 - lag));
    const r = correlation(xa, xb);
    if (r !== null && (!best || r > best.r)) best = { r: r, lag: lag, overlap: i1 - i0 };
  }
  if (!best) return null;
  const i = Math.max(0, best.lag);
  return { shift: A.t[i] - B.t[i - best.lag], r: best.r, overlap_s: best.overlap * 0.1 };
}
// The same motion: the car's felt f_x, f_y agree at r ≥ 0.9 over at least half the shorter session.
export const SAME_MOTION_R = 0.9;

function origin(s, align) {
  const t = s.seg.t;
  if (align === 'active') {
    const k = s.csv.rows.findIndex((row) => row[s.csv.col.mode] === 'ACTIVE');
    if (k >= 0) return t[k];
  }
  return t.length ? t[0] : 0;
}

function num(v) { return typeof v === 'number' && isFinite(v) ? v : null; }

// Rows of the metrics table: [label, value of a session's metrics JSON, display scale, digits, better].
function metricRows() {
  const rows = [['felt score', (m) => m.felt_score, 1, 4, 'lower']];
  CHANNELS.forEach((ch, i) => {
    const rot = i >= 3;
    const name = (rot ? 'ω' : 'f') + '_' + ch.slice(2);
    rows.push([name + ' RMSE [' + (rot ? 'deg/s' : 'm/s²') + ']', (m) => m[ch] && m[ch].rmse, rot ? RAD2DEG : 1, rot ? 3 : 4, 'lower']);
  });
  CHANNELS.forEach((ch, i) => {
    const name = (i >= 3 ? 'ω' : 'f') + '_' + ch.slice(2);
    rows.push([name + ' correlation', (m) => m[ch] && m[ch].correlation, 1, 3, 'higher']);
  });
  return rows;
}

function renderMetrics(a, b) {
  const tbody = $('compare-metrics').tBodies[0];
  tbody.textContent = '';
  for (const [label, get, scale, digits, better] of metricRows()) {
    const va = num(get(a.info.metrics || {})), vb = num(get(b.info.metrics || {}));
    const tr = document.createElement('tr');
    tr.dataset.metric = label;
    const cells = [label, va === null ? '—' : fixed(va * scale, digits), vb === null ? '—' : fixed(vb * scale, digits)];
    let diff = '—', verdict = '';
    if (va !== null && vb !== null) {
      const d = (vb - va) * scale;
      diff = (d > 0 ? '+' : '') + fixed(d, digits);
      if (Number(fixed(d, digits)) !== 0) verdict = (d < 0) === (better === 'lower') ? 'better' : 'worse';
    }
    cells.push(diff);
    cells.forEach((text, i) => {
      const td = document.createElement('td');
      td.textContent = text;
      if (i === 1) td.className = 'cmp-a';
      if (i === 2) td.className = 'cmp-b';
      if (i === 3 && verdict) { td.className = 'cmp-' + verdict; td.title = 'B is ' + verdict + ' (' + better + ' is better)'; }
      tr.appendChild(td);
    });
    tbody.appendChild(tr);
  }
  const seg = $('compare-segments').tBodies[0];
  seg.textContent = '';
  for (const [name, s] of [['A', a], ['B', b]]) {
    s.seg.segments.forEach((g, i) => {
      const tr = document.createElement('tr');
      tr.dataset.session = name;
      tr.dataset.segment = String(i);
      for (const text of [name + ' · ' + s.id, String(i + 1), g.algorithm, String(g.active),
        g.felt_score === null ? '—' : fixed(g.felt_score, 4)]) {
        const td = document.createElement('td');
        td.textContent = text;
        tr.appendChild(td);
      }
      tr.firstChild.className = name === 'A' ? 'cmp-a' : 'cmp-b';
      seg.appendChild(tr);
    });
  }
}

// Two tables on one ascending x axis, every row of each kept (uPlot.join keys rows by x and so would
// merge two rows of a session that share a time: one run of the browser test lost a row that way
// with it); `undefined` where a table has no row.
function merge(xa, ya, xb, yb) {
  const x = [], out = ya.concat(yb).map(() => []);
  let i = 0, j = 0;
  while (i < xa.length || j < xb.length) {
    const fromA = j >= xb.length || (i < xa.length && xa[i] <= xb[j]);
    x.push(fromA ? xa[i] : xb[j]);
    ya.forEach((y, s) => out[s].push(fromA ? y[i] : undefined));
    yb.forEach((y, s) => out[ya.length + s].push(fromA ? undefined : y[j]));
    if (fromA) i++; else j++;
  }
  return [x].concat(out);
}

function renderCharts() {
  const { a, b } = loaded;
  const align = $('compare-align').value;
  let oa = origin(a, 'active'), ob = origin(b, 'active');
  if (align === 'start') { oa = origin(a, 'start'); ob = origin(b, 'start'); }
  if (align === 'motion' && loaded.motion) { oa = origin(a, 'active'); ob = oa - loaded.motion.shift; }
  for (const u of charts) u.destroy();
  charts.length = 0;
  const host = $('compare-charts');
  host.textContent = '';
  const xa = a.seg.t.map((t) => t - oa), xb = b.seg.t.map((t) => t - ob);
  const axisLabel = align === 'start' ? 'time since the session\u2019s start [s]' : align === 'motion' ?
    'time since A\u2019s first ACTIVE row, B shifted to match the car\u2019s motion [s]' : 'time since the session\u2019s first ACTIVE row [s]';
  for (let ch = 0; ch < 6; ch++) {
    const k = ch < 3 ? 1 : RAD2DEG;
    const scaled = (v) => v.map((x) => x * k);
    const data = merge(xa, [scaled(a.seg.felt[ch]), scaled(a.seg.felt[ch + 6])], xb, [scaled(b.seg.felt[ch]), scaled(b.seg.felt[ch + 6])]);
    const el = document.createElement('div');
    el.className = 'chart';
    el.dataset.channel = CHANNELS[ch];
    host.appendChild(el);
    const value = (uu, v) => fmt(v, 2);
    const u = new uPlot({
      title: LABELS[ch], width: chartWidth(el), height: CHART_HEIGHT,
      cursor: { sync: { key: 'compare' } },
      scales: { x: { time: false } },
      axes: axes(axisLabel, ''),
      series: [{ label: 't [s]', value: value },
        { label: 'A car', stroke: COLORS.A, width: 1, dash: [4, 3], value: value },
        { label: 'A platform', stroke: COLORS.A, width: 1.5, value: value },
        { label: 'B car', stroke: COLORS.B, width: 1, dash: [4, 3], value: value },
        { label: 'B platform', stroke: COLORS.B, width: 1.5, value: value }],
    }, data, el);
    charts.push(u);
  }
  state.compare = { a: a.id, b: b.id, align: align, origins: [oa, ob], charts: charts };
}

// Whether the two sessions cover the same motion, said above the deltas.
function renderCoverage(m) {
  const el = $('compare-warning');
  const same = m && m.r >= SAME_MOTION_R;
  el.className = 'compare-warning ' + (same ? 'compare-same' : 'compare-different');
  el.dataset.same = same ? 'true' : 'false';
  el.textContent = !m ? 'A and B cannot be aligned (too few ACTIVE rows): their score differences may compare different motion.' :
    same ? 'Same motion: the car\u2019s felt f_x and f_y agree at r = ' + fixed(m.r, 3) + ' over ' + fixed(m.overlap_s, 1) +
      ' s with B shifted by ' + fixed(m.shift, 1) + ' s; the differences compare the algorithms.' :
    'NOT THE SAME MOTION: the car\u2019s felt f_x and f_y of A and B agree at best at r = ' + fixed(m.r, 2) +
      ' (over ' + fixed(m.overlap_s, 1) + ' s): they are different stretches of driving, and the score differences B − A mostly compare the drives, not the algorithms.';
  $('compare-metrics').classList.toggle('not-comparable', !same);
}

async function openCompare() {
  if (picked.length !== 2) return;
  const view = $('compare-view');
  view.hidden = false;
  $('compare-title').textContent = 'A ' + picked[0] + ' · B ' + picked[1];
  $('compare-note').textContent = 'loading…';
  try {
    const [a, b] = await Promise.all([loadOne(picked[0]), loadOne(picked[1])]);
    loaded = { a: a, b: b };
  } catch (e) {
    $('compare-note').textContent = 'could not load: ' + e.message;
    return;
  }
  const { a, b } = loaded;
  $('compare-title').textContent = 'A ' + a.id + ' (' + (a.info.algorithms || []).join(', ') + ') · B ' + b.id + ' (' +
    (b.info.algorithms || []).join(', ') + ')';
  $('compare-note').textContent = a.seg.t.length + ' and ' + b.seg.t.length + ' rows · dashed: the car, solid: the platform · drag to zoom';
  loaded.motion = alignByMotion(a, b);
  renderCoverage(loaded.motion);
  renderMetrics(a, b);
  renderCharts();
  view.scrollIntoView({ block: 'start' });
}

export function startCompare() {
  $('sessions').addEventListener('change', (e) => {
    if (e.target.matches('input.compare-pick')) onPick(e.target);
  });
  on('sessions-listed', (list) => {
    // A session that is gone (or recording again) cannot be compared.
    const closed = new Set(list.filter((s) => !(s.recording || s.open)).map((s) => String(s.id)));
    for (let i = picked.length - 1; i >= 0; i--) if (!closed.has(picked[i])) picked.splice(i, 1);
    syncPicks();
  });
  $('compare-sessions').addEventListener('click', openCompare);
  $('compare-align').addEventListener('change', () => { if (loaded) renderCharts(); });
  $('compare-close').addEventListener('click', () => { $('compare-view').hidden = true; });
  syncPicks();
}
