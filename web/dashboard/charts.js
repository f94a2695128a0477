// The live charts (uPlot): felt specific force and angular velocity, car against platform with the
// perception thresholds and false cues shaded, and the motion commands against the platform's
// limits; pause, zoom and the time window; the look shared by every chart of the page.
import uPlot from 'uplot';
import { $, COLORS, DOFS, RAD2DEG, state, on } from './state.js';
import { fixed, fmt, isAngle, num } from './format.js';
import { live, thresholds } from './history.js';
import { catalogue } from './signals.js';
import { holds, rulesOn } from './alerts.js';
import { EVENT_COLORS } from './events.js';

// The live views are drawn together at most this often (main.js): with the stream's 25 frames a
// second, every second frame (12.5 a second); a late animation frame still leaves every chart
// above 10 redraws a second.
export const RENDER_INTERVAL_MS = 70;
const CHART_MIN_MS = RENDER_INTERVAL_MS - 17;   // the charts' own bound (a replay steps at 60 Hz): one animation frame's slack

// A chart out of view (scrolled away, or its panel hidden) is not redrawn: its data are kept
// current (c.data) and it is drawn as soon as it comes within 200 px of the view.
const inView = typeof IntersectionObserver === 'function' ? new IntersectionObserver((entries) => {
  for (const e of entries) {
    const c = charts.find((x) => x.el === e.target);
    if (!c) continue;
    c.visible = e.isIntersecting;
    if (c.visible && !state.paused) setChartData(c, false);
  }
}, { rootMargin: '200px' }) : null;

export const charts = [];   // {u, kind, index, el, title, data}
// The history the charts draw: the live one, or a replay (timeline.js).
let source = live;
export function chartSource() { return source; }
export function setChartSource(h) {
  source = h;
  lastChartDraw = 0;
  if (!state.paused) drawCharts(performance.now());
}

// Nice steps so that every chart shows at least three labelled ticks (uPlot's default spacing
// left ±1.6 m/s² with only "0").
export function niceSplits(u, axisIdx, min, max) {
  const span = max - min;
  if (!(span > 0) || !isFinite(span)) return [min];
  const raw = span / 4;
  const p = Math.pow(10, Math.floor(Math.log10(raw)));
  const m = raw / p;
  const step = (m <= 1 ? 1 : m <= 2 ? 2 : m <= 2.5 ? 2.5 : m <= 5 ? 5 : 10) * p;
  const out = [];
  for (let v = Math.ceil(min / step - 1e-9) * step; v <= max + 1e-9 * span; v += step) out.push(Math.abs(v) < step * 1e-9 ? 0 : v);
  return out;
}
// As few decimals as show every tick exactly (42.5 is not "43").
export function tickText(u, vals) {
  let d = 0;
  const exact = (v) => Math.abs(v * Math.pow(10, d) - Math.round(v * Math.pow(10, d))) < 1e-6 * Math.pow(10, d);
  while (d < 4 && !vals.every(exact)) d++;
  return vals.map((v) => fixed(v, d));
}

// A constant series (a threshold, a limit) as the one straight line uPlot's linear path builder
// makes of it point by point (thousands of points a redraw, 24 such series on the page).
export function levelPath(u, sidx, i0, i1) {
  const t = u.data[0], y = u.data[sidx];
  if (i0 === null || i1 === null || i0 === undefined || i1 === undefined || !y || typeof y[i0] !== 'number') return null;
  const py = u.valToPos(y[i0], 'y', true);
  const stroke = new Path2D();
  stroke.moveTo(u.valToPos(t[i0], 'x', true), py);
  stroke.lineTo(u.valToPos(t[i1], 'x', true), py);
  return { stroke: stroke, fill: null, clip: null, band: null, gaps: null, flags: 0 };
}

function symmetricRange(minHalf) {
  return (u, lo, hi) => {
    if (lo === null || hi === null || !isFinite(lo) || !isFinite(hi)) return [-minHalf, minHalf];
    const half = Math.max(Math.abs(lo), Math.abs(hi)) * 1.1;
    const h = Math.max(half, minHalf);
    return [-h, h];
  };
}
function paddedRange(minHalf) {
  return (u, lo, hi) => {
    if (lo === null || hi === null || !isFinite(lo) || !isFinite(hi)) return [-minHalf, minHalf];
    const pad = Math.max((hi - lo) * 0.06, minHalf * 0.05);
    return [lo - pad, hi + pad];
  };
}

// Live: the chosen window, filling from the left, then scrolling. Paused: the frozen view (zoom).
export function liveWindow() {
  const h = source;
  if (h.tmax === null || !h.buf.t.length) return { min: 0, max: state.windowS };
  const lo = Math.max(h.tmax - state.windowS, h.buf.t[0]);
  return { min: lo, max: lo + state.windowS };
}
function xRange() {
  const v = state.paused && state.view ? state.view : liveWindow();
  return [v.min, v.max];
}

export function chartWidth(el) { return Math.max(160, Math.floor(el.clientWidth) - 2); }
export const CHART_HEIGHT = window.innerWidth >= 1900 ? 240 : 170;   // a wall display gets taller charts

// An operator's marker: its note at the top of the line (canvas text: nothing to escape).
// On the side of the line with more room inside the plot (`left`, `right`: its edges), shortened
// to fit there.
export function markerLabel(cx, x, top, text, left, right) {
  cx.save();
  cx.setLineDash([]);
  cx.fillStyle = EVENT_COLORS.marker;
  cx.font = '11px system-ui, sans-serif';
  cx.textBaseline = 'alphabetic';
  const toRight = right - x >= x - left;
  const room = (toRight ? right - x : x - left) - 4;
  let body = text.length > 24 ? text.slice(0, 23) : text;
  let label = '⚑ ' + body + (body.length < text.length ? '…' : '');
  while (body.length > 1 && cx.measureText(label).width > room) {
    body = body.slice(0, -1);
    label = '⚑ ' + body + '…';
  }
  cx.textAlign = toRight ? 'left' : 'right';
  cx.fillText(label, toRight ? x + 3 : x - 3, top + 11);
  cx.restore();
}

// Shaded spans where cue[i] === 1 (false cues) over the plot of u, t = u.data[0].
export function shadeRuns(u, t, cue, fill) {
  const cx = u.ctx;
  const top = u.bbox.top, height = u.bbox.height;
  const xmin = u.scales.x.min, xmax = u.scales.x.max;
  cx.fillStyle = fill || 'rgba(214, 69, 69, 0.16)';
  let start = -1;
  for (let i = 0; i <= t.length; i++) {
    const on = i < t.length && cue[i] === 1;
    if (on && start < 0) start = i;
    if (!on && start >= 0) {
      const t0 = t[start], t1 = t[Math.min(i, t.length - 1)];
      if (t1 >= xmin && t0 <= xmax) {
        const x0 = u.valToPos(Math.max(t0, xmin), 'x', true), x1 = u.valToPos(Math.min(t1, xmax), 'x', true);
        cx.fillRect(x0, top, Math.max(2, x1 - x0), height);
      }
      start = -1;
    }
  }
}

// The alert rules on a custom chart's signals: the threshold as a red dashed line, and the time
// the rule held shaded.
function drawRules(c, u) {
  const cx = u.ctx;
  c.paths.forEach((p, k) => {
    const data = u.data[k + 1];
    for (const r of rulesOn(p)) {
      const v = r.above !== undefined ? r.above : r.below;
      shadeRuns(u, u.data[0], data.map((x) => (holds(r, x) ? 1 : 0)), 'rgba(180, 35, 24, 0.14)');
      const y = Math.round(u.valToPos(v, 'y', true)) + 0.5;
      if (y < u.bbox.top || y > u.bbox.top + u.bbox.height) continue;
      cx.strokeStyle = '#b42318';
      cx.lineWidth = 1;
      cx.setLineDash([6, 3]);
      cx.beginPath();
      cx.moveTo(u.bbox.left, y);
      cx.lineTo(u.bbox.left + u.bbox.width, y);
      cx.stroke();
    }
  });
}

// Markers for the page's events (vertical lines) and false cues (shaded spans) on every chart.
function drawOverlays(c) {
  return (u) => {
    const ctx2 = u.ctx;
    const top = u.bbox.top, height = u.bbox.height;
    const xmin = u.scales.x.min, xmax = u.scales.x.max;
    ctx2.save();
    if (c.cue) shadeRuns(u, u.data[0], c.cue());
    if (c.kind === 'custom') drawRules(c, u);
    let markers = 0;   // labels of nearby markers on three rows
    for (const e of state.events) {
      if (typeof e.t !== 'number' || e.t < xmin || e.t > xmax) continue;
      const x = Math.round(u.valToPos(e.t, 'x', true)) + 0.5;
      ctx2.strokeStyle = EVENT_COLORS[e.kind] || '#616e7c';
      ctx2.lineWidth = 1;
      ctx2.setLineDash([3, 3]);
      ctx2.beginPath();
      ctx2.moveTo(x, top);
      ctx2.lineTo(x, top + height);
      ctx2.stroke();
      if (e.kind === 'marker') markerLabel(ctx2, x, top + 12 * (markers++ % 3), e.text, u.bbox.left, u.bbox.left + u.bbox.width);
    }
    ctx2.restore();
  };
}

// The y axis as wide as its widest tick label (uPlot's fixed 50 px cut the minus sign of
// "−0.025" off): the labels measured in the axis font, plus the tick, the gap and the axis title.
export const AXIS_FONT = '12px system-ui, sans-serif';
const TICK = 4, GAP = 5, LABEL_SIZE = 14;
let measureCtx = null;
export function textWidth(text, font) {
  if (!measureCtx) measureCtx = document.createElement('canvas').getContext('2d');
  measureCtx.font = font;
  return measureCtx.measureText(text).width;
}
// It only grows (the plot does not shift sideways each time the labels change).
function yAxisSize(u, values, axisIdx, cycleNum) {
  const axis = u.axes[axisIdx];
  if (cycleNum > 1) return axis._size;   // settled: no oscillation between two widths
  let w = 0;
  for (const v of values || []) w = Math.max(w, textWidth(v, AXIS_FONT));
  // At least room for "−0.025" (the widest of the usual labels), so that it rarely grows at all.
  axis.widest = Math.max(axis.widest || 0, Math.ceil(Math.max(w, textWidth("-0.025", AXIS_FONT))) + TICK + GAP + 3 + (axis.label ? LABEL_SIZE : 0));
  return axis.widest;
}

// The x axis and y axis of every chart of the page.
export function axes(xLabel, yLabel) {
  return [
    { size: 34, space: 50, label: xLabel, labelSize: 12, labelGap: 0, font: AXIS_FONT,
      labelFont: '11px system-ui, sans-serif', values: tickText,
      stroke: COLORS.axis, grid: { stroke: COLORS.grid }, ticks: { size: TICK, stroke: COLORS.grid } },
    { size: yAxisSize, gap: GAP, label: yLabel, labelSize: LABEL_SIZE, font: AXIS_FONT, splits: niceSplits, values: tickText,
      stroke: COLORS.axis, grid: { stroke: COLORS.grid }, ticks: { size: TICK, stroke: COLORS.grid } },
  ];
}

function makeChart(container, title, unit, series, yRange, kind, index) {
  const el = document.createElement('div');
  el.className = 'chart';
  el.dataset.kind = kind;
  el.dataset.index = String(index);
  container.appendChild(el);
  const digits = unit === 'm' ? 3 : 2;
  const c = { kind: kind, index: index, el: el, title: title };
  if (kind === 'force') c.cue = () => (c.data ? c.data[c.data.length - 1] : source.buf.cueF[index]);
  if (kind === 'rotation') c.cue = () => (c.data ? c.data[c.data.length - 1] : source.buf.cueW[index]);
  const opts = {
    title: title,
    width: chartWidth(el),
    height: CHART_HEIGHT,
    cursor: { drag: { x: true, y: false, setScale: false }, points: { show: false }, sync: { key: 'otolith' } },
    legend: { live: true },
    select: { show: true },
    scales: {
      x: { time: false, range: xRange },
      y: { range: yRange },
    },
    axes: axes('time since server start [s]', unit),
    series: [{ label: 't [s]', value: (u, v) => fmt(v, 2) }].concat(series.map((s) => Object.assign({
      width: 1.5, points: { show: false }, spanGaps: false, value: (u, v) => fmt(v, digits),
    }, s))),
    hooks: {
      draw: [drawOverlays(c)],
      setSelect: [(u) => {
        if (u.select.width < 4) return;
        const min = u.posToVal(u.select.left, 'x'), max = u.posToVal(u.select.left + u.select.width, 'x');
        u.setSelect({ left: 0, top: 0, width: 0, height: 0 }, false);
        zoomTo(min, max);
      }],
    },
  };
  const data = [source.buf.t].concat(series.map(() => []));
  const u = new uPlot(opts, data, el);
  c.u = u;
  // A text alternative: the chart is a figure named by its title, described by what it shows.
  el.setAttribute('role', 'figure');
  el.setAttribute('aria-label', describeTitle(kind, title, unit));
  c.desc = document.createElement('p');
  c.desc.className = 'sr-only';
  c.desc.id = 'chart-desc-' + kind + '-' + index;
  c.desc.textContent = 'no data yet';
  el.appendChild(c.desc);
  el.setAttribute('aria-describedby', c.desc.id);
  // The second line of a pair (limits, thresholds) needs no legend entry of its own.
  const entries = u.root.querySelectorAll('.u-legend .u-series');
  for (const e of entries) if (/^\s*(min|−threshold)/.test(e.textContent)) e.style.display = 'none';
  u.over.addEventListener('dblclick', () => { if (state.paused) zoomTo(null, null); });
  c.visible = true;
  charts.push(c);
  if (inView) inView.observe(el);
  return u;
}

function describeTitle(kind, title, unit) {
  if (kind === 'custom') return 'Chart of ' + title + (unit ? ' [' + unit + ']' : '');
  return (kind === 'force' ? 'Felt specific force ' : kind === 'rotation' ? 'Felt angular velocity ' : 'Motion command ') +
    title + ' [' + unit + ']' + (kind === 'command' ? ' against the platform\u2019s limits' : ', car against platform');
}

// What a chart shows, in words: the latest values, the range over the view and the false cues
// in it (refreshed every 2 s: the text alternative of the canvas, for a screen reader).
function lastIn(a) {
  for (let i = a.length - 1; i >= 0; i--) if (typeof a[i] === 'number') return a[i];
  return null;
}
function rangeIn(t, a, lo, hi) {
  let min = Infinity, max = -Infinity;
  for (let i = 0; i < t.length; i++) if (t[i] >= lo && t[i] <= hi && typeof a[i] === 'number') { min = Math.min(min, a[i]); max = Math.max(max, a[i]); }
  return min <= max ? [min, max] : null;
}
export function describeChart(c) {
  const d = c.data;
  if (!d || !d[0].length) return 'no data yet';
  const lo = c.u.scales.x.min, hi = c.u.scales.x.max;
  if (typeof lo !== 'number' || typeof hi !== 'number') return 'no data yet';
  if (c.kind === 'custom') {
    return ['from ' + fixed(lo, 1) + ' to ' + fixed(hi, 1) + ' s'].concat(c.paths.map((p, k) => {
      const s = catalogue.get(p) || { label: p, unit: '' };
      const v = lastIn(d[k + 1]);
      return s.label + ' ' + (v === null ? 'no value' : fmt(v, 3) + (s.unit ? ' ' + s.unit : ''));
    })).join('; ');
  }
  const unit = c.kind === 'force' ? ' m/s²' : c.kind === 'rotation' ? ' deg/s' : isAngle(DOFS[c.index]) ? ' deg' : ' m';
  const digits = unit === ' m' ? 3 : 2;
  const parts = ['from ' + fixed(lo, 1) + ' to ' + fixed(hi, 1) + ' s' + (state.paused ? ' (paused)' : '')];
  const names = c.kind === 'command' ? ['command'] : ['car', 'platform'];
  names.forEach((name, k) => {
    const v = lastIn(d[k + 1]), r = rangeIn(d[0], d[k + 1], lo, hi);
    parts.push(name + ' ' + (v === null ? 'no value' : fmt(v, digits) + unit) + (r ? ' (between ' + fmt(r[0], digits) + ' and ' + fmt(r[1], digits) + ')' : ''));
  });
  if (c.kind === 'command') {
    if (typeof d[2][0] === 'number') parts.push('limits ' + fmt(d[3][0], digits) + ' to ' + fmt(d[2][0], digits) + unit);
  } else {
    parts.push('perception threshold ±' + fmt(d[3][0], 2) + unit);
    const cue = d[d.length - 1];
    let runs = 0;
    for (let i = 0; i < cue.length; i++) if (cue[i] === 1 && (i === 0 || cue[i - 1] !== 1) && d[0][i] >= lo && d[0][i] <= hi) runs++;
    parts.push(runs ? runs + ' false cue' + (runs > 1 ? 's' : '') + ' in view' : 'no false cue in view');
  }
  return parts.join('; ');
}
export function describeCharts() {
  for (const c of charts) {
    const text = describeChart(c);
    if (c.desc.textContent !== text) c.desc.textContent = text;
  }
}

// A chart of any signals of the stream (signals.js paths), in `container`; c.paths may be changed
// and the chart made again (makeCustomChart with the same container).
export function makeCustomChart(container, paths, id) {
  const sig = paths.map((p) => catalogue.get(p) || { path: p, label: p, unit: '' });
  const units = [...new Set(sig.map((s) => s.unit).filter((u) => u))];
  const palette = [COLORS.command, COLORS.platform, '#0f766e', '#a35f00', '#6d28d9', COLORS.car, '#b5179e', '#15803d'];
  const title = sig.length ? sig.map((s) => s.label).join(', ') : 'no signal yet';
  const series = sig.map((s, i) => ({ label: s.label + (s.unit ? ' [' + s.unit + ']' : ''), stroke: palette[i % palette.length] }));
  makeChart(container, title, units.join(', '), series, paddedRange(units.length === 1 && units[0] === '%' ? 1 : 0.01), 'custom', id);
  const c = charts[charts.length - 1];
  c.paths = paths.slice();
  lastChartDraw = 0;
  setChartData(c, state.paused);
  if (state.paused && state.view) c.u.setScale('x', state.view);
  return c;
}
export function removeChart(c) {
  const i = charts.indexOf(c);
  if (i >= 0) charts.splice(i, 1);
  if (inView) inView.unobserve(c.el);
  c.u.destroy();
  c.el.remove();
}

export function buildCharts() {
  const force = $('charts-force'), rot = $('charts-rotation'), cmd = $('charts-command');
  const names = ['x', 'y', 'z'];
  const thresholdStyle = { stroke: '#c77700', width: 1, dash: [2, 3], paths: levelPath };
  for (let i = 0; i < 3; i++) {
    makeChart(force, 'f' + names[i], 'm/s²', [
      { label: 'car', stroke: COLORS.car },
      { label: 'platform', stroke: COLORS.platform },
      Object.assign({ label: 'threshold ±' + thresholds().f[i], value: () => '' }, thresholdStyle),
      Object.assign({ label: '−threshold' }, thresholdStyle),
    ], symmetricRange(0.5), 'force', i);
  }
  for (let i = 0; i < 3; i++) {
    makeChart(rot, 'ω' + names[i], 'deg/s', [
      { label: 'car', stroke: COLORS.car },
      { label: 'platform', stroke: COLORS.platform },
      Object.assign({ label: 'threshold ±' + thresholds().w[i], value: () => '' }, thresholdStyle),
      Object.assign({ label: '−threshold' }, thresholdStyle),
    ], symmetricRange(5), 'rotation', i);
  }
  for (let i = 0; i < 6; i++) {
    const dof = DOFS[i];
    const unit = isAngle(dof) ? 'deg' : 'm';
    makeChart(cmd, dof, unit, [
      { label: 'command', stroke: COLORS.command },
      { label: 'limits', stroke: COLORS.limit, width: 1, dash: [5, 4], value: () => '', paths: levelPath },
      { label: 'min', stroke: COLORS.limit, width: 1, dash: [5, 4], paths: levelPath },
    ], paddedRange(isAngle(dof) ? 1 : 0.01), 'command', i);
  }
  // An event (a marker above all) shows on the charts at once, paused ones too.
  on('events', (ev) => { if (ev.kind === 'marker') for (const c of charts) c.u.redraw(false); });
  let resizeTimer = 0;
  window.addEventListener('resize', () => {
    clearTimeout(resizeTimer);
    resizeTimer = setTimeout(() => {
      for (const c of charts) c.u.setSize({ width: chartWidth(c.el), height: CHART_HEIGHT });
    }, 150);
  });
  renderChartTools();
  setInterval(describeCharts, 2000);
}

function limitOf(dof) {
  const l = state.config && state.config.limits && state.config.limits[dof];
  if (!l || num(l.min) === null || num(l.max) === null) return null;
  const k = isAngle(dof) ? RAD2DEG : 1;
  return { min: l.min * k, max: l.max * k };
}

function constant(v, n) {
  const a = new Array(n);
  a.fill(v);
  return a;
}
// The constant columns (thresholds, limits) of a live chart, kept and resized rather than made
// anew at every redraw (24 columns of up to 4,500 values, 12 times a second).
function constantOf(c, k, v, n) {
  if (!c.consts) c.consts = [];
  let a = c.consts[k];
  if (!a || a[0] !== v) a = c.consts[k] = constant(v, n);
  else if (a.length > n) a.length = n;
  else while (a.length < n) a.push(v);
  return a;
}

// The data of one chart; copies while paused (the live buffers keep growing underneath).
function chartData(c, copy) {
  const buf = source.buf;
  const n = buf.t.length;
  const cp = (a) => (copy ? a.slice() : a);
  const k = (i, v) => (copy ? constant(v, n) : constantOf(c, i, v, n));
  if (c.kind === 'force') {
    return [cp(buf.t), cp(buf.carF[c.index]), cp(buf.platF[c.index]), k(0, thresholds().f[c.index]),
      k(1, -thresholds().f[c.index]), cp(buf.cueF[c.index])];
  }
  if (c.kind === 'rotation') {
    return [cp(buf.t), cp(buf.carW[c.index]), cp(buf.platW[c.index]), k(0, thresholds().w[c.index]),
      k(1, -thresholds().w[c.index]), cp(buf.cueW[c.index])];
  }
  if (c.kind === 'custom') {
    const cols = source.signals.cols;
    return [cp(buf.t)].concat(c.paths.map((p) => (cols.has(p) ? cp(cols.get(p)) : constant(null, n))));
  }
  const lim = limitOf(DOFS[c.index]);
  return [cp(buf.t), cp(buf.pose[c.index]), k(0, lim ? lim.max : null), k(1, lim ? lim.min : null)];
}
function setChartData(c, copy) {
  const d = chartData(c, copy);
  c.data = d;
  // The false-cue column is drawn by the overlay hook, not as a series.
  c.u.setData(c.kind === 'force' || c.kind === 'rotation' ? d.slice(0, d.length - 1) : d);
}

let lastChartDraw = 0;
// Redraws the live charts in view unless paused or drawn less than CHART_MIN_MS ago (false then);
// those out of view get their data only.
export function drawCharts(now) {
  if (state.paused) return true;
  if (now - lastChartDraw < CHART_MIN_MS) return false;
  lastChartDraw = now;
  for (const c of charts) {
    if (c.visible) setChartData(c, false);
    else c.data = chartData(c, false);
  }
  return true;
}
// Redraws the charts now (a seek, a new source), whenever they were drawn last.
export function redrawCharts() {
  lastChartDraw = 0;
  drawCharts(performance.now());
}

// ---------------------------------------------------------------- pause, zoom, window

export function setPaused(paused) {
  if (paused === state.paused) return;
  state.paused = paused;
  if (paused) {
    state.view = liveWindow();
    for (const c of charts) setChartData(c, true);
  } else {
    state.view = null;
    lastChartDraw = 0;
    drawCharts(performance.now());
  }
  renderChartTools();
}
export function zoomTo(min, max) {
  if (!state.paused) setPaused(true);
  if (min === null || !(max > min)) {
    const t = charts.length && charts[0].data ? charts[0].data[0] : source.buf.t;
    const end = t.length ? t[t.length - 1] : 0;
    state.view = { min: t.length ? t[0] : 0, max: Math.max(end, t.length ? t[0] + 1 : 1) };
  } else {
    state.view = { min: min, max: max };
  }
  for (const c of charts) c.u.setScale('x', state.view);
  renderChartTools();
}
export function setWindow(s) {
  state.windowS = s;
  $('window').value = String(s);
  if (state.paused) {
    const end = state.view ? state.view.max : source.tmax;
    state.view = { min: end - s, max: end };
    for (const c of charts) c.u.setScale('x', state.view);
  } else {
    lastChartDraw = 0;
    drawCharts(performance.now());
  }
  renderChartTools();
}
export function renderChartTools() {
  const b = $('pause');
  b.textContent = state.paused ? 'Resume' : 'Pause';
  b.classList.toggle('primary', state.paused);
  const el = $('chart-state');
  if (state.paused && state.view) {
    el.textContent = 'paused · showing ' + fixed(state.view.min, 1) + '–' + fixed(state.view.max, 1) + ' s';
    el.className = 'chart-state chart-paused';
  } else {
    el.textContent = 'live · last ' + state.windowS + ' s';
    el.className = 'chart-state';
  }
  document.body.classList.toggle('charts-paused', state.paused);
}
