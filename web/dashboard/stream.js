// The live stream (one frame every 40 ms over /ws) and what the page can honestly claim about its
// link to the server, decided every 200 ms: live, stale (socket open, no frames), closed (no
// socket, retrying). Anything but live greys the last values, disables actions and says so in a
// banner; so do a FAULT, stale vehicle input and the limiter acting.
import { $, TAKEOVER_SHOWN_S, state, emit } from './state.js';
import { clock, escapeHtml, fmt, fmtAgo, num } from './format.js';
import { inputTimeout, logEvent } from './events.js';

const STALE_AFTER_MS = 1500;     // no frame for this long: the stream is shown as stale
const RECONNECT_MIN_MS = 500;
const RECONNECT_MAX_MS = 8000;

let socket = null;
let reconnectDelay = RECONNECT_MIN_MS;
let reconnectTimer = 0;
let hooks = { onFrame: () => {}, onReconnect: () => {}, onState: () => {} };

function banners() {
  const out = [];
  const f = state.last;
  const now = performance.now();
  if (state.conn === 'closed') {
    const wait = Math.max(0, state.reconnectAt - now);
    out.push({ kind: 'disconnected', level: 'bad', text: (state.serverStopped ? 'SERVER STOPPED (it said so; its last mode: ' + (f && f.mode || '?') + ')' : 'DISCONNECTED from the server') +
      (state.lastFrameWall ? ' — the values shown are from ' + clock(state.lastFrameWall) + ' (' + fmtAgo(Date.now() - state.lastFrameWall) + ' ago), not live' : '') +
      '. Actions are disabled. ' + (wait > 0 ? 'Retrying in ' + (wait / 1000).toFixed(1) + ' s.' : 'Connecting…') });
  } else if (state.conn === 'stale') {
    const silent = now - Math.max(state.lastFrameAt, state.openedAt);
    out.push({ kind: 'stale', level: 'bad', text: 'NO DATA from the server for ' + fmtAgo(silent) +
      ' (connected, but the stream stopped: the server may be frozen). The values shown are the last received, not live. Actions are disabled.' });
  }
  if (f && state.conn === 'live') {
    if (f.stopping === true) out.push({ kind: 'stopping', level: 'bad', text: 'SERVER STOPPING: the server was asked to exit (SIGTERM) and is parking the platform first — ' + (f.mode || '?') + '. The cues no longer follow the car.' });
    if (f.mode === 'FAULT') out.push({ kind: 'fault', level: 'bad', text: 'FAULT: ' + (f.fault || 'unknown reason') + ' — the platform is held; Engage to recover once the cause is gone.' });
    const age = f.input ? num(f.input.age_s) : null;
    if (age !== null && (age < 0 || age > inputTimeout()) && f.stopping !== true) {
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

function setConnection(kind, text) {
  const el = $('connection');
  el.className = 'conn conn-' + kind;
  if (el.textContent !== text) el.textContent = text;
}

let bannerKey = '';
export function renderState() {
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
  if (document.body.dataset.conn !== state.conn) document.body.dataset.conn = state.conn;
  hooks.onState(live);
  const list = banners();
  const key = list.map((b) => b.kind + b.text).join('|');
  if (key !== bannerKey) {
    bannerKey = key;
    const el = $('banner');
    el.innerHTML = list.map((b) => '<div class="banner-item banner-' + b.level + '" data-kind="' + b.kind + '">' + escapeHtml(b.text) + '</div>').join('');
    el.hidden = !list.length;
  }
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
    state.serverStopped = false;
    const wasLost = state.everLive && state.lostAt;
    state.conn = 'connecting';
    if (wasLost) {
      // Whatever the page knew may be out of date (a restart resets run-time edits): fetch it again.
      logEvent('link', 'reconnected after ' + fmtAgo(Date.now() - state.lostAt) + ': configuration, algorithms and sessions reloaded');
      hooks.onReconnect();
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
  ws.onclose = (ev) => {
    if (socket !== ws) return;
    socket = null;
    if (state.conn !== 'closed') {
      if (!state.lostAt) state.lostAt = Date.now();
      // 1001 (going away): the server stopped on purpose, after sending its final state.
      state.serverStopped = ev.code === 1001;
      if (state.serverStopped) logEvent('server', 'the server stopped (its final state: ' + ((state.last && state.last.mode) || '?') + ')');
      else if (state.everLive) logEvent('link', 'connection to the server lost');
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

// A frame from the stream (or GET /api/status before the first one).
export function onFrame(f) {
  if (!f || typeof f !== 'object') return;
  state.frames++;
  const prev = state.last;
  const prevAt = state.lastFrameAt;
  state.last = f;
  state.lastFrameAt = performance.now();
  state.lastFrameWall = Date.now();
  if (socket && socket.readyState === WebSocket.OPEN && state.conn !== 'live') {
    if (state.conn === 'stale') {
      logEvent('link', 'frames flow again after ' + fmtAgo(Date.now() - state.lostAt) + ' without any (the server was frozen or the link stalled)');
      state.lostAt = 0;
    }
    state.conn = 'live';
    state.everLive = true;
    renderState();
  }
  hooks.onFrame(f, prev, prevAt);
  emit('frame', f);
}

// Opens the stream. onFrame(f, previous) for every frame, onReconnect() after the link was lost,
// onState(live) at every state check.
export function startStream(h) {
  hooks = Object.assign(hooks, h);
  setInterval(renderState, 200);
  connect();
}
