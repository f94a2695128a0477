// Otolith live dashboard: one frame every 40 ms over /ws, the HTTP API for everything else.
// Plain ES2017, no build step; uPlot (global `uPlot`) is loaded before this file.
// Frames follow algorithms.md §1: x forward, y right, z down; angles in rad on the wire.
'use strict';
(function () {
  const WINDOW_S = 20;             // scrolling window of the live charts
  const CHART_INTERVAL_MS = 80;    // redraw the charts at most this often (they cost the most)
  const SESSIONS_REFRESH_MS = 4000;
  const STALE_AFTER_MS = 1500;     // no frame for this long: the stream is shown as stale
  const RECONNECT_MIN_MS = 500;
  const RECONNECT_MAX_MS = 8000;
  const USAGE_HIGH = 0.95;         // at or above: a limit is (about to be) hit
  const DOFS = ['x', 'y', 'z', 'roll', 'pitch', 'yaw'];
  const RAD2DEG = 180 / Math.PI;
  const CAR_COLOR = '#1f2933';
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
  };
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

  function fmt(v, digits) {
    return typeof v === 'number' && isFinite(v) ? v.toFixed(digits) : '—';
  }
  function fmtUs(us) {
    if (typeof us !== 'number' || !isFinite(us)) return '—';
    return us >= 1000 ? (us / 1000).toFixed(2) + ' ms' : us.toFixed(0) + ' µs';
  }
  function isAngle(dof) { return dof === 'roll' || dof === 'pitch' || dof === 'yaw'; }
  function escapeHtml(s) {
    return String(s).replace(/[&<>"']/g, (c) =>
      ({ '&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;', "'": '&#39;' })[c]);
  }
  function num(v) { return typeof v === 'number' && isFinite(v) ? v : null; }
  function at(a, i) { return Array.isArray(a) ? num(a[i]) : null; }

  // ---------------------------------------------------------------- live buffers

  const buf = {
    t: [],
    carF: [[], [], []], platF: [[], [], []],
    carW: [[], [], []], platW: [[], [], []],
    pose: [[], [], [], [], [], []],
  };
  function allSeries() {
    return [buf.t].concat(buf.carF, buf.platF, buf.carW, buf.platW, buf.pose);
  }
  function clearBuffers() { for (const a of allSeries()) a.length = 0; }

  function pushFrame(f) {
    const t = num(f.t);
    if (t === null) return;
    if (state.tmax !== null && t < state.tmax - 1) clearBuffers();   // server restarted
    state.tmax = t;
    const felt = f.felt || {};
    const car = felt.vehicle || {};
    const plat = felt.platform || {};
    const pose = (f.command && f.command.pose) || [];
    buf.t.push(t);
    for (let i = 0; i < 3; i++) {
      buf.carF[i].push(at(car.f, i));
      buf.platF[i].push(at(plat.f, i));
      const cw = at(car.w, i), pw = at(plat.w, i);
      buf.carW[i].push(cw === null ? null : cw * RAD2DEG);
      buf.platW[i].push(pw === null ? null : pw * RAD2DEG);
    }
    for (let i = 0; i < 6; i++) {
      const p = at(pose, i);
      buf.pose[i].push(p === null ? null : (i >= 3 ? p * RAD2DEG : p));
    }
    // Drop what has scrolled out (one second of margin so the left edge stays drawn).
    let drop = 0;
    while (drop < buf.t.length && buf.t[drop] < t - WINDOW_S - 1) drop++;
    if (drop > 0) for (const a of allSeries()) a.splice(0, drop);
  }

  // ---------------------------------------------------------------- charts

  const charts = [];   // {u, kind, index, el}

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

  // A fixed 20 s window: it fills from the left, then scrolls.
  function xRange() {
    if (state.tmax === null || !buf.t.length) return [0, WINDOW_S];
    const lo = Math.max(state.tmax - WINDOW_S, buf.t[0]);
    return [lo, lo + WINDOW_S];
  }

  function chartWidth(el) { return Math.max(160, Math.floor(el.clientWidth) - 2); }

  function makeChart(container, title, unit, series, yRange, kind, index) {
    const el = document.createElement('div');
    el.className = 'chart';
    container.appendChild(el);
    const digits = unit === 'm' ? 3 : 2;
    const opts = {
      title: title,
      width: chartWidth(el),
      height: 150,
      cursor: { drag: { x: false, y: false }, points: { show: false } },
      legend: { live: false },   // labels only: keeps the charts dense
      scales: {
        x: { time: false, range: xRange },
        y: { range: yRange },
      },
      axes: [
        { size: 26, space: 50, values: (u, vals) => vals.map((v) => v.toFixed(0)), grid: { stroke: '#eceff3' }, ticks: { size: 4 } },
        { size: 46, label: unit, labelSize: 14, grid: { stroke: '#eceff3' }, ticks: { size: 4 } },
      ],
      series: [{ label: 't [s]', value: (u, v) => fmt(v, 2) }].concat(series.map((s) => Object.assign({
        width: 1.5, points: { show: false }, spanGaps: false, value: (u, v) => fmt(v, digits),
      }, s))),
    };
    const data = [buf.t].concat(series.map(() => []));
    const u = new uPlot(opts, data, el);
    // The second limit line needs no legend entry of its own.
    const entries = u.root.querySelectorAll('.u-legend .u-series');
    for (const e of entries) if (e.textContent.trim() === 'min') e.style.display = 'none';
    charts.push({ u: u, kind: kind, index: index, el: el });
    return u;
  }

  function buildCharts() {
    const force = $('charts-force'), rot = $('charts-rotation'), cmd = $('charts-command');
    const axes = ['x', 'y', 'z'];
    for (let i = 0; i < 3; i++) {
      makeChart(force, 'f' + axes[i], 'm/s²', [
        { label: 'car', stroke: CAR_COLOR },
        { label: 'platform', stroke: PLATFORM_COLOR },
      ], symmetricRange(0.5), 'force', i);
    }
    for (let i = 0; i < 3; i++) {
      makeChart(rot, 'ω' + axes[i], 'deg/s', [
        { label: 'car', stroke: CAR_COLOR },
        { label: 'platform', stroke: PLATFORM_COLOR },
      ], symmetricRange(2), 'rotation', i);
    }
    for (let i = 0; i < 6; i++) {
      const dof = DOFS[i];
      const unit = isAngle(dof) ? 'deg' : 'm';
      makeChart(cmd, dof, unit, [
        { label: 'command', stroke: COMMAND_COLOR },
        { label: 'limits', stroke: LIMIT_COLOR, width: 1, dash: [5, 4] },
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

  let lastChartDraw = 0;
  function drawCharts(now) {
    if (now - lastChartDraw < CHART_INTERVAL_MS) return false;
    lastChartDraw = now;
    const n = buf.t.length;
    for (const c of charts) {
      let data;
      if (c.kind === 'force') data = [buf.t, buf.carF[c.index], buf.platF[c.index]];
      else if (c.kind === 'rotation') data = [buf.t, buf.carW[c.index], buf.platW[c.index]];
      else {
        const lim = limitOf(DOFS[c.index]);
        data = [buf.t, buf.pose[c.index], constant(lim ? lim.max : null, n), constant(lim ? lim.min : null, n)];
      }
      c.u.setData(data);
    }
    return true;
  }

  let resizeTimer = 0;
  window.addEventListener('resize', () => {
    clearTimeout(resizeTimer);
    resizeTimer = setTimeout(() => {
      for (const c of charts) c.u.setSize({ width: chartWidth(c.el), height: 150 });
      sizeCanvas();
      drawPlatform();
    }, 150);
  });

  // ---------------------------------------------------------------- header

  const MODES = ['PARKED', 'ENGAGING', 'ACTIVE', 'PARKING', 'FAULT'];

  function renderHeader(f) {
    const mode = MODES.indexOf(f.mode) >= 0 ? f.mode : 'unknown';
    const modeEl = $('mode');
    modeEl.textContent = f.mode || '—';
    modeEl.className = 'mode mode-' + mode.toLowerCase();
    document.body.dataset.mode = f.mode || '';
    $('engage').classList.toggle('primary', mode === 'PARKED' || mode === 'FAULT');
    $('park').classList.toggle('primary', mode === 'ACTIVE' || mode === 'ENGAGING');

    const input = f.input || {};
    const age = num(input.age_s);
    const ageEl = $('input-age');
    // A negative age means no input has arrived yet.
    ageEl.textContent = age === null ? '—' : age < 0 ? 'none' :
      (age < 1 ? (age * 1000).toFixed(0) + ' ms' : age.toFixed(1) + ' s');
    ageEl.className = age !== null && (age < 0 || age > 0.1) ? 'warn' : '';
    $('input-rate').textContent = num(input.rate_hz) === null ? '' : '@ ' + input.rate_hz.toFixed(0) + ' Hz';
    $('input-rejected').textContent = input.rejected ? ' · ' + input.rejected + ' rejected' : '';
    // One vehicle is followed; another live publisher on the topic is ignored, and shown here.
    const foreign = $('foreign-badge');
    foreign.hidden = input.foreign_publisher !== true;
    if (input.foreign_publisher === true)
      foreign.title = 'Ignoring ' + (input.foreign_publishers || 1) + ' other publisher(s) on the vehicle topic (' +
        (input.foreign_samples || 0) + ' samples; last ' + (input.last_foreign_publisher || '?') +
        '); following ' + (input.publisher || '?');
    const timing = f.timing || {};
    $('jitter').textContent = fmtUs(timing.period_jitter_p99_us);
    $('step').textContent = fmtUs(timing.step_p99_us);
    $('server-time').textContent = fmt(f.t, 1) + ' s';

    const faultEl = $('fault');
    if (f.fault) {
      faultEl.textContent = 'Fault: ' + f.fault;
      faultEl.hidden = false;
    } else {
      faultEl.hidden = true;
    }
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
      parts.push(DOFS[i] + ' ' + (v === null ? '—' : (i >= 3 ? (v * RAD2DEG).toFixed(1) + '°' : (v * 100).toFixed(1) + ' cm')));
    }
    $('pose-text').textContent = parts.join('  ');
  }

  // ---------------------------------------------------------------- connection

  let socket = null;
  let reconnectDelay = RECONNECT_MIN_MS;
  let reconnectTimer = 0;

  function setConnection(kind, text) {
    const el = $('connection');
    el.className = 'conn conn-' + kind;
    el.textContent = text;
  }

  function connect() {
    clearTimeout(reconnectTimer);
    const scheme = location.protocol === 'https:' ? 'wss://' : 'ws://';
    setConnection('connecting', 'connecting…');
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
      setConnection('open', 'live');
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
      scheduleReconnect();
    };
    ws.onerror = () => { /* onclose follows and reconnects */ };
  }

  function scheduleReconnect() {
    const delay = reconnectDelay;
    reconnectDelay = Math.min(reconnectDelay * 2, RECONNECT_MAX_MS);
    setConnection('closed', 'disconnected · retry in ' + (delay / 1000).toFixed(1) + ' s');
    reconnectTimer = setTimeout(connect, delay);
  }

  // A stream that stays open but stops sending is shown as such.
  setInterval(() => {
    if (socket && socket.readyState === WebSocket.OPEN) {
      const silent = performance.now() - state.lastFrameAt;
      if (state.lastFrameAt && silent > STALE_AFTER_MS) setConnection('stale', 'stale · ' + (silent / 1000).toFixed(0) + ' s');
      else if (state.lastFrameAt) setConnection('open', 'live');
    }
  }, 500);

  function onFrame(f) {
    if (!f || typeof f !== 'object') return;
    state.frames++;
    window.otolithFrames = state.frames;
    state.last = f;
    state.lastFrameAt = performance.now();
    pushFrame(f);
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
      renderUsage(f);
      drawPlatform();
      if (!drawCharts(now)) {
        // Charts were drawn too recently: make sure the latest frame is drawn soon.
        setTimeout(scheduleRender, CHART_INTERVAL_MS);
      }
    });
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

  function renderUsage(f) {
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
        c.val.textContent = u === null ? '—' : (u * 100).toFixed(0) + '%';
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

    ctx.fillStyle = '#52606d';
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
    ctx.strokeStyle = '#d9e2ec';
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
    const deg = (v) => (v * RAD2DEG).toFixed(1) + '°';
    const third = w / 3;
    // Side: x right, z down; nose-up pitch turns the nose up (counter-clockwise on screen).
    drawView(0, third, h, 'side (x–z)', lx, lz, p(0), p(2), -p(4), SIDE, 'pitch ' + deg(p(4)), false);
    // Rear: y right, z down; positive roll lowers the right side (clockwise).
    drawView(third, third, h, 'rear (y–z)', ly, lz, p(1), p(2), p(3), REAR, 'roll ' + deg(p(3)), false);
    // Top: y right, x up; positive yaw turns the nose right (clockwise).
    drawView(2 * third, third, h, 'top (x–y)', ly, lx, p(1), p(0), p(5), TOP, 'yaw ' + deg(p(5)), true);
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
    const r = await api('POST', path);
    if (r.ok) showMessage(what + ' requested', 'ok');
    else showMessage(what + ' refused: ' + errorText(r), 'error');
  }

  // ---------------------------------------------------------------- configuration

  let configRows = [];   // {param, inputs, row}

  function setConfigMessage(text, kind) {
    const el = $('config-message');
    el.textContent = text;
    el.className = 'inline-message ' + (kind ? 'message-' + kind : '');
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

  function makeInput(p, v, i) {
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

  function onConfigEdit() {
    let dirty = false;
    for (const r of configRows) {
      const changed = rowChanged(r);
      r.row.classList.toggle('changed', changed);
      r.row.classList.remove('rejected');
      if (changed) dirty = true;
    }
    $('save-config').disabled = !dirty;
    $('reset-config').disabled = !dirty;
    if (dirty) setConfigMessage('unsaved changes', 'warn');
    else setConfigMessage('', '');
  }

  function renderConfig() {
    const cfg = state.config;
    const tbody = $('config-table').tBodies[0];
    tbody.innerHTML = '';
    configRows = [];
    if (!cfg) return;
    const alg = state.active || cfg.algorithm;
    state.configAlgorithm = alg;
    $('config-table').dataset.algorithm = alg;
    $('config-title').textContent = alg ? 'parameters of ' + alg : '';
    const params = (cfg.parameters && cfg.parameters[alg]) || [];
    if (!params.length) {
      const tr = document.createElement('tr');
      tr.className = 'empty';
      tr.innerHTML = '<td colspan="6">' + escapeHtml(alg || '?') + ' has no parameters</td>';
      tbody.appendChild(tr);
    }
    for (const p of params) {
      const tr = document.createElement('tr');
      tr.dataset.param = p.name;
      const nameTd = document.createElement('td');
      nameTd.className = 'pname';
      nameTd.textContent = p.name;
      const valueTd = document.createElement('td');
      valueTd.className = 'pvalue';
      const values = Array.isArray(p.value) ? p.value : [p.value];
      const inputs = values.map((v, i) => makeInput(p, v, i));
      for (const inp of inputs) valueTd.appendChild(inp);
      const unitTd = document.createElement('td');
      unitTd.textContent = p.unit && p.unit !== '-' ? p.unit : '';
      const boundsTd = document.createElement('td');
      boundsTd.className = 'pbounds';
      boundsTd.textContent = boundsText(p);
      const defTd = document.createElement('td');
      defTd.className = 'pdefault';
      defTd.textContent = valueText(p.default);
      const descTd = document.createElement('td');
      descTd.className = 'pdesc';
      descTd.textContent = p.description || '';
      tr.append(nameTd, valueTd, unitTd, boundsTd, defTd, descTd);
      if (p.default !== undefined && valueText(p.default) !== valueText(p.value)) tr.classList.add('non-default');
      tbody.appendChild(tr);
      configRows.push({ param: p, inputs: inputs, row: tr });
    }
    $('save-config').disabled = true;
    $('reset-config').disabled = true;
    renderLimits();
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

  async function loadConfig() {
    const r = await api('GET', '/api/config');
    if (!r.ok || !r.body) {
      setConfigMessage('Could not read the configuration: ' + errorText(r), 'error');
      return false;
    }
    state.config = r.body;
    if (!state.active && r.body.algorithm) state.active = r.body.algorithm;
    renderConfig();
    return true;
  }

  async function saveConfig() {
    const changes = {};
    const changedRows = [];
    for (const r of configRows) {
      if (!rowChanged(r)) continue;
      const v = rowValue(r);
      const bad = (Array.isArray(v) ? v : [v]).some((x) => typeof x === 'number' && !isFinite(x));
      if (bad) {
        r.row.classList.add('rejected');
        setConfigMessage(r.param.name + ': not a number', 'error');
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
      setConfigMessage('Saved ' + Object.keys(changes).join(', ') + ' (' + alg + ')', 'ok');
      showMessage('Configuration saved', 'ok');
    } else {
      const field = (r.body && r.body.field) || '';
      for (const row of changedRows) {
        if (field && (field === row.param.name || field.split('.').pop().split('[')[0] === row.param.name)) {
          row.row.classList.add('rejected');
        }
      }
      setConfigMessage('Not saved: ' + errorText(r), 'error');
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
      tbody.innerHTML = '<tr class="empty"><td colspan="11">no sessions yet</td></tr>';
      return;
    }
    let h = '';
    for (const s of list) {
      const id = String(s.id);
      const m = s.metrics || {};
      const href = '/api/sessions/' + encodeURIComponent(id) + '/samples.csv';
      h += '<tr data-session="' + escapeHtml(id) + '"><td class="sid">' + escapeHtml(id) + '</td><td>' +
        escapeHtml(fmtStart(s.start)) + '</td><td>' + fmtDuration(s.duration_s) +
        (s.recording || s.open ? ' <span class="recording">● recording</span>' : '') +
        (s.truncated ? ' <span class="truncated" title="the CSV reached its size limit">CSV truncated</span>' : '') + '</td><td>' +
        escapeHtml((s.algorithms || []).join(', ')) + '</td><td>' + (typeof s.samples === 'number' ? s.samples : '—') +
        '</td><td class="felt-score">' + (typeof m.felt_score === 'number' ? m.felt_score.toFixed(3) : '—') +
        '</td><td>' + metric(m, 'f_x', 'rmse', 3) + '</td><td>' + metric(m, 'f_y', 'rmse', 3) + '</td><td>' +
        metric(m, 'f_x', 'correlation', 2) + '</td><td>' + metric(m, 'f_y', 'correlation', 2) +
        '</td><td><a href="' + href + '" download>CSV</a>' +
        (s.mcap && !(s.recording || s.open)
          ? ' <a class="mcap" href="/api/sessions/' + encodeURIComponent(id) + '/session.mcap" download ' +
            'title="the session as MCAP, for Foxglove">MCAP</a>' : '') + '</td></tr>';
    }
    tbody.innerHTML = h;
  }

  // ---------------------------------------------------------------- start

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
    $('engage').addEventListener('click', () => request('/api/engage', 'Engage'));
    $('park').addEventListener('click', () => request('/api/park', 'Park'));
    $('save-config').addEventListener('click', saveConfig);
    $('reset-config').addEventListener('click', () => { renderConfig(); setConfigMessage('', ''); });
    connect();
    loadConfig().then(() => loadAlgorithms()).then(loadStatus);
    refreshSessions();
    setInterval(refreshSessions, SESSIONS_REFRESH_MS);
  }

  if (document.readyState === 'loading') document.addEventListener('DOMContentLoaded', start);
  else start();
})();
