// The live charts (uPlot): felt specific force and angular velocity, car against platform with the
// perception thresholds and false cues shaded, and the motion commands against the platform's
// limits; pause, zoom and the time window; the look shared by every chart of the page.
import uPlot from 'uplot';
import { $, COLORS, DOFS, RAD2DEG, state, on } from './state.js';
import { fixed, fmt, isAngle, num } from './format.js';
import { buf, F_THRESHOLD, W_THRESHOLD } from './history.js';
import { EVENT_COLORS } from './events.js';

const CHART_INTERVAL_MS = 80;    // redraw the charts at most this often (they cost the most)

export const charts = [];   // {u, kind, index, el, title, data}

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
  if (state.tmax === null || !buf.t.length) return { min: 0, max: state.windowS };
  const lo = Math.max(state.tmax - state.windowS, buf.t[0]);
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

// Markers for the page's events (vertical lines) and false cues (shaded spans) on every chart.
function drawOverlays(c) {
  return (u) => {
    const ctx2 = u.ctx;
    const top = u.bbox.top, height = u.bbox.height;
    const xmin = u.scales.x.min, xmax = u.scales.x.max;
    ctx2.save();
    if (c.cue) shadeRuns(u, u.data[0], c.cue());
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

// The x axis and y axis of every chart of the page.
export function axes(xLabel, yLabel) {
  return [
    { size: 34, space: 50, label: xLabel, labelSize: 12, labelGap: 0,
      labelFont: '11px system-ui, sans-serif', values: tickText,
      stroke: COLORS.axis, grid: { stroke: COLORS.grid }, ticks: { size: 4, stroke: COLORS.grid } },
    { size: 50, label: yLabel, labelSize: 14, splits: niceSplits, values: tickText, stroke: COLORS.axis,
      grid: { stroke: COLORS.grid }, ticks: { size: 4, stroke: COLORS.grid } },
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
  if (kind === 'force') c.cue = () => (c.data ? c.data[c.data.length - 1] : buf.cueF[index]);
  if (kind === 'rotation') c.cue = () => (c.data ? c.data[c.data.length - 1] : buf.cueW[index]);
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
  const data = [buf.t].concat(series.map(() => []));
  const u = new uPlot(opts, data, el);
  c.u = u;
  // The second line of a pair (limits, thresholds) needs no legend entry of its own.
  const entries = u.root.querySelectorAll('.u-legend .u-series');
  for (const e of entries) if (/^\s*(min|−threshold)/.test(e.textContent)) e.style.display = 'none';
  u.over.addEventListener('dblclick', () => { if (state.paused) zoomTo(null, null); });
  charts.push(c);
  return u;
}

export function buildCharts() {
  const force = $('charts-force'), rot = $('charts-rotation'), cmd = $('charts-command');
  const names = ['x', 'y', 'z'];
  const thresholdStyle = { stroke: '#c77700', width: 1, dash: [2, 3] };
  for (let i = 0; i < 3; i++) {
    makeChart(force, 'f' + names[i], 'm/s²', [
      { label: 'car', stroke: COLORS.car },
      { label: 'platform', stroke: COLORS.platform },
      Object.assign({ label: 'threshold ±' + F_THRESHOLD[i], value: () => '' }, thresholdStyle),
      Object.assign({ label: '−threshold' }, thresholdStyle),
    ], symmetricRange(0.5), 'force', i);
  }
  for (let i = 0; i < 3; i++) {
    makeChart(rot, 'ω' + names[i], 'deg/s', [
      { label: 'car', stroke: COLORS.car },
      { label: 'platform', stroke: COLORS.platform },
      Object.assign({ label: 'threshold ±' + W_THRESHOLD[i], value: () => '' }, thresholdStyle),
      Object.assign({ label: '−threshold' }, thresholdStyle),
    ], symmetricRange(5), 'rotation', i);
  }
  for (let i = 0; i < 6; i++) {
    const dof = DOFS[i];
    const unit = isAngle(dof) ? 'deg' : 'm';
    makeChart(cmd, dof, unit, [
      { label: 'command', stroke: COLORS.command },
      { label: 'limits', stroke: COLORS.limit, width: 1, dash: [5, 4], value: () => '' },
      { label: 'min', stroke: COLORS.limit, width: 1, dash: [5, 4] },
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

// The data of one chart; copies while paused (the live buffers keep growing underneath).
function chartData(c, copy) {
  const n = buf.t.length;
  const cp = (a) => (copy ? a.slice() : a);
  if (c.kind === 'force') {
    return [cp(buf.t), cp(buf.carF[c.index]), cp(buf.platF[c.index]), constant(F_THRESHOLD[c.index], n),
      constant(-F_THRESHOLD[c.index], n), cp(buf.cueF[c.index])];
  }
  if (c.kind === 'rotation') {
    return [cp(buf.t), cp(buf.carW[c.index]), cp(buf.platW[c.index]), constant(W_THRESHOLD[c.index], n),
      constant(-W_THRESHOLD[c.index], n), cp(buf.cueW[c.index])];
  }
  const lim = limitOf(DOFS[c.index]);
  return [cp(buf.t), cp(buf.pose[c.index]), constant(lim ? lim.max : null, n), constant(lim ? lim.min : null, n)];
}
function setChartData(c, copy) {
  const d = chartData(c, copy);
  c.data = d;
  // The false-cue column is drawn by the overlay hook, not as a series.
  c.u.setData(c.kind === 'command' ? d : d.slice(0, d.length - 1));
}

let lastChartDraw = 0;
// Redraws the live charts unless paused or drawn less than CHART_INTERVAL_MS ago (false then).
export function drawCharts(now) {
  if (state.paused) return true;
  if (now - lastChartDraw < CHART_INTERVAL_MS) return false;
  lastChartDraw = now;
  for (const c of charts) setChartData(c, false);
  return true;
}
export const CHART_INTERVAL = CHART_INTERVAL_MS;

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
    const t = charts.length && charts[0].data ? charts[0].data[0] : buf.t;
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
    const end = state.view ? state.view.max : state.tmax;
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
