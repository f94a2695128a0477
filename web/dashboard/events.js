// The event log: what the page saw happen (mode changes and why, switches, input, the link,
// configuration changes, markers), newest first, and marked on the charts (charts.js).
import { $, state, emit } from './state.js';
import { clock, escapeHtml, num } from './format.js';

export const EVENT_COLORS = { mode: '#2563eb', fault: '#d64545', switch: '#7c3aed', config: '#0f766e',
  input: '#c77700', limiter: '#c77700', link: '#616e7c', server: '#616e7c', publisher: '#c77700', action: '#334e68', marker: '#b5179e', alert: '#b42318' };

export function logEvent(kind, text, t) {
  const ev = { t: typeof t === 'number' ? t : state.tmax, wall: Date.now(), kind: kind, text: text };
  state.events.push(ev);
  if (state.events.length > 500) state.events.shift();
  renderEvents();
  emit('events', ev);
  return ev;
}

export function renderEvents() {
  const list = $('events');
  if (!list) return;
  const rows = state.events.slice(-200).reverse().map((e) =>
    '<li class="ev ev-' + e.kind + '" data-kind="' + e.kind + '"><span class="ev-time">' + escapeHtml(clock(e.wall)) +
    (typeof e.t === 'number' ? ' · t ' + e.t.toFixed(1) + ' s' : '') + '</span> <span class="ev-kind">' + e.kind +
    '</span> ' + escapeHtml(e.text) + '</li>');
  list.innerHTML = rows.length ? rows.join('') : '<li class="empty">nothing yet</li>';
}

export function inputTimeout() {
  const l = state.config && state.config.loop;
  return l && num(l.input_timeout_s) !== null ? l.input_timeout_s : 0.1;
}

// Events a frame reveals against the previous one (mode changes and why, switches, input).
// prevAt: performance.now() when prev arrived.
const NEXT = { PARKED: ['ENGAGING', 'FAULT'], ENGAGING: ['ACTIVE', 'PARKING', 'FAULT'], ACTIVE: ['PARKING', 'FAULT'],
  PARKING: ['PARKED', 'ENGAGING', 'FAULT'], FAULT: ['ENGAGING'] };
export function frameEvents(f, prev, prevAt) {
  if (!prev) return;
  if (f.mode !== prev.mode) {
    let why = '';
    const gap = typeof prevAt === 'number' ? (performance.now() - prevAt) / 1000 : 0;
    if (f.mode === 'FAULT') why = f.fault ? ': ' + f.fault : '';
    else if (NEXT[prev.mode] && NEXT[prev.mode].indexOf(f.mode) < 0) why = ' (the states in between were not seen by this page: ' +
      (gap >= 0.5 ? 'no frame for ' + gap.toFixed(1) + ' s' : 'frames missed') + ')';
    else if (f.stopping === true && f.mode === 'PARKING') why = ' (server stopping: it parks before it exits)';
    else if (f.mode === 'ACTIVE' && prev.mode === 'ENGAGING') why = ' (engage fade complete)';
    else if (f.mode === 'PARKED' && prev.mode === 'PARKING') why = ' (neutral reached' + (f.stopping === true ? '; the server exits now' : '') + ')';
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
