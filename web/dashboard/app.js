// Otolith live dashboard: one frame every 40 ms over /ws, the HTTP API for everything else.
// Plain ES2017, no build step; uPlot (global `uPlot`) is loaded before this file.
// Frames follow docs/design/frames.md: x forward, y right, z down; angles in rad on the wire.
'use strict';
(function () {
  const KEEP_S = 180;              // history kept in the page (pause, zoom and scroll back over it)
  const WINDOWS_S = [10, 20, 30, 60, 120];
  const CHART_INTERVAL_MS = 80;    // redraw the charts at most this often (they cost the most)
  const SESSIONS_REFRESH_MS = 4000;
  const STALE_AFTER_MS = 1500;     // no frame for this long: the stream is shown as stale
  const LIMITER_HOLD_MS = 1000;    // the limiter banner stays this long after the limiter last acted
  const TAKEOVER_SHOWN_S = 120;    // a takeover of the vehicle input is shown this long (badge, banner)
  const RECONNECT_MIN_MS = 500;
  const RECONNECT_MAX_MS = 8000;
  const USAGE_HIGH = 0.95;         // at or above: a limit is (about to be) hit
  const DOFS = ['x', 'y', 'z', 'roll', 'pitch', 'yaw'];
  const RAD2DEG = 180 / Math.PI;
  // Dark mode follows prefers-color-scheme (read once: the charts' canvas colours are set at creation).
  const DARK = !!(window.matchMedia && window.matchMedia('(prefers-color-scheme: dark)').matches);
  const CAR_COLOR = DARK ? '#e4e7eb' : '#1f2933';
  const AXIS_COLOR = DARK ? '#bcccdc' : '#1f2933';
  const GRID_COLOR = DARK ? '#2f3a46' : '#eceff3';
  const PLATFORM_COLOR = '#d64545';
  const COMMAND_COLOR = '#2563eb';
  const LIMIT_COLOR = '#8a94a6';

  const $ = (id) => document.getElementById(id);

  const state = {
    frames: 0,
    last: null,
    lastFrameAt: 0,
    tmax: null,
    config: null,
    active: null,            // active algorithm as last reported by the server
    algorithmPending: false,
    configAlgorithm: null,   // the algorithm whose parameters the table shows
    sessionsKnown: '',
    lastMode: null,
    conn: 'connecting',      // connecting | live | stale | closed: what the page can honestly claim
    everLive: false,
    lostAt: 0,               // wall-clock ms when the stream was lost (closed or silent)
    lastFrameWall: 0,        // wall-clock ms of the latest frame
    openedAt: 0,             // performance.now() when the socket last opened
    reconnectAt: 0,          // performance.now() of the next connection attempt
    limiterUntil: 0,
    paused: false,
    windowS: 20,
    view: null,              // {min, max} of the x axis while paused (zoom)
  };
  state.frameHooks = [];     // functions of each frame, added by the page's modules (notes.js)
  window.otolithFrames = 0;
  window.otolith = state;    // for the console and the browser test

  // ---------------------------------------------------------------- HTTP

  function authHeaders() {
    let token = null;
    try { token = window.localStorage.getItem('otolithToken'); } catch (e) { token = null; }
    return token ? { Authorization: 'Bearer ' + token } : {};
  }

  // Resolves to {ok, status, body}; never rejects (a network error becomes status 0).
  async function api(method, path, body) {
    const init = { method: method, headers: { Accept: 'application/json' }, cache: 'no-store' };
    if (method !== 'GET') Object.assign(init.headers, authHeaders());
    if (body !== undefined) {
      init.headers['Content-Type'] = 'application/json';
      init.body = JSON.stringify(body);
    }
    let response;
    // 429: an algorithm switch is blending or has just happened (one at a time); the request
    // changed nothing, so it is sent again after Retry-After, a few times at most.
    for (let attempt = 0; ; attempt++) {
      try {
        response = await fetch(path, init);
      } catch (e) {
        return { ok: false, status: 0, body: { error: 'server unreachable (' + e.message + ')' } };
      }
      if (response.status !== 429 || method === 'GET' || attempt >= 4) break;
      const wait = Math.min(5, Math.max(0.2, Number(response.headers.get('Retry-After')) || 1));
      await response.text().catch(() => '');
      await new Promise((resolve) => setTimeout(resolve, wait * 1000));
    }
    let parsed = null;
    const text = await response.text().catch(() => '');
    try { parsed = text ? JSON.parse(text) : null; } catch (e) { parsed = { error: text }; }
    if (!response.ok && !(parsed && parsed.error)) {
      parsed = { error: 'HTTP ' + response.status + (text ? ': ' + text : '') };
    }
    return { ok: response.ok, status: response.status, body: parsed };
  }

  function errorText(result) {
    const b = result.body || {};
    let s = b.error || ('HTTP ' + result.status);
    if (b.field && s.indexOf(b.field) < 0) s = b.field + ': ' + s;
    return s;
  }

  let messageTimer = 0;
  function showMessage(text, kind) {
    const el = $('message');
    el.textContent = text;
    el.className = 'message message-' + (kind || 'info');
    el.hidden = false;
    clearTimeout(messageTimer);
    messageTimer = setTimeout(() => { el.hidden = true; }, kind === 'error' ? 12000 : 4000);
  }

  // ---------------------------------------------------------------- formatting

  // toFixed without the "-0.0" of a value that rounds to zero.
  function fixed(v, digits) {
    const s = v.toFixed(digits);
    return /^-0(\.0*)?$/.test(s) ? s.slice(1) : s;
  }
  function fmt(v, digits) {
    return typeof v === 'number' && isFinite(v) ? fixed(v, digits) : '—';
  }
  function fmtUs(us) {
    if (typeof us !== 'number' || !isFinite(us)) return '—';
    return us >= 1000 ? (us / 1000).toFixed(2) + ' ms' : us.toFixed(0) + ' µs';
  }
  function fmtAgo(ms) {
    const s = ms / 1000;
    return s < 60 ? s.toFixed(0) + ' s' : Math.floor(s / 60) + ' min ' + (s % 60).toFixed(0) + ' s';
  }
  function clock(ms) { return new Date(ms).toLocaleTimeString(); }
  function isAngle(dof) { return dof === 'roll' || dof === 'pitch' || dof === 'yaw'; }
  function escapeHtml(s) {
    return String(s).replace(/[&<>"']/g, (c) =>
      ({ '&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;', "'": '&#39;' })[c]);
  }
  function num(v) { return typeof v === 'number' && isFinite(v) ? v : null; }
  function at(a, i) { return Array.isArray(a) ? num(a[i]) : null; }

  // ---------------------------------------------------------------- perception
  // Perception thresholds (docs/design/vestibular.md#perception-thresholds, the evaluator's
  // false-cue detector): a felt signal above its threshold is perceived. A false cue: perceived on
  // the platform but not in the car, or perceived in both with opposite signs (a missing cue is not
  // a false one).
  const F_THRESHOLD = [0.17, 0.17, 0.28];   // m/s²
  const W_THRESHOLD = [3.0, 3.6, 2.6];      // deg/s
  function falseCue(car, plat, th) {
    if (car === null || plat === null) return false;
    if (Math.abs(plat) <= th) return false;
    if (Math.abs(car) <= th) return true;
    return (car > 0) !== (plat > 0);
  }

  // ---------------------------------------------------------------- live buffers

  const buf = {
    t: [],
    carF: [[], [], []], platF: [[], [], []],
    carW: [[], [], []], platW: [[], [], []],
    cueF: [[], [], []], cueW: [[], [], []],   // 1 where a false cue is felt, else 0
    pose: [[], [], [], [], [], []],
  };
  function allSeries() {
    return [buf.t].concat(buf.carF, buf.platF, buf.carW, buf.platW, buf.cueF, buf.cueW, buf.pose);
  }
  function clearBuffers() { for (const a of allSeries()) a.length = 0; }
  state.buf = buf;
  state.falseCues = 0;   // false-cue onsets seen by this page (any channel)

  function pushFrame(f) {
    const t = num(f.t);
    if (t === null) return;
    if (state.tmax !== null && t < state.tmax - 1) {   // the server restarted
      clearBuffers();
      for (const e of state.events) e.t = null;   // the old clock: kept in the log, no longer on the charts
      logEvent('server', 'the server restarted (its clock went back): charts cleared, configuration reloaded', t);
      loadConfig({ reason: 'restart' });
    }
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
  }

  // ---------------------------------------------------------------- events

  state.events = [];   // {t (server s), wall (ms), kind, text}
  const EVENT_COLORS = { mode: '#2563eb', fault: '#d64545', switch: '#7c3aed', config: '#0f766e',
    input: '#c77700', limiter: '#c77700', link: '#616e7c', server: '#616e7c', publisher: '#c77700', action: '#334e68', marker: '#b5179e' };
  function logEvent(kind, text, t) {
    const ev = { t: typeof t === 'number' ? t : state.tmax, wall: Date.now(), kind: kind, text: text };
    state.events.push(ev);
    if (state.events.length > 500) state.events.shift();
    renderEvents();
    if (kind === 'marker') for (const c of charts) c.u.redraw(false);   // paused charts too
    return ev;
  }
  state.logEvent = logEvent;
  function renderEvents() {
    const list = $('events');
    if (!list) return;
    const rows = state.events.slice(-200).reverse().map((e) =>
      '<li class="ev ev-' + e.kind + '" data-kind="' + e.kind + '"><span class="ev-time">' + escapeHtml(clock(e.wall)) +
      (typeof e.t === 'number' ? ' · t ' + e.t.toFixed(1) + ' s' : '') + '</span> <span class="ev-kind">' + e.kind +
      '</span> ' + escapeHtml(e.text) + '</li>');
    list.innerHTML = rows.length ? rows.join('') : '<li class="empty">nothing yet</li>';
  }

  // ---------------------------------------------------------------- charts

  const charts = [];   // {u, kind, index, el}
  state.charts = charts;

  // Nice steps so that every chart shows at least three labelled ticks (uPlot's default spacing
  // left ±1.6 m/s² with only "0").
  function niceSplits(u, axisIdx, min, max) {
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
  function tickText(u, vals) {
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
  function liveWindow() {
    if (state.tmax === null || !buf.t.length) return { min: 0, max: state.windowS };
    const lo = Math.max(state.tmax - state.windowS, buf.t[0]);
    return { min: lo, max: lo + state.windowS };
  }
  function xRange() {
    const v = state.paused && state.view ? state.view : liveWindow();
    return [v.min, v.max];
  }

  function chartWidth(el) { return Math.max(160, Math.floor(el.clientWidth) - 2); }
  const CHART_HEIGHT = window.innerWidth >= 1900 ? 240 : 170;   // a wall display gets taller charts

  // Markers for the page's events (vertical lines) and false cues (shaded spans) on every chart.
  function drawOverlays(c) {
    return (u) => {
      const ctx2 = u.ctx;
      const top = u.bbox.top, height = u.bbox.height;
      const xmin = u.scales.x.min, xmax = u.scales.x.max;
      ctx2.save();
      if (c.cue) {
        const t = u.data[0], cue = c.cue();
        ctx2.fillStyle = 'rgba(214, 69, 69, 0.16)';
        let start = -1;
        for (let i = 0; i <= t.length; i++) {
          const on = i < t.length && cue[i] === 1;
          if (on && start < 0) start = i;
          if (!on && start >= 0) {
            const t0 = t[start], t1 = t[Math.min(i, t.length - 1)];
            if (t1 >= xmin && t0 <= xmax) {
              const x0 = u.valToPos(Math.max(t0, xmin), 'x', true), x1 = u.valToPos(Math.min(t1, xmax), 'x', true);
              ctx2.fillRect(x0, top, Math.max(2, x1 - x0), height);
            }
            start = -1;
          }
        }
      }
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

  // An operator's marker: its note at the top of the line (canvas text: nothing to escape).
  // On the side of the line with more room inside the plot (`left`, `right`: its edges), shortened
  // to fit there.
  function markerLabel(cx, x, top, text, left, right) {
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
  state.markerLabel = markerLabel;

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
      axes: [
        { size: 34, space: 50, label: 'time since server start [s]', labelSize: 12, labelGap: 0,
          labelFont: '11px system-ui, sans-serif', values: tickText,
          stroke: AXIS_COLOR, grid: { stroke: GRID_COLOR }, ticks: { size: 4, stroke: GRID_COLOR } },
        { size: 50, label: unit, labelSize: 14, splits: niceSplits, values: tickText, stroke: AXIS_COLOR,
          grid: { stroke: GRID_COLOR }, ticks: { size: 4, stroke: GRID_COLOR } },
      ],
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

  function buildCharts() {
    const force = $('charts-force'), rot = $('charts-rotation'), cmd = $('charts-command');
    const axes = ['x', 'y', 'z'];
    const thresholdStyle = { stroke: '#c77700', width: 1, dash: [2, 3] };
    for (let i = 0; i < 3; i++) {
      makeChart(force, 'f' + axes[i], 'm/s²', [
        { label: 'car', stroke: CAR_COLOR },
        { label: 'platform', stroke: PLATFORM_COLOR },
        Object.assign({ label: 'threshold ±' + F_THRESHOLD[i], value: () => '' }, thresholdStyle),
        Object.assign({ label: '−threshold' }, thresholdStyle),
      ], symmetricRange(0.5), 'force', i);
    }
    for (let i = 0; i < 3; i++) {
      makeChart(rot, 'ω' + axes[i], 'deg/s', [
        { label: 'car', stroke: CAR_COLOR },
        { label: 'platform', stroke: PLATFORM_COLOR },
        Object.assign({ label: 'threshold ±' + W_THRESHOLD[i], value: () => '' }, thresholdStyle),
        Object.assign({ label: '−threshold' }, thresholdStyle),
      ], symmetricRange(5), 'rotation', i);
    }
    for (let i = 0; i < 6; i++) {
      const dof = DOFS[i];
      const unit = isAngle(dof) ? 'deg' : 'm';
      makeChart(cmd, dof, unit, [
        { label: 'command', stroke: COMMAND_COLOR },
        { label: 'limits', stroke: LIMIT_COLOR, width: 1, dash: [5, 4], value: () => '' },
        { label: 'min', stroke: LIMIT_COLOR, width: 1, dash: [5, 4] },
      ], paddedRange(isAngle(dof) ? 1 : 0.01), 'command', i);
    }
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
  function drawCharts(now) {
    if (state.paused) return true;
    if (now - lastChartDraw < CHART_INTERVAL_MS) return false;
    lastChartDraw = now;
    for (const c of charts) setChartData(c, false);
    return true;
  }

  // ---------------------------------------------------------------- pause, zoom, window

  function setPaused(paused) {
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
  function zoomTo(min, max) {
    if (!state.paused) setPaused(true);
    if (min === null || !(max > min)) {
      const t = charts.length && charts[0].data ? charts[0].data[0] : buf.t;
      const end = state.pauseEnd !== undefined ? state.pauseEnd : (t.length ? t[t.length - 1] : 0);
      state.view = { min: t.length ? t[0] : 0, max: Math.max(end, t.length ? t[0] + 1 : 1) };
    } else {
      state.view = { min: min, max: max };
    }
    for (const c of charts) c.u.setScale('x', state.view);
    renderChartTools();
  }
  function setWindow(s) {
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
  function renderChartTools() {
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

  let resizeTimer = 0;
  window.addEventListener('resize', () => {
    clearTimeout(resizeTimer);
    resizeTimer = setTimeout(() => {
      for (const c of charts) c.u.setSize({ width: chartWidth(c.el), height: CHART_HEIGHT });
      sizeCanvas();
      drawPlatform();
    }, 150);
  });

  // ---------------------------------------------------------------- header

  const MODES = ['PARKED', 'ENGAGING', 'ACTIVE', 'PARKING', 'FAULT'];

  function inputTimeout() {
    const l = state.config && state.config.loop;
    return l && num(l.input_timeout_s) !== null ? l.input_timeout_s : 0.1;
  }

  // Events a frame reveals against the previous one (mode changes and why, switches, input).
  function frameEvents(f, prev) {
    if (!prev) return;
    if (f.mode !== prev.mode) {
      let why = '';
      if (f.mode === 'FAULT') why = f.fault ? ': ' + f.fault : '';
      else if (f.mode === 'ACTIVE' && prev.mode === 'ENGAGING') why = ' (engage fade complete)';
      else if (f.mode === 'PARKED' && prev.mode === 'PARKING') why = ' (neutral reached)';
      else if (state.requested && performance.now() - state.requested.at < 3000) why = ' (' + state.requested.what + ' requested from this page)';
      else if ((f.mode === 'PARKING' || f.mode === 'FAULT') && f.input && (f.input.age_s < 0 || f.input.age_s > inputTimeout())) why = ' (vehicle input lost: none for ' + (f.input.age_s < 0 ? 'ever' : f.input.age_s.toFixed(1) + ' s') + ')';
      else if (f.mode === 'ENGAGING') why = ' (engage requested by another client or auto-engage)';
      else if (f.mode === 'PARKING') why = ' (park requested by another client)';
      logEvent(f.mode === 'FAULT' ? 'fault' : 'mode', prev.mode + ' → ' + f.mode + why, f.t);
    }
    if (f.algorithm && prev.algorithm && f.algorithm !== prev.algorithm) logEvent('switch', 'algorithm ' + prev.algorithm + ' → ' + f.algorithm + ' (bumpless blend)', f.t);
    const rej = f.input && f.input.rejected, prevRej = prev.input && prev.input.rejected;
    if (typeof rej === 'number' && typeof prevRej === 'number' && rej > prevRej) {
      if (!state.rejectLoggedAt || performance.now() - state.rejectLoggedAt > 2000) {
        logEvent('input', (rej - prevRej) + ' vehicle sample(s) rejected (invalid or out of range; ' + rej + ' in total)', f.t);
        state.rejectLoggedAt = performance.now();
      }
    }
    const fp = f.input && f.input.foreign_publisher === true, pfp = prev.input && prev.input.foreign_publisher === true;
    if (fp && !pfp) logEvent('publisher', 'a second publisher is sending VehicleState: its samples are ignored', f.t);
    if (!fp && pfp) logEvent('publisher', 'the second publisher went quiet', f.t);
    // A takeover of the vehicle input is never silent (the status's input.last_takeover).
    const lt = f.input && f.input.last_takeover, plt = prev.input && prev.input.last_takeover;
    if (lt && (!plt || lt.to !== plt.to || num(lt.age_s) < num(plt.age_s)))
      logEvent('publisher', 'vehicle input taken over: following ' + lt.to + ' (was ' + lt.from + '), ' +
        (lt.by === 'operator' ? 'chosen by an operator' : 'by the takeover policy ' + (f.input.takeover_policy || '?')), f.t);
    if (f.limiter_active && !prev.limiter_active && performance.now() > state.limiterUntil) logEvent('limiter', 'the safety limiter is modifying the command', f.t);
  }

  function renderHeader(f) {
    const mode = MODES.indexOf(f.mode) >= 0 ? f.mode : 'unknown';
    const modeEl = $('mode');
    const live = state.conn === 'live';
    // Only a live stream may claim a mode: otherwise the last known one is given as such.
    modeEl.textContent = live ? (f.mode || '—') : 'UNKNOWN';
    modeEl.className = 'mode mode-' + (live ? mode.toLowerCase() : 'unknown');
    modeEl.title = live ? 'Server mode' : 'No live data: last known mode ' + (f.mode || '—') +
      (state.lastFrameWall ? ' at ' + clock(state.lastFrameWall) : '');
    document.body.dataset.mode = live ? (f.mode || '') : '';
    $('engage').classList.toggle('primary', live && (mode === 'PARKED' || mode === 'FAULT'));
    $('park').classList.toggle('primary', live && (mode === 'ACTIVE' || mode === 'ENGAGING'));

    const input = f.input || {};
    const age = num(input.age_s);
    const ageEl = $('input-age');
    // A negative age means no input has arrived yet.
    ageEl.textContent = age === null ? '—' : age < 0 ? 'none' :
      (age < 1 ? (age * 1000).toFixed(0) + ' ms' : age.toFixed(1) + ' s');
    ageEl.className = age !== null && (age < 0 || age > inputTimeout()) ? 'warn' : '';
    $('input-rate').textContent = num(input.rate_hz) === null ? '' : '@ ' + input.rate_hz.toFixed(0) + ' Hz';
    $('input-rejected').textContent = input.rejected ? ' · ' + input.rejected + ' rejected' : '';
    // One vehicle is followed; another live publisher on the topic is ignored, and shown here.
    const foreign = $('foreign-badge');
    foreign.hidden = input.foreign_publisher !== true;
    if (input.foreign_publisher === true)
      foreign.title = 'Ignoring ' + (input.foreign_publishers || 1) + ' other publisher(s) on the vehicle topic (' +
        (input.foreign_samples || 0) + ' samples; last ' + (input.last_foreign_publisher || '?') +
        '); following ' + (input.publisher || '?');
    // The prediction source the MPC's reference follows, and its share (null: not a predicting algorithm).
    const pred = f.prediction || {};
    const predEl = $('predictor');
    if (pred.source) {
      const w = pred.weights || {};
      const share = pred.source === 'preview' ? w.preview : pred.source === 'route' ? w.route :
        pred.source === 'pedals' ? w.pedals : null;
      predEl.textContent = pred.source + (share !== null && share !== undefined && share < 0.995 ? ' ' + Math.round(share * 100) + '%' : '');
      predEl.title = 'preview ' + (pred.preview || 'none') + ', weight ' + fmt(w.preview, 2) + '; route confidence ' +
        fmt(pred.route_confidence, 2) + ' (' + (pred.route_laps || 0) + ' laps); pedals ' + fmt(w.pedals, 2) +
        (pred.driver_input ? ' (DriverInput fresh)' : ' (no DriverInput)');
    } else {
      predEl.textContent = '—';
      predEl.title = 'the active algorithm does not predict the car';
    }
    const taken = $('takeover-badge'), lt = input.last_takeover;
    taken.hidden = !(lt && num(lt.age_s) !== null && lt.age_s < TAKEOVER_SHOWN_S);
    if (!taken.hidden)
      taken.title = 'Following ' + lt.to + ' for ' + lt.age_s.toFixed(0) + ' s (was ' + lt.from + '; ' +
        (lt.by === 'operator' ? 'chosen by an operator' : 'by the takeover policy ' + (input.takeover_policy || '?')) + ')';
    const timing = f.timing || {};
    $('jitter').textContent = fmtUs(timing.period_jitter_p99_us);
    $('step').textContent = fmtUs(timing.step_p99_us);
    $('server-time').textContent = fmt(f.t, 1) + ' s';

    if (f.limiter_active) state.limiterUntil = performance.now() + LIMITER_HOLD_MS;
    $('limiter-badge').hidden = !f.limiter_active;
    $('blending-badge').hidden = !(f.switching || f.blending);
    const lim = $('limiter');
    lim.textContent = f.limiter_active ? 'limiter ACTIVE' : 'limiter off';
    lim.className = 'limiter ' + (f.limiter_active ? 'limiter-on' : 'limiter-off');

    if (f.algorithm && f.algorithm !== state.active) setActiveAlgorithm(f.algorithm);

    if (state.lastMode !== null && f.mode !== state.lastMode && (f.mode === 'PARKED' || f.mode === 'ACTIVE')) {
      setTimeout(refreshSessions, 500);   // a session has just ended (or begun)
    }
    state.lastMode = f.mode;

    const pose = (f.command && f.command.pose) || [];
    const parts = [];
    for (let i = 0; i < 6; i++) {
      const v = at(pose, i);
      parts.push(DOFS[i] + ' ' + (v === null ? '—' : (i >= 3 ? fixed(v * RAD2DEG, 1) + '°' : fixed(v * 100, 1) + ' cm')));
    }
    $('pose-text').textContent = parts.join('  ');
  }

  // ---------------------------------------------------------------- honest state
  // What the page can claim is decided here, every 200 ms: live, stale (socket open, no frames),
  // closed (no socket, retrying). Anything but live greys the last values and disables actions.

  function banners() {
    const out = [];
    const f = state.last;
    const now = performance.now();
    if (state.conn === 'closed') {
      const wait = Math.max(0, state.reconnectAt - now);
      out.push({ kind: 'disconnected', level: 'bad', text: 'DISCONNECTED from the server' +
        (state.lastFrameWall ? ' — the values shown are from ' + clock(state.lastFrameWall) + ' (' + fmtAgo(Date.now() - state.lastFrameWall) + ' ago), not live' : '') +
        '. Actions are disabled. ' + (wait > 0 ? 'Retrying in ' + (wait / 1000).toFixed(1) + ' s.' : 'Connecting…') });
    } else if (state.conn === 'stale') {
      const silent = now - Math.max(state.lastFrameAt, state.openedAt);
      out.push({ kind: 'stale', level: 'bad', text: 'NO DATA from the server for ' + fmtAgo(silent) +
        ' (connected, but the stream stopped: the server may be frozen). The values shown are the last received, not live. Actions are disabled.' });
    }
    if (f && state.conn === 'live') {
      if (f.mode === 'FAULT') out.push({ kind: 'fault', level: 'bad', text: 'FAULT: ' + (f.fault || 'unknown reason') + ' — the platform is held; Engage to recover once the cause is gone.' });
      const age = f.input ? num(f.input.age_s) : null;
      if (age !== null && (age < 0 || age > inputTimeout())) {
        out.push({ kind: 'input', level: 'warn', text: 'STALE INPUT: ' + (age < 0 ? 'no VehicleState has arrived yet' :
          'no VehicleState for ' + age.toFixed(1) + ' s (timeout ' + inputTimeout() + ' s)') + ' — the cues do not follow the car.' });
      }
      if (now < state.limiterUntil) out.push({ kind: 'limiter', level: 'warn', text: 'LIMITER ACTING: the safety limiter is modifying the command (the algorithm asks for more than the platform allows).' });
      if (f.input && f.input.foreign_publisher === true) out.push({ kind: 'publisher', level: 'warn', text: 'SECOND PUBLISHER on the vehicle topic: its samples are ignored' +
        (f.input.followed_live === false ? ', and the followed one (' + (f.input.publisher || '?') + ') is silent: the other is not followed by itself (dds.publisher_takeover: ' +
          (f.input.takeover_policy || '?') + '). To follow it, park, then POST /api/input/follow {"publisher": "' + (f.input.last_foreign_publisher || 'ID') + '"}.' : '.') });
      const lt = f.input && f.input.last_takeover;
      if (lt && num(lt.age_s) !== null && lt.age_s < TAKEOVER_SHOWN_S)
        out.push({ kind: 'takeover', level: 'warn', text: 'INPUT TAKEN OVER ' + lt.age_s.toFixed(0) + ' s ago: following ' + lt.to + ' (was ' + lt.from + '), ' +
          (lt.by === 'operator' ? 'chosen by an operator.' : 'by the takeover policy ' + (f.input.takeover_policy || '?') + '.') });
      for (const d of (Array.isArray(f.drives) ? f.drives : [])) {
        if (d.stale) out.push({ kind: 'drive', level: 'warn', text: 'MOTION CONTROLLER: otolith drive (' + d.protocol + ', ' + d.port + ') silent for ' + fmt(d.age_s, 1) + ' s.' });
        else if (d.link_up !== true) out.push({ kind: 'drive', level: 'bad', text: 'MOTION CONTROLLER LINK DOWN: ' + d.port + (d.last_error ? ' (' + d.last_error + ')' : '') + ' — retrying; it parks from the last position sent when the port is back.' });
        else if (d.state === 'HOLD' || d.state === 'PARK') out.push({ kind: 'drive', level: 'warn', text: 'MOTION CONTROLLER ' + d.state + ': ' + (d.last_hold_reason || '') + ' (' + d.port + ').' });
      }
    }
    return out;
  }

  let bannerKey = '';
  function renderState() {
    const now = performance.now();
    if (socket && socket.readyState === WebSocket.OPEN) {
      const since = Math.max(state.lastFrameAt, state.openedAt);
      const next = state.lastFrameAt >= state.openedAt && now - since <= STALE_AFTER_MS ? 'live' :
        now - since > STALE_AFTER_MS ? 'stale' : 'connecting';
      if (next !== state.conn) {
        if (next === 'stale') { state.lostAt = Date.now(); logEvent('link', 'no frames from the server for ' + (STALE_AFTER_MS / 1000) + ' s (stream stalled)'); }
        if (next === 'live' && state.conn === 'stale') { state.lostAt = 0; logEvent('link', 'frames flow again'); }
        state.conn = next;
      }
    }
    const live = state.conn === 'live';
    const pill = state.conn === 'closed' ? ['closed', 'disconnected · retry in ' + (Math.max(0, state.reconnectAt - now) / 1000).toFixed(1) + ' s'] :
      state.conn === 'stale' ? ['stale', 'stale · ' + fmtAgo(now - Math.max(state.lastFrameAt, state.openedAt))] :
      state.conn === 'live' ? ['open', 'live'] : ['connecting', 'connecting…'];
    setConnection(pill[0], pill[1]);
    document.body.classList.toggle('offline', !live && state.everLive);
    document.body.dataset.conn = state.conn;
    const mode = state.last && state.last.mode;
    $('engage').disabled = !live || mode === 'ACTIVE' || mode === 'ENGAGING';
    $('engage').title = !live ? 'Not connected: the server cannot be asked' : mode === 'ACTIVE' || mode === 'ENGAGING' ? 'Already ' + mode : 'Leave the neutral pose and fade the vehicle\u2019s motion in';
    // In FAULT the engine already returns to neutral and holds there (a park request changes nothing).
    $('park').disabled = !live || mode === 'PARKED' || mode === 'PARKING' || mode === 'FAULT';
    $('park').title = !live ? 'Not connected: the server cannot be asked' : mode === 'PARKED' || mode === 'PARKING' ? 'Already ' + mode :
      mode === 'FAULT' ? 'FAULT: the platform is already returning to neutral and held there; Engage to recover' : 'Return smoothly to the neutral pose';
    $('algorithm').disabled = !live || state.algorithmPending;
    $('save-config').disabled = !live || !configDirty();
    $('add-marker').disabled = !live;
    for (const r of configRows) r.actions.querySelector('.row-save').disabled = !live;
    if (state.last && !live) renderHeader(state.last);   // live: every frame renders it
    const list = banners();
    const key = list.map((b) => b.kind + b.text).join('|');
    if (key !== bannerKey) {
      bannerKey = key;
      const el = $('banner');
      el.innerHTML = list.map((b) => '<div class="banner-item banner-' + b.level + '" data-kind="' + b.kind + '">' + escapeHtml(b.text) + '</div>').join('');
      el.hidden = !list.length;
    }
  }
  setInterval(renderState, 200);

  // ---------------------------------------------------------------- connection

  let socket = null;
  let reconnectDelay = RECONNECT_MIN_MS;
  let reconnectTimer = 0;

  function setConnection(kind, text) {
    const el = $('connection');
    el.className = 'conn conn-' + kind;
    if (el.textContent !== text) el.textContent = text;
  }

  function connect() {
    clearTimeout(reconnectTimer);
    const scheme = location.protocol === 'https:' ? 'wss://' : 'ws://';
    if (state.conn !== 'closed') state.conn = 'connecting';
    let ws;
    try {
      ws = new WebSocket(scheme + location.host + '/ws');
    } catch (e) {
      scheduleReconnect();
      return;
    }
    socket = ws;
    ws.onopen = () => {
      reconnectDelay = RECONNECT_MIN_MS;
      state.openedAt = performance.now();
      const wasLost = state.everLive && state.lostAt;
      state.conn = 'connecting';
      if (wasLost) {
        // Whatever the page knew may be out of date (a restart resets run-time edits): fetch it again.
        logEvent('link', 'reconnected after ' + fmtAgo(Date.now() - state.lostAt) + ': configuration, algorithms and sessions reloaded');
        loadConfig({ reason: 'reconnect' }).then(() => loadAlgorithms());
        refreshSessions();
      }
      state.lostAt = 0;
      renderState();
    };
    ws.onmessage = (ev) => {
      if (typeof ev.data !== 'string') return;
      let f;
      try { f = JSON.parse(ev.data); } catch (e) { return; }
      onFrame(f);
    };
    ws.onclose = () => {
      if (socket !== ws) return;
      socket = null;
      if (state.conn !== 'closed') {
        if (!state.lostAt) state.lostAt = Date.now();
        if (state.everLive) logEvent('link', 'connection to the server lost');
      }
      scheduleReconnect();
    };
    ws.onerror = () => { /* onclose follows and reconnects */ };
  }

  function scheduleReconnect() {
    const delay = reconnectDelay;
    reconnectDelay = Math.min(reconnectDelay * 2, RECONNECT_MAX_MS);
    state.conn = 'closed';
    state.reconnectAt = performance.now() + delay;
    reconnectTimer = setTimeout(connect, delay);
    renderState();
  }

  function onFrame(f) {
    if (!f || typeof f !== 'object') return;
    state.frames++;
    window.otolithFrames = state.frames;
    frameEvents(f, state.last);
    state.last = f;
    state.lastFrameAt = performance.now();
    state.lastFrameWall = Date.now();
    if (socket && socket.readyState === WebSocket.OPEN) {
      if (state.conn !== 'live') { state.conn = 'live'; state.everLive = true; renderState(); }
    }
    pushFrame(f);
    for (const hook of state.frameHooks) hook(f);
    scheduleRender();
  }

  let renderPending = false;
  function scheduleRender() {
    if (renderPending) return;
    renderPending = true;
    requestAnimationFrame((now) => {
      renderPending = false;
      const f = state.last;
      if (!f) return;
      renderHeader(f);
      renderDrives(f);
      renderUsage(f);
      drawPlatform();
      if (!drawCharts(now)) {
        // Charts were drawn too recently: make sure the latest frame is drawn soon.
        setTimeout(scheduleRender, CHART_INTERVAL_MS);
      }
    });
  }

  // ---------------------------------------------------------------- motion controllers
  // `otolith drive`s heard by the server (/api/status `drives`): what each sends the controller.

  let drivesKey = '';
  function renderDrives(f) {
    const drives = Array.isArray(f.drives) ? f.drives : [];
    const tbody = $('drives').tBodies[0];
    const rows = drives.map((d) => {
      const bad = d.stale || d.link_up !== true || d.state === 'HOLD' || d.state === 'PARK';
      const holds = (d.holds || 0) + ' · ' + (d.parks || 0) + (d.last_hold_reason ? ' (' + d.last_hold_reason + ')' : '');
      const frames = (d.frames_sent || 0) + ' · ' + (d.frames_dropped || 0) + ' · ' + (d.write_errors || 0);
      return { cls: bad ? 'warn' : '', cells: [
        (d.protocol || '?') + ' · ' + (d.port || '?') + (d.link_up === true ? '' : ' — LINK DOWN') + (d.last_error ? ' — ' + d.last_error : ''),
        d.stale ? 'silent ' + fmt(d.age_s, 1) + ' s' : (d.state || '—'),
        fmt(d.measured_rate_hz, 0) + ' (' + fmt(d.rate_hz, 0) + ') Hz', frames, holds,
        fmtUs(d.latency_p50_us) + ' / ' + fmtUs(d.latency_p99_us)] };
    });
    const key = JSON.stringify(rows);
    if (key === drivesKey) return;
    drivesKey = key;
    tbody.textContent = '';
    if (rows.length === 0) {
      const tr = tbody.insertRow();
      tr.className = 'empty';
      const td = tr.insertCell();
      td.colSpan = 6;
      td.textContent = 'no otolith drive on this domain';
      return;
    }
    for (const r of rows) {
      const tr = tbody.insertRow();
      tr.className = r.cls;
      for (const c of r.cells) tr.insertCell().textContent = c;  // text only: names come from the wire
    }
  }

  // ---------------------------------------------------------------- constraint usage

  const USAGE_KINDS = ['position', 'velocity', 'acceleration'];
  const usageCells = [];   // [dof][kind] = {cell, fill, peak, val}

  function buildUsage() {
    const tbody = $('usage').tBodies[0];
    for (let d = 0; d < 6; d++) {
      const tr = document.createElement('tr');
      const th = document.createElement('th');
      th.textContent = DOFS[d];
      tr.appendChild(th);
      const row = [];
      for (let k = 0; k < 3; k++) {
        const td = document.createElement('td');
        td.innerHTML = '<div class="bar"><div class="fill"></div><div class="peak"></div><span class="val">—</span></div>';
        td.title = DOFS[d] + ' ' + USAGE_KINDS[k];
        tr.appendChild(td);
        row.push({ cell: td, fill: td.querySelector('.fill'), peak: td.querySelector('.peak'), val: td.querySelector('.val') });
      }
      tbody.appendChild(tr);
      usageCells.push({ tr: tr, cells: row });
    }
  }

  // Signed position usage per DOF: q / max on the positive side, q / |min| on the negative (pitch
  // has −23/+25°), the headroom to that side's limit, and the session peak, as numbers.
  function renderPositionUsage(f) {
    state.usageFrame = f;   // the frame the numbers show (the browser test reads them together)
    const tbody = $('position-usage').tBodies[0];
    const pose = (f.command && f.command.pose) || [];
    const peak = (f.peak_usage && f.peak_usage.position) || [];
    if (!tbody.rows.length) {
      tbody.innerHTML = DOFS.map((d) => '<tr data-dof="' + d + '"><th>' + d + '</th><td class="now"></td><td class="lim"></td>' +
        '<td class="used"></td><td class="head"></td><td class="peak"></td></tr>').join('');
    }
    for (let i = 0; i < 6; i++) {
      const dof = DOFS[i];
      const tr = tbody.rows[i];
      const l = state.config && state.config.limits && state.config.limits[dof];
      const q = at(pose, i);
      const ang = isAngle(dof);
      const k = ang ? RAD2DEG : 100;
      const unit = ang ? '°' : ' cm';
      const show = (v) => (v === null ? '—' : fixed(v * k, 1) + unit);
      const cell = (name) => tr.querySelector('td.' + name);
      cell('now').textContent = show(q);
      if (!l || q === null) continue;
      cell('lim').textContent = '[' + show(l.min) + ', ' + show(l.max) + ']';
      const used = q >= 0 ? q / l.max : -q / l.min;   // l.min < 0: negative on that side
      const usedText = fixed(used * 100, 0);
      cell('used').textContent = (Number(usedText) > 0 ? '+' : '') + usedText + ' %';
      cell('head').textContent = show(q >= 0 ? l.max - q : q - l.min);
      const p = at(peak, i);
      cell('peak').textContent = p === null ? '—' : fixed(p * 100, 0) + ' %';
      tr.classList.toggle('high', Math.abs(used) >= USAGE_HIGH);
    }
  }

  function renderUsage(f) {
    renderPositionUsage(f);
    const usage = f.usage || {}, peak = f.peak_usage || {};
    for (let d = 0; d < 6; d++) {
      let hot = false;
      for (let k = 0; k < 3; k++) {
        const c = usageCells[d].cells[k];
        const u = at(usage[USAGE_KINDS[k]], d);
        const p = at(peak[USAGE_KINDS[k]], d);
        const uc = u === null ? 0 : Math.max(0, Math.min(1, u));
        const pc = p === null ? 0 : Math.max(0, Math.min(1, p));
        c.fill.style.width = (uc * 100).toFixed(1) + '%';
        c.peak.style.left = (pc * 100).toFixed(1) + '%';
        c.peak.style.display = p === null ? 'none' : '';
        c.val.textContent = u === null ? '—' : (u * 100).toFixed(0) + ' %';
        const high = u !== null && u >= USAGE_HIGH;
        const peakHigh = p !== null && p >= USAGE_HIGH;
        c.cell.classList.toggle('high', high);
        c.cell.classList.toggle('peak-high', peakHigh);
        c.cell.title = DOFS[d] + ' ' + USAGE_KINDS[k] + ': ' + (u === null ? '—' : (u * 100).toFixed(1) + '%') +
          ' of the limit, session peak ' + (p === null ? '—' : (p * 100).toFixed(1) + '%');
        if (high) hot = true;
      }
      usageCells[d].tr.classList.toggle('high', hot);
    }
  }

  // ---------------------------------------------------------------- platform picture

  const canvas = $('platform-view');
  const ctx = canvas.getContext('2d');
  let canvasCss = { w: 600, h: 230 };

  function sizeCanvas() {
    const ratio = window.devicePixelRatio || 1;
    const w = Math.max(300, Math.floor(canvas.clientWidth || 600));
    const h = Math.round(w * 0.38);
    canvas.style.height = h + 'px';
    canvas.width = Math.round(w * ratio);
    canvas.height = Math.round(h * ratio);
    ctx.setTransform(ratio, 0, 0, ratio, 0, 0);
    canvasCss = { w: w, h: h };
  }

  function limitsM(dof, fallback) {
    const l = state.config && state.config.limits && state.config.limits[dof];
    if (l && num(l.min) !== null && num(l.max) !== null) return { min: l.min, max: l.max };
    return fallback;
  }

  // One orthographic view. h, v: world coordinates shown right and down; envelope in the same.
  // rot: screen rotation of the cockpit (canvas convention: positive is clockwise).
  function drawView(x0, w, h, title, hLim, vLim, hPos, vPos, rot, shape, angleText, vUp) {
    const margin = 8;
    const cockpit = shape.extent;   // half-size of the schematic cockpit [m]
    const spanH = (hLim.max - hLim.min) + 2 * cockpit;
    const spanV = (vLim.max - vLim.min) + 2 * cockpit;
    const s = Math.min((w - 2 * margin) / spanH, (h - 2 * margin - 14) / spanV);
    const cx = x0 + w / 2, cy = 14 + h / 2;
    const midH = (hLim.max + hLim.min) / 2, midV = (vLim.max + vLim.min) / 2;
    const sx = (hv) => cx + (hv - midH) * s;
    const sy = (vv) => vUp ? cy - (vv - midV) * s : cy + (vv - midV) * s;

    ctx.fillStyle = DARK ? '#bcccdc' : '#52606d';
    ctx.font = '12px system-ui, sans-serif';
    ctx.textAlign = 'left';
    ctx.fillText(title, x0 + 8, 14);
    ctx.textAlign = 'right';
    ctx.fillText(angleText, x0 + w - 8, 14);

    // Workspace envelope: where the reference point may go.
    const left = sx(hLim.min), right = sx(hLim.max);
    const top = Math.min(sy(vLim.min), sy(vLim.max)), bottom = Math.max(sy(vLim.min), sy(vLim.max));
    ctx.strokeStyle = '#9aa5b1';
    ctx.setLineDash([5, 4]);
    ctx.lineWidth = 1;
    ctx.strokeRect(left, top, right - left, bottom - top);
    ctx.setLineDash([]);
    ctx.strokeStyle = DARK ? '#3e4c59' : '#d9e2ec';
    ctx.beginPath();
    ctx.moveTo(sx(0), top); ctx.lineTo(sx(0), bottom);
    ctx.moveTo(left, sy(0)); ctx.lineTo(right, sy(0));
    ctx.stroke();

    // Reference point hitting a bound: the envelope side turns red.
    const eps = 0.995;
    ctx.strokeStyle = PLATFORM_COLOR;
    ctx.lineWidth = 2;
    ctx.beginPath();
    if (hPos >= hLim.max * eps) { ctx.moveTo(right, top); ctx.lineTo(right, bottom); }
    if (hPos <= hLim.min * eps) { ctx.moveTo(left, top); ctx.lineTo(left, bottom); }
    if (vPos >= vLim.max * eps) { const y = sy(vLim.max); ctx.moveTo(left, y); ctx.lineTo(right, y); }
    if (vPos <= vLim.min * eps) { const y = sy(vLim.min); ctx.moveTo(left, y); ctx.lineTo(right, y); }
    ctx.stroke();

    ctx.save();
    ctx.translate(sx(hPos), sy(vPos));
    ctx.rotate(rot);
    ctx.scale(s * SHAPE_SCALE, s * SHAPE_SCALE);
    shape.draw(ctx, s * SHAPE_SCALE);
    ctx.restore();

    // The reference point itself.
    ctx.fillStyle = COMMAND_COLOR;
    ctx.beginPath();
    ctx.arc(sx(hPos), sy(vPos), 3, 0, 2 * Math.PI);
    ctx.fill();
  }

  function strokeShape(c, s, path) {
    c.lineWidth = 1.6 / s;
    c.strokeStyle = CAR_COLOR;
    c.fillStyle = 'rgba(37, 99, 235, 0.10)';
    c.beginPath();
    path();
    c.fill();
    c.stroke();
  }

  // Schematic cockpits in metres about the reference point, drawn in view coordinates
  // (right, down). Not to scale with the envelope: the point is the motion, not the size.
  const SHAPE_SCALE = 0.8;
  const SIDE = {   // seen from the right: forward to the right, z down
    extent: 0.13,
    draw: (c, s) => {
      strokeShape(c, s, () => {
        c.moveTo(-0.14, 0.06); c.lineTo(0.15, 0.06); c.lineTo(0.15, -0.01);
        c.lineTo(0.04, -0.05); c.lineTo(-0.06, -0.11); c.lineTo(-0.14, -0.11); c.closePath();
      });
      c.beginPath(); c.arc(-0.07, -0.07, 0.022, 0, 2 * Math.PI); c.stroke();   // head
      c.beginPath(); c.moveTo(-0.14, 0.08); c.lineTo(0.15, 0.08); c.stroke();  // platform deck
    },
  };
  const REAR = {   // seen from behind: right to the right, z down
    extent: 0.13,
    draw: (c, s) => {
      strokeShape(c, s, () => {
        c.moveTo(-0.13, 0.06); c.lineTo(0.13, 0.06); c.lineTo(0.11, -0.06);
        c.lineTo(0.06, -0.11); c.lineTo(-0.06, -0.11); c.lineTo(-0.11, -0.06); c.closePath();
      });
      c.beginPath(); c.arc(-0.045, -0.06, 0.022, 0, 2 * Math.PI); c.stroke();  // left-seat driver
      c.beginPath(); c.moveTo(-0.15, 0.08); c.lineTo(0.15, 0.08); c.stroke();
    },
  };
  const TOP = {    // seen from above: forward up, right to the right
    extent: 0.13,
    draw: (c, s) => {
      strokeShape(c, s, () => {
        c.moveTo(-0.08, 0.14); c.lineTo(0.08, 0.14); c.lineTo(0.08, -0.08);
        c.lineTo(0, -0.15); c.lineTo(-0.08, -0.08); c.closePath();
      });
      c.beginPath(); c.arc(-0.035, 0.03, 0.022, 0, 2 * Math.PI); c.stroke();
    },
  };

  function drawPlatform() {
    const w = canvasCss.w, h = canvasCss.h;
    ctx.clearRect(0, 0, w, h);
    const f = state.last;
    const pose = (f && f.command && f.command.pose) || [];
    const p = (i) => { const v = at(pose, i); return v === null ? 0 : v; };
    const lx = limitsM('x', { min: -0.18, max: 0.18 });
    const ly = limitsM('y', { min: -0.27, max: 0.27 });
    const lz = limitsM('z', { min: -0.26, max: 0.26 });
    const deg = (v) => fixed(v * RAD2DEG, 1) + '°';
    const third = w / 3;
    // Side: x right, z down; nose-up pitch turns the nose up (counter-clockwise on screen).
    drawView(0, third, h, 'side', lx, lz, p(0), p(2), -p(4), SIDE, 'pitch ' + deg(p(4)), false);
    // Rear: y right, z down; positive roll lowers the right side (clockwise).
    drawView(third, third, h, 'rear', ly, lz, p(1), p(2), p(3), REAR, 'roll ' + deg(p(3)), false);
    // Top: y right, x up; positive yaw turns the nose right (clockwise).
    drawView(2 * third, third, h, 'top', ly, lx, p(1), p(0), p(5), TOP, 'yaw ' + deg(p(5)), true);
    ctx.strokeStyle = '#e4e7eb';
    ctx.lineWidth = 1;
    ctx.beginPath();
    ctx.moveTo(third, 20); ctx.lineTo(third, h - 6);
    ctx.moveTo(2 * third, 20); ctx.lineTo(2 * third, h - 6);
    ctx.stroke();
  }

  // ---------------------------------------------------------------- algorithms

  function setActiveAlgorithm(name) {
    state.active = name;
    const sel = $('algorithm');
    if (!state.algorithmPending && document.activeElement !== sel) {
      if (![].some.call(sel.options, (o) => o.value === name)) {
        const o = document.createElement('option');
        o.value = name; o.textContent = name;
        sel.appendChild(o);
      }
      sel.value = name;
    }
    if (state.config && state.configAlgorithm !== name) {
      if (configDirty()) {
        setConfigMessage('The active algorithm is now ' + name + '; unsaved edits below are for ' +
          state.configAlgorithm + '.', 'warn');
      } else {
        renderConfig();
      }
    }
  }

  async function loadAlgorithms() {
    const r = await api('GET', '/api/algorithms');
    if (!r.ok || !r.body) {
      showMessage('Could not list the algorithms: ' + errorText(r), 'error');
      return;
    }
    const sel = $('algorithm');
    sel.innerHTML = '';
    for (const a of r.body.algorithms || []) {
      const o = document.createElement('option');
      o.value = a.name;
      o.textContent = a.name;
      o.title = a.description || '';
      sel.appendChild(o);
    }
    setActiveAlgorithm(r.body.active);
    sel.value = r.body.active;
    sel.title = (r.body.algorithms || []).map((a) => a.name + ': ' + (a.description || '')).join('\n');
  }

  async function onAlgorithmChange() {
    const sel = $('algorithm');
    const name = sel.value;
    if (name === state.active) return;
    state.algorithmPending = true;
    state.requested = { what: 'switch', at: performance.now() };
    sel.disabled = true;
    const r = await api('POST', '/api/algorithm', { name: name });
    state.algorithmPending = false;
    sel.disabled = false;
    if (r.ok) {
      const active = (r.body && r.body.active) || name;
      showMessage('Algorithm switched to ' + active, 'ok');
      setActiveAlgorithm(active);
    } else {
      showMessage('Algorithm not switched: ' + errorText(r), 'error');
      sel.value = state.active || '';
    }
    sel.blur();
  }

  // ---------------------------------------------------------------- engage / park

  async function request(path, what) {
    const mode = state.last && state.last.mode;
    if (state.conn !== 'live') { showMessage(what + ' not sent: not connected to the server', 'error'); return; }
    if (what === 'Engage' && (mode === 'ACTIVE' || mode === 'ENGAGING')) { showMessage('Already ' + mode + ': nothing to engage', 'warn'); return; }
    if (what === 'Park' && (mode === 'PARKED' || mode === 'PARKING')) { showMessage('Already ' + mode + ': nothing to park', 'warn'); return; }
    state.requested = { what: what.toLowerCase(), at: performance.now() };
    const r = await api('POST', path);
    if (r.ok) showMessage(what + ' requested (was ' + (mode || '?') + ')', 'ok');
    else showMessage(what + ' refused: ' + errorText(r), 'error');
  }

  // ---------------------------------------------------------------- configuration

  let configRows = [];   // {param, inputs, row, error}

  function setConfigMessage(text, kind) {
    const el = $('config-message');
    el.textContent = text;
    el.className = 'inline-message ' + (kind ? 'message-' + kind : '');
  }

  // Names of a vector's elements, so that each input says what it is. The MPC's lists follow its
  // parameter descriptions (mpc_cueing.cpp); the others by size and what the name says.
  const ELEMENT_LABELS = {
    q_weights: ['ω̂x', 'ω̂y', 'ω̂z', 'f̂x', 'f̂y', 'f̂z', 'φ', 'θ', 'ψ', 'px', 'vx', 'py', 'vy', 'pz', 'vz'],
    s_weights: ['φ̇r', 'θ̇r', 'ψ̇', 'ax', 'ay', 'az', 'φ̇a', 'θ̇a'],
    r_weights: ['φ̇r', 'θ̇r', 'ψ̇', 'ax', 'ay', 'az', 'φ̇a', 'θ̇a'],
  };
  function elementLabels(p, n) {
    const known = ELEMENT_LABELS[p.name];
    if (known && known.length === n) return known;
    if (p.name === 'move_blocks') return Array.from({ length: n }, (v, i) => 'move ' + (i + 1));
    const rotational = /tilt|rotation|angular|canal|roll|pitch|yaw|_deg/.test(p.name);
    if (n === 2 && rotational) return ['roll', 'pitch'];
    if (n === 3) return rotational ? ['roll', 'pitch', 'yaw'] : ['x', 'y', 'z'];
    if (n === 6) return DOFS.slice();
    return Array.from({ length: n }, (v, i) => '[' + i + ']');
  }

  function boundsText(p) {
    const lo = p.min, hi = p.max;
    const show = (v) => Array.isArray(v) ? '[' + v.join(', ') + ']' : String(v);
    if (p.type === 'choice') return (p.choices || []).join(' | ');
    if (p.type === 'boolean') return '';
    if (lo === undefined && hi === undefined) return '';
    return (lo === undefined || lo === null ? '−∞' : show(lo)) + ' … ' + (hi === undefined || hi === null ? '∞' : show(hi));
  }
  function valueText(v) {
    if (v === undefined) return '';
    if (Array.isArray(v)) return '[' + v.join(', ') + ']';
    return String(v);
  }
  function boundAt(b, i) { return Array.isArray(b) ? b[i] : b; }

  function makeInput(p, v, i, label) {
    let input;
    if (p.type === 'boolean') {
      input = document.createElement('input');
      input.type = 'checkbox';
      input.checked = !!v;
    } else if (p.type === 'choice') {
      input = document.createElement('select');
      for (const c of p.choices || []) {
        const o = document.createElement('option');
        o.value = c; o.textContent = c;
        input.appendChild(o);
      }
      input.value = v;
    } else {
      input = document.createElement('input');
      input.type = 'number';
      input.step = p.type === 'integer' ? '1' : 'any';
      const lo = boundAt(p.min, i), hi = boundAt(p.max, i);
      if (typeof lo === 'number') input.min = String(lo);
      if (typeof hi === 'number') input.max = String(hi);
      input.value = String(v);
    }
    input.dataset.param = p.name;
    input.dataset.index = String(i);
    input.setAttribute('aria-label', p.name + (label ? ' ' + label : ''));
    input.addEventListener('input', onConfigEdit);
    input.addEventListener('change', onConfigEdit);
    return input;
  }

  function readInput(p, input) {
    if (p.type === 'boolean') return input.checked;
    if (p.type === 'choice') return input.value;
    if (input.value.trim() === '') return NaN;
    return Number(input.value);
  }

  function rowValue(r) {
    const vals = r.inputs.map((inp) => readInput(r.param, inp));
    return Array.isArray(r.param.value) ? vals : vals[0];
  }

  function rowChanged(r) {
    const v = rowValue(r), orig = r.param.value;
    if (Array.isArray(orig)) return v.some((x, i) => x !== orig[i]);
    return v !== orig;
  }

  function configDirty() { return configRows.some(rowChanged); }

  function clearRowError(r) {
    r.row.classList.remove('rejected');
    r.error.textContent = '';
    r.error.hidden = true;
    for (const inp of r.inputs) inp.classList.remove('bad');
  }
  // The error sits in the offending row, the offending elements are marked, and the row is
  // brought into view with the first of them focused.
  function showRowError(r, text, elements) {
    r.row.classList.add('rejected');
    r.error.textContent = text;
    r.error.hidden = false;
    for (const i of elements) if (r.inputs[i]) r.inputs[i].classList.add('bad');
    const first = r.inputs[elements.length ? elements[0] : 0];
    r.row.scrollIntoView({ block: 'center' });
    if (first) first.focus({ preventScroll: true });
  }
  // Elements outside the spec's bounds (the bounds the server checks), with why.
  function elementProblems(r) {
    const p = r.param;
    if (p.type === 'boolean' || p.type === 'choice') return [];
    const vals = Array.isArray(p.value) ? rowValue(r) : [rowValue(r)];
    const labels = Array.isArray(p.value) ? elementLabels(p, vals.length) : null;
    const out = [];
    vals.forEach((v, i) => {
      const name = p.name + (labels ? '[' + i + '] (' + labels[i] + ')' : '');
      const lo = boundAt(p.min, i), hi = boundAt(p.max, i);
      if (typeof v !== 'number' || !isFinite(v)) out.push({ i: i, text: name + ' is not a number' });
      else if (typeof lo === 'number' && v < lo) out.push({ i: i, text: name + ' = ' + v + ' is below its minimum ' + lo });
      else if (typeof hi === 'number' && v > hi) out.push({ i: i, text: name + ' = ' + v + ' is above its maximum ' + hi });
      else if (p.type === 'integer' && Math.round(v) !== v) out.push({ i: i, text: name + ' must be a whole number' });
    });
    return out;
  }

  function discardRow(r) {
    const p = r.param;
    const values = Array.isArray(p.value) ? p.value : [p.value];
    r.inputs.forEach((inp, i) => {
      if (p.type === 'boolean') inp.checked = !!values[i];
      else inp.value = String(values[i]);
    });
    clearRowError(r);
    onConfigEdit();
  }
  // Fills rows with `values` ({param: value}) as unsaved edits (a preset): applied only on Save.
  function fillRows(values) {
    const filled = [];
    for (const r of configRows) {
      if (!(r.param.name in values)) continue;
      const v = values[r.param.name];
      const list = Array.isArray(v) ? v : [v];
      if (list.length !== r.inputs.length) continue;
      r.inputs.forEach((inp, i) => {
        if (r.param.type === 'boolean') inp.checked = !!list[i];
        else inp.value = String(list[i]);
      });
      filled.push(r.param.name);
    }
    onConfigEdit();
    return filled;
  }
  Object.assign(state, { api: api, errorText: errorText, showMessage: showMessage, setConfigMessage: setConfigMessage,
    loadConfig: function (opts) { return loadConfig(opts); }, fillRows: fillRows, configDirty: function () { return configDirty(); },
    escapeHtml: escapeHtml, fixed: fixed });

  function onConfigEdit() {
    let dirty = false;
    for (const r of configRows) {
      const changed = rowChanged(r);
      r.row.classList.toggle('changed', changed);
      r.actions.hidden = !changed;
      r.actions.querySelector('.row-save').disabled = state.conn !== 'live';
      if (r.row.classList.contains('rejected')) clearRowError(r);
      if (changed) dirty = true;
    }
    $('save-config').disabled = !dirty || state.conn !== 'live';
    $('reset-config').disabled = !dirty;
    if (dirty) setConfigMessage('unsaved changes (run-time only)', 'warn');
    else setConfigMessage('', '');
  }

  function renderConfig() {
    const cfg = state.config;
    const tbody = $('config-table').tBodies[0];
    tbody.innerHTML = '';
    configRows = [];
    if (!cfg) return;
    $('config-file').textContent = cfg.source_file || '(built-in defaults)';
    const alg = state.active || cfg.algorithm;
    state.configAlgorithm = alg;
    $('config-table').dataset.algorithm = alg;
    $('config-title').textContent = alg ? 'parameters of ' + alg : '';
    const params = (cfg.parameters && cfg.parameters[alg]) || [];
    if (!params.length) {
      const tr = document.createElement('tr');
      tr.className = 'empty';
      tr.innerHTML = '<td colspan="5">' + escapeHtml(alg || '?') + ' has no parameters</td>';
      tbody.appendChild(tr);
    }
    for (const p of params) {
      const tr = document.createElement('tr');
      tr.dataset.param = p.name;
      const nameTd = document.createElement('td');
      nameTd.className = 'pname';
      nameTd.textContent = p.name;
      nameTd.title = p.description || '';
      if (p.description) nameTd.classList.add('has-desc');
      const valueTd = document.createElement('td');
      valueTd.className = 'pvalue';
      const isVector = Array.isArray(p.value);
      const values = isVector ? p.value : [p.value];
      const labels = isVector ? elementLabels(p, values.length) : [null];
      const inputs = values.map((v, i) => makeInput(p, v, i, labels[i]));
      const wrap = document.createElement('div');
      wrap.className = isVector ? 'vec' : 'scalar';
      inputs.forEach((inp, i) => {
        if (!isVector) { wrap.appendChild(inp); return; }
        const l = document.createElement('label');
        l.className = 'el';
        const s = document.createElement('span');
        s.className = 'el-name';
        s.textContent = labels[i];
        l.append(s, inp);
        wrap.appendChild(l);
      });
      const err = document.createElement('div');
      err.className = 'row-error';
      err.setAttribute('role', 'alert');
      err.hidden = true;
      // Save / Discard next to the edited row (shown while it differs from the server's value).
      const actions = document.createElement('span');
      actions.className = 'row-actions';
      actions.hidden = true;
      const rowSave = document.createElement('button');
      rowSave.type = 'button';
      rowSave.className = 'row-save';
      rowSave.textContent = 'Save';
      rowSave.title = 'Apply this row now (run-time; "Save to file" keeps it)';
      const rowDiscard = document.createElement('button');
      rowDiscard.type = 'button';
      rowDiscard.className = 'row-discard';
      rowDiscard.textContent = 'Discard';
      rowDiscard.title = 'Put back the server\'s value of this row';
      actions.append(rowSave, rowDiscard);
      valueTd.append(wrap, actions, err);
      const unitTd = document.createElement('td');
      unitTd.className = 'punit';
      unitTd.textContent = p.unit && p.unit !== '-' ? p.unit : '';
      const boundsTd = document.createElement('td');
      boundsTd.className = 'pbounds';
      boundsTd.textContent = boundsText(p);
      boundsTd.title = boundsText(p);
      const defTd = document.createElement('td');
      defTd.className = 'pdefault';
      defTd.textContent = valueText(p.default);
      defTd.title = 'default ' + valueText(p.default);
      tr.append(nameTd, valueTd, unitTd, boundsTd, defTd);
      if (p.default !== undefined && valueText(p.default) !== valueText(p.value)) tr.classList.add('non-default');
      tbody.appendChild(tr);
      const entry = { param: p, inputs: inputs, row: tr, error: err, actions: actions };
      rowSave.addEventListener('click', () => saveConfig([entry]));
      rowDiscard.addEventListener('click', () => discardRow(entry));
      configRows.push(entry);
    }
    $('save-config').disabled = true;
    $('reset-config').disabled = true;
    renderLimits();
    if (state.onConfigRendered) state.onConfigRendered(cfg);
  }

  function renderLimits() {
    const cfg = state.config;
    const tbody = $('limits-table').tBodies[0];
    tbody.innerHTML = '';
    const lim = cfg.limits || {};
    let h = '<tr><th></th><th>min</th><th>max</th><th>velocity</th><th>acceleration</th></tr>';
    for (const d of DOFS) {
      const l = lim[d];
      if (!l) continue;
      const k = isAngle(d) ? RAD2DEG : 1;
      const u = isAngle(d) ? ['°', '°/s', '°/s²'] : ['m', 'm/s', 'm/s²'];
      h += '<tr><th>' + d + '</th><td>' + fmt(l.min * k, 3) + ' ' + u[0] + '</td><td>' + fmt(l.max * k, 3) + ' ' + u[0] +
        '</td><td>' + fmt(l.velocity * k, 3) + ' ' + u[1] + '</td><td>' + fmt(l.acceleration * k, 2) + ' ' + u[2] + '</td></tr>';
    }
    const loop = cfg.loop || {};
    const loopText = Object.keys(loop).map((k) => k + ' = ' + valueText(loop[k])).join(', ');
    if (loopText) h += '<tr><th>loop</th><td colspan="4">' + escapeHtml(loopText) + '</td></tr>';
    tbody.innerHTML = h;
  }

  // opts.reason: 'reconnect' | 'restart' (the page says so; unsaved edits are replaced by the
  // server's values, since they were made against values that may no longer hold).
  async function loadConfig(opts) {
    const reason = opts && opts.reason;
    const dirty = configDirty();
    const r = await api('GET', '/api/config');
    if (!r.ok || !r.body) {
      setConfigMessage('Could not read the configuration: ' + errorText(r), 'error');
      return false;
    }
    state.config = r.body;
    state.configLoads = (state.configLoads || 0) + 1;
    if (r.body.algorithm && (reason || !state.active)) state.active = r.body.algorithm;
    renderConfig();
    if (reason) {
      setConfigMessage('Reloaded from the server after a ' + reason + (dirty ? '; your unsaved edits were discarded' : '') +
        ' — run-time edits made before a server restart are gone', 'warn');
    }
    return true;
  }

  // The effective algorithm parameters as YAML (the `algorithm:` and `algorithms:` sections of
  // config/otolith.yaml): what to merge into the file to keep the run-time edits.
  function yamlScalar(v) {
    if (typeof v === 'number') return String(v);
    if (typeof v === 'boolean') return v ? 'true' : 'false';
    return JSON.stringify(String(v));   // a JSON string is a valid YAML double-quoted scalar
  }
  function configYaml(cfg) {
    if (!cfg) return '';
    const lines = ['# Effective algorithm parameters exported by the Otolith dashboard at ' + new Date().toISOString(),
      '# from ' + (cfg.source_file || 'the built-in defaults') + ' plus run-time edits (units as the field names say).',
      'algorithm: ' + yamlScalar(cfg.algorithm || state.active), 'algorithms:'];
    for (const name of Object.keys(cfg.parameters || {}).sort()) {
      const params = cfg.parameters[name];
      if (!params.length) continue;
      lines.push('  ' + name + ':');
      for (const p of params) {
        const v = Array.isArray(p.value) ? '[' + p.value.map(yamlScalar).join(', ') + ']' : yamlScalar(p.value);
        lines.push('    ' + p.name + ': ' + v);
      }
    }
    return lines.join('\n') + '\n';
  }
  state.configYaml = configYaml;
  async function exportConfig() {
    // The server's values now (another client may have changed some), without touching the table.
    const r = await api('GET', '/api/config');
    const cfg = r.ok && r.body && r.body.parameters ? r.body : state.config;
    if (!r.ok) showMessage('Exporting the values last received: ' + errorText(r), 'warn');
    const blob = new Blob([configYaml(cfg)], { type: 'application/yaml' });
    const a = document.createElement('a');
    a.href = URL.createObjectURL(blob);
    a.download = 'otolith-effective.yaml';
    document.body.appendChild(a);
    a.click();
    setTimeout(() => { URL.revokeObjectURL(a.href); a.remove(); }, 1000);
  }

  // Applies the changed rows (all, or `only`: a row's own Save) at run time with PUT /api/config.
  async function saveConfig(only) {
    const changes = {};
    const changedRows = [];
    const rows = Array.isArray(only) ? only : configRows;
    const keep = Array.isArray(only) ? configRows.filter((r) => only.indexOf(r) < 0 && rowChanged(r))
      .map((r) => ({ name: r.param.name, value: rowValue(r) })) : [];
    for (const r of rows) clearRowError(r);
    for (const r of rows) {
      if (!rowChanged(r)) continue;
      const v = rowValue(r);
      const bad = (Array.isArray(v) ? v : [v]).some((x) => typeof x === 'number' && !isFinite(x));
      if (bad) {
        const probs = elementProblems(r).filter((x) => /not a number/.test(x.text));
        showRowError(r, probs.map((x) => x.text).join('; ') || r.param.name + ': not a number', probs.map((x) => x.i));
        setConfigMessage('Not saved: ' + (probs.length ? probs[0].text : r.param.name + ': not a number') + ' (see the row)', 'error');
        return;
      }
      changes[r.param.name] = v;
      changedRows.push(r);
    }
    if (!changedRows.length) return;
    const alg = state.configAlgorithm;
    const body = { algorithms: {} };
    body.algorithms[alg] = changes;
    $('save-config').disabled = true;
    setConfigMessage('saving…', 'info');
    const r = await api('PUT', '/api/config', body);
    if (r.ok) {
      if (r.body && r.body.parameters) state.config = r.body;
      else await loadConfig();
      renderConfig();
      // A row's own Save leaves the other rows' edits pending.
      if (keep.length) fillRows(keep.reduce((o, k) => { o[k.name] = k.value; return o; }, {}));
      if (state.onConfigApplied) state.onConfigApplied(alg, changes);
      setConfigMessage('Saved ' + Object.keys(changes).join(', ') + ' (' + alg + ') — run-time only, lost on restart unless saved to file', 'ok');
      showMessage('Configuration saved (run-time only)', 'ok');
      logEvent('config', 'saved ' + Object.keys(changes).map((k) => k + ' = ' + valueText(changes[k])).join(', ') + ' (' + alg + ', from this page)');
    } else {
      const field = (r.body && r.body.field) || '';
      const leaf = field.split('.').pop().split('[')[0];
      let shown = false;
      for (const row of changedRows) {
        if (field && (field === row.param.name || leaf === row.param.name)) {
          const probs = elementProblems(row);
          const detail = probs.length ? ' — ' + probs.map((x) => x.text).join('; ') : '';
          showRowError(row, errorText(r) + detail, probs.map((x) => x.i));
          shown = true;
        }
      }
      if (!shown && changedRows.length === 1) { showRowError(changedRows[0], errorText(r), []); shown = true; }
      setConfigMessage('Not saved: ' + errorText(r) + (shown ? ' (see the highlighted row)' : ''), 'error');
      logEvent('config', 'save refused: ' + errorText(r));
      $('save-config').disabled = false;
    }
  }

  // ---------------------------------------------------------------- sessions

  function fmtStart(s) {
    const d = new Date(s);
    if (isNaN(d.getTime())) return String(s || '');
    const pad = (n) => (n < 10 ? '0' : '') + n;
    return d.getFullYear() + '-' + pad(d.getMonth() + 1) + '-' + pad(d.getDate()) + ' ' +
      pad(d.getHours()) + ':' + pad(d.getMinutes()) + ':' + pad(d.getSeconds());
  }
  function fmtDuration(s) {
    if (typeof s !== 'number') return '—';
    if (s < 60) return s.toFixed(1) + ' s';
    return Math.floor(s / 60) + ' min ' + (s % 60).toFixed(0) + ' s';
  }
  function metric(m, ch, key, digits) {
    return m && m[ch] && typeof m[ch][key] === 'number' ? m[ch][key].toFixed(digits) : '—';
  }

  // A session's start on the charts' axis (time since server start), when it is this server run's.
  function sinceStart(start) {
    const d = new Date(start).getTime();
    if (!state.last || !state.lastFrameWall || isNaN(d)) return '';
    const t = num(state.last.t);
    if (t === null) return '';
    const ts = t - (state.lastFrameWall - d) / 1000;
    return ts >= -1 ? ' <span class="since" title="on the charts\u2019 axis: time since server start">t ' + fixed(Math.max(0, ts), 0) + ' s</span>' : '';
  }

  let sessionsBusy = false;
  async function refreshSessions() {
    if (sessionsBusy) return;
    sessionsBusy = true;
    const r = await api('GET', '/api/sessions');
    sessionsBusy = false;
    if (!r.ok) {
      $('sessions-updated').textContent = 'could not list: ' + errorText(r);
      return;
    }
    const list = Array.isArray(r.body) ? r.body.slice() : ((r.body && r.body.sessions) || []);
    list.sort((a, b) => String(b.start || b.id).localeCompare(String(a.start || a.id)));
    $('sessions-updated').textContent = list.length + ' recorded · updated ' + new Date().toLocaleTimeString();
    const key = JSON.stringify(list);
    if (key === state.sessionsKnown) return;
    state.sessionsKnown = key;
    const tbody = $('sessions').tBodies[0];
    if (!list.length) {
      tbody.innerHTML = '<tr class="empty"><td colspan="13">no sessions yet</td></tr>';
      return;
    }
    let h = '';
    for (const s of list) {
      const id = String(s.id);
      const m = s.metrics || {};
      const href = '/api/sessions/' + encodeURIComponent(id) + '/samples.csv';
      h += '<tr data-session="' + escapeHtml(id) + '"><td class="sid">' + escapeHtml(id) + '</td><td>' +
        escapeHtml(fmtStart(s.start)) + sinceStart(s.start) + '</td><td>' + fmtDuration(s.duration_s) +
        (s.recording || s.open ? ' <span class="recording">● recording</span>' : '') +
        (s.truncated ? ' <span class="truncated" title="the CSV reached its size limit">CSV truncated</span>' : '') + '</td><td>' +
        escapeHtml((s.algorithms || []).join(', ')) + '</td><td>' + (typeof s.samples === 'number' ? s.samples : '—') +
        '</td><td class="felt-score">' + (typeof m.felt_score === 'number' ? m.felt_score.toFixed(3) : '—') +
        '</td><td class="false-cues">' + (m.false_cues ? m.false_cues.specific_force + ' / ' + m.false_cues.rotation : '—') +
        '</td><td>' + metric(m, 'f_x', 'rmse', 3) + '</td><td>' + metric(m, 'f_y', 'rmse', 3) + '</td><td>' +
        metric(m, 'f_x', 'correlation', 2) + '</td><td>' + metric(m, 'f_y', 'correlation', 2) +
        '</td><td><a href="' + href + '" download>CSV</a>' +
        (s.mcap && !(s.recording || s.open)
          ? ' <a class="mcap" href="/api/sessions/' + encodeURIComponent(id) + '/session.mcap" download ' +
            'title="the session as MCAP, for Foxglove">MCAP</a>' : '') + '</td><td>' +
        (s.recording || s.open ? '' : '<button type="button" class="open-session" data-session="' + escapeHtml(id) + '">Open</button>' +
          ' <label class="compare-pick" title="pick two sessions, then Compare"><input type="checkbox" class="compare-pick" data-session="' +
          escapeHtml(id) + '"' + (state.comparePicked && state.comparePicked.has(id) ? ' checked' : '') + '> compare</label>') + '</td></tr>';
    }
    tbody.innerHTML = h;
    if (state.onSessionsListed) state.onSessionsListed(list);
  }

  // ---------------------------------------------------------------- start

  // ---------------------------------------------------------------- a recorded session
  // Its CSV (the recorder's columns), split into segments where the algorithm changes; per
  // segment the metrics as the server computes them for the whole session (the platform felt of
  // each ACTIVE row against the vehicle felt of the next row), charts of the six felt channels
  // with the segment boundaries marked.
  const sessionCharts = [];
  function parseCsv(text) {
    const lines = text.split('\n').filter((l) => l.length);
    const head = lines.shift().split(',');
    const col = {};
    head.forEach((h, i) => { col[h] = i; });
    const rows = lines.map((l) => l.split(','));
    return { col: col, rows: rows };
  }
  function sessionSegments(csv) {
    const c = csv.col, rows = csv.rows;
    const names = ['fv_x', 'fv_y', 'fv_z', 'wv_x', 'wv_y', 'wv_z', 'fp_x', 'fp_y', 'fp_z', 'wp_x', 'wp_y', 'wp_z'];
    const felt = names.map((n) => rows.map((r) => Number(r[c[n]])));
    const t = rows.map((r) => Number(r[c.t]));
    const alg = rows.map((r) => r[c.algorithm]);
    const active = rows.map((r) => r[c.mode] === 'ACTIVE');
    const segs = [];
    for (let k = 0; k < rows.length; k++) {
      if (!segs.length || segs[segs.length - 1].algorithm !== alg[k]) segs.push({ algorithm: alg[k], from: k, to: k });
      else segs[segs.length - 1].to = k;
    }
    const th = F_THRESHOLD.concat(W_THRESHOLD.map((d) => d / RAD2DEG));
    // As the recorder: only ENGAGING and ACTIVE rows are kept for the metrics, and each ACTIVE one
    // is paired with the row right after it when that one is kept (never across a PARKING stretch).
    const kept = (k) => rows[k][c.mode] === 'ENGAGING' || rows[k][c.mode] === 'ACTIVE';
    const next = new Array(rows.length).fill(-1);
    for (let k = 0; k + 1 < rows.length; k++) if (kept(k) && kept(k + 1)) next[k] = k + 1;
    for (const s of segs) {
      const sq = [0, 0, 0, 0, 0, 0];
      let n = 0, score = 0, cues = 0;
      for (let k = s.from; k <= s.to; k++) {
        let cue = false;
        for (let ch = 0; ch < 6; ch++) if (falseCue(felt[ch][k], felt[ch + 6][k], th[ch])) cue = true;
        if (cue) cues++;
        const k1 = next[k];
        if (!active[k] || k1 < 0) continue;
        n++;
        for (let ch = 0; ch < 6; ch++) {
          const e = felt[ch + 6][k] - felt[ch][k1];
          sq[ch] += e * e;
          score += (e / th[ch]) * (e / th[ch]);
        }
      }
      s.active = n;
      s.rmse = sq.map((v) => (n ? Math.sqrt(v / n) : null));
      s.felt_score = n ? Math.sqrt(score / (6 * n)) : null;
      s.false_cue_rows = cues;
      s.t0 = t[s.from];
      s.t1 = t[s.to];
    }
    return { t: t, felt: felt, segments: segs };
  }
  // For compare.js: the CSV's rows and segments, and the charts' look.
  Object.assign(state, { parseCsv: parseCsv, sessionSegments: sessionSegments, fmt: fmt, tickText: tickText,
    niceSplits: niceSplits, chartWidth: chartWidth, chartHeight: CHART_HEIGHT, colors: { car: CAR_COLOR, platform: PLATFORM_COLOR,
      axis: AXIS_COLOR, grid: GRID_COLOR }, RAD2DEG: RAD2DEG });
  async function openSession(id) {
    const view = $('session-view');
    state.sessionNotes = [];
    view.hidden = false;
    $('session-title').textContent = id;
    $('session-note').textContent = 'loading…';
    let text;
    try {
      const r = await fetch('/api/sessions/' + encodeURIComponent(id) + '/samples.csv', { cache: 'no-store' });
      if (!r.ok) throw new Error('HTTP ' + r.status);
      text = await r.text();
    } catch (e) {
      $('session-note').textContent = 'could not load: ' + e.message;
      return;
    }
    const s = sessionSegments(parseCsv(text));
    state.session = { id: id, segments: s.segments };
    $('session-note').textContent = s.t.length + ' rows · ' + s.segments.length + ' segment(s) · drag to zoom, double-click to reset';
    const f = (v, d) => (v === null ? '—' : fixed(v, d));
    $('session-segments').tBodies[0].innerHTML = s.segments.map((g, i) =>
      '<tr data-segment="' + i + '"><td>' + (i + 1) + '</td><td>' + escapeHtml(g.algorithm) + '</td><td>' + fixed(g.t0, 1) + '–' + fixed(g.t1, 1) +
      ' s</td><td>' + g.active + '</td><td class="felt-score">' + f(g.felt_score, 3) + '</td><td>' +
      g.rmse.slice(0, 3).map((v) => f(v, 3)).join(' / ') + '</td><td>' +
      g.rmse.slice(3).map((v) => f(v === null ? null : v * RAD2DEG, 2)).join(' / ') + '</td><td>' + g.false_cue_rows + '</td></tr>').join('');
    for (const c of sessionCharts) c.destroy();
    sessionCharts.length = 0;
    const host = $('session-charts');
    host.innerHTML = '';
    const bounds = s.segments.slice(1).map((g) => g.t0);
    const labels = ['f_x [m/s²]', 'f_y [m/s²]', 'f_z [m/s²]', 'ω_x [deg/s]', 'ω_y [deg/s]', 'ω_z [deg/s]'];
    for (let ch = 0; ch < 6; ch++) {
      const k = ch < 3 ? 1 : RAD2DEG;
      const el = document.createElement('div');
      el.className = 'chart';
      host.appendChild(el);
      const u = new uPlot({
        title: labels[ch], width: chartWidth(el), height: CHART_HEIGHT,
        cursor: { sync: { key: 'session' } },
        scales: { x: { time: false } },
        axes: [{ label: 'time since server start [s]', labelSize: 12, labelGap: 0, labelFont: '11px system-ui, sans-serif', size: 34,
          values: tickText, stroke: AXIS_COLOR, grid: { stroke: GRID_COLOR } },
          { size: 50, splits: niceSplits, values: tickText, stroke: AXIS_COLOR, grid: { stroke: GRID_COLOR } }],
        series: [{ label: 't [s]', value: (uu, v) => fmt(v, 2) },
          { label: 'car', stroke: CAR_COLOR, width: 1.5, value: (uu, v) => fmt(v, 2) },
          { label: 'platform', stroke: PLATFORM_COLOR, width: 1.5, value: (uu, v) => fmt(v, 2) }],
        hooks: { draw: [(uu) => {
          const cx = uu.ctx;
          cx.save();
          cx.strokeStyle = '#7c3aed';
          cx.setLineDash([4, 3]);
          cx.fillStyle = '#7c3aed';
          cx.font = '11px system-ui, sans-serif';
          s.segments.forEach((g, i) => {
            if (g.t0 < uu.scales.x.min || g.t0 > uu.scales.x.max) return;
            const x = Math.round(uu.valToPos(g.t0, 'x', true)) + 0.5;
            if (i > 0) { cx.beginPath(); cx.moveTo(x, uu.bbox.top); cx.lineTo(x, uu.bbox.top + uu.bbox.height); cx.stroke(); }
            // The label only where it fits before the next segment.
            const end = i + 1 < s.segments.length ? uu.valToPos(s.segments[i + 1].t0, 'x', true) : uu.bbox.left + uu.bbox.width;
            if (end - x > cx.measureText(g.algorithm).width + 6) cx.fillText(g.algorithm, x + 3, uu.bbox.top + 12);
          });
          // The operator's markers (notes with a time), as on the live charts.
          cx.strokeStyle = EVENT_COLORS.marker;
          let row = 0;
          for (const n of state.sessionNotes || []) {
            if (typeof n.t_s !== 'number' || n.t_s < uu.scales.x.min || n.t_s > uu.scales.x.max) continue;
            const x = Math.round(uu.valToPos(n.t_s, 'x', true)) + 0.5;
            cx.beginPath(); cx.moveTo(x, uu.bbox.top); cx.lineTo(x, uu.bbox.top + uu.bbox.height); cx.stroke();
            markerLabel(cx, x, uu.bbox.top + 14 + 12 * (row++ % 3), n.text, uu.bbox.left, uu.bbox.left + uu.bbox.width);
          }
          cx.restore();
        }] },
      }, [s.t, s.felt[ch].map((v) => v * k), s.felt[ch + 6].map((v) => v * k)], el);
      sessionCharts.push(u);
    }
    state.session.bounds = bounds;
    state.sessionCharts = sessionCharts;
    if (state.onSessionOpened) state.onSessionOpened(id);
    view.scrollIntoView({ block: 'start' });
  }

  // ---------------------------------------------------------------- keyboard
  // P pause/resume, 1–5 window, Esc back to live. Space is never an action: it does not press a
  // focused button (Engage/Park) and does not scroll the page.
  function typing(t) {
    return t && (t.tagName === 'INPUT' || t.tagName === 'TEXTAREA' || t.tagName === 'SELECT' || t.isContentEditable);
  }
  function onKey(e) {
    if (e.key === ' ' || e.code === 'Space') {
      if (!typing(e.target)) e.preventDefault();
      return;
    }
    if (typing(e.target) || e.ctrlKey || e.metaKey || e.altKey) return;
    if (e.key === 'p' || e.key === 'P') { setPaused(!state.paused); e.preventDefault(); }
    else if (e.key === 'Escape') { if (state.paused) setPaused(false); }
    else if (/^[1-5]$/.test(e.key)) { setWindow(WINDOWS_S[Number(e.key) - 1]); e.preventDefault(); }
  }
  function onKeyUp(e) {
    if ((e.key === ' ' || e.code === 'Space') && !typing(e.target)) e.preventDefault();
  }

  async function loadStatus() {
    const r = await api('GET', '/api/status');
    if (r.ok && r.body && !state.last) onFrame(r.body);
  }

  function start() {
    buildUsage();
    buildCharts();
    sizeCanvas();
    drawPlatform();
    $('algorithm').addEventListener('change', onAlgorithmChange);
    $('pause').addEventListener('click', () => setPaused(!state.paused));
    $('window').addEventListener('change', () => setWindow(Number($('window').value)));
    document.addEventListener('keydown', onKey, true);
    document.addEventListener('keyup', onKeyUp, true);
    renderChartTools();
    renderEvents();
    $('engage').addEventListener('click', () => request('/api/engage', 'Engage'));
    $('park').addEventListener('click', () => request('/api/park', 'Park'));
    $('save-config').addEventListener('click', saveConfig);
    $('export-config').addEventListener('click', exportConfig);
    $('sessions').addEventListener('click', (e) => {
      const b = e.target.closest('button.open-session');
      if (b) openSession(b.dataset.session);
    });
    $('session-close').addEventListener('click', () => { $('session-view').hidden = true; });
    $('reset-config').addEventListener('click', () => { renderConfig(); setConfigMessage('', ''); });
    connect();
    loadConfig().then(() => loadAlgorithms()).then(loadStatus);
    refreshSessions();
    setInterval(refreshSessions, SESSIONS_REFRESH_MS);
  }

  if (document.readyState === 'loading') document.addEventListener('DOMContentLoaded', start);
  else start();
})();
