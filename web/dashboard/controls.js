// The header and what the operator does from it: the mode, the input's health and the loop's
// timing, engage and park, the algorithm (switched bumplessly), the pose in numbers; the keyboard.
import { $, DOFS, MODES, RAD2DEG, TAKEOVER_SHOWN_S, WINDOWS_S, state } from './state.js';
import { api, errorText, showMessage } from './api.js';
import { at, clock, fixed, fmt, fmtUs, num, setText } from './format.js';
import { inputTimeout } from './events.js';
import { setPaused, setWindow } from './charts.js';
import { configDirty, renderConfig, setConfigMessage } from './config.js';
import { refreshSessions } from './sessions.js';

const LIMITER_HOLD_MS = 1000;    // the limiter banner stays this long after the limiter last acted

// Every frame, rendered or not (the page draws at most RENDER_INTERVAL_MS apart, main.js): the
// limiter's banner holds for LIMITER_HOLD_MS after any frame in which it acted.
export function noteFrame(f) {
  if (f.limiter_active) state.limiterUntil = performance.now() + LIMITER_HOLD_MS;
}

export function renderHeader(f) {
  const mode = MODES.indexOf(f.mode) >= 0 ? f.mode : 'unknown';
  const modeEl = $('mode');
  const live = state.conn === 'live';
  // Only a live stream may claim a mode: otherwise the last known one is given as such.
  setText(modeEl, live ? (f.mode || '—') : 'UNKNOWN');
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
  setText(ageEl, age === null ? '—' : age < 0 ? 'none' :
    (age < 1 ? (age * 1000).toFixed(0) + ' ms' : age.toFixed(1) + ' s'));
  ageEl.className = age !== null && (age < 0 || age > inputTimeout()) ? 'warn' : '';
  setText($('input-rate'), num(input.rate_hz) === null ? '' : '@ ' + input.rate_hz.toFixed(0) + ' Hz');
  setText($('input-rejected'), input.rejected ? ' · ' + input.rejected + ' rejected' : '');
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
    setText(predEl, pred.source + (share !== null && share !== undefined && share < 0.995 ? ' ' + Math.round(share * 100) + '%' : ''));
    predEl.title = 'preview ' + (pred.preview || 'none') + ', weight ' + fmt(w.preview, 2) + '; route confidence ' +
      fmt(pred.route_confidence, 2) + ' (' + (pred.route_laps || 0) + ' laps); pedals ' + fmt(w.pedals, 2) +
      (pred.driver_input ? ' (DriverInput fresh)' : ' (no DriverInput)');
  } else {
    setText(predEl, '—');
    predEl.title = 'the active algorithm does not predict the car';
  }
  const taken = $('takeover-badge'), lt = input.last_takeover;
  taken.hidden = !(lt && num(lt.age_s) !== null && lt.age_s < TAKEOVER_SHOWN_S);
  if (!taken.hidden)
    taken.title = 'Following ' + lt.to + ' for ' + lt.age_s.toFixed(0) + ' s (was ' + lt.from + '; ' +
      (lt.by === 'operator' ? 'chosen by an operator' : 'by the takeover policy ' + (input.takeover_policy || '?')) + ')';
  const timing = f.timing || {};
  setText($('jitter'), fmtUs(timing.period_jitter_p99_us));
  setText($('step'), fmtUs(timing.step_p99_us));
  setText($('server-time'), fmt(f.t, 1) + ' s');

  $('limiter-badge').hidden = !f.limiter_active;
  $('blending-badge').hidden = !(f.switching || f.blending);
  const lim = $('limiter');
  setText(lim, f.limiter_active ? 'limiter ACTIVE' : 'limiter off');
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
  setText($('pose-text'), parts.join('  '));
}

// The buttons and selector as the link and the mode allow (called by the stream's state check).
export function renderControls(live) {
  const mode = state.last && state.last.mode;
  $('engage').disabled = !live || mode === 'ACTIVE' || mode === 'ENGAGING';
  $('engage').title = !live ? 'Not connected: the server cannot be asked' : mode === 'ACTIVE' || mode === 'ENGAGING' ? 'Already ' + mode : 'Leave the neutral pose and fade the vehicle\u2019s motion in';
  // In FAULT the engine already returns to neutral and holds there (a park request changes nothing).
  $('park').disabled = !live || mode === 'PARKED' || mode === 'PARKING' || mode === 'FAULT';
  $('park').title = !live ? 'Not connected: the server cannot be asked' : mode === 'PARKED' || mode === 'PARKING' ? 'Already ' + mode :
    mode === 'FAULT' ? 'FAULT: the platform is already returning to neutral and held there; Engage to recover' : 'Return smoothly to the neutral pose';
  $('algorithm').disabled = !live || state.algorithmPending;
  $('add-marker').disabled = !live;
}

// ---------------------------------------------------------------- algorithms

export function setActiveAlgorithm(name) {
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

export async function loadAlgorithms() {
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

export function startControls() {
  $('algorithm').addEventListener('change', onAlgorithmChange);
  $('pause').addEventListener('click', () => setPaused(!state.paused));
  $('window').addEventListener('change', () => setWindow(Number($('window').value)));
  document.addEventListener('keydown', onKey, true);
  document.addEventListener('keyup', onKeyUp, true);
  $('engage').addEventListener('click', () => request('/api/engage', 'Engage'));
  $('park').addEventListener('click', () => request('/api/park', 'Park'));
}
