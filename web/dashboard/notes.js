// The operator's markers and notes (docs/guide/dashboard.md#markers-and-notes): a marker with a
// short note during a live session (POST /api/markers: on every live chart and in the event log of
// every page, kept with the session) and notes on a recorded session (POST /api/sessions/{id}/notes),
// shown when it is opened. Note texts are user text: they reach the page only through textContent
// and canvas text.
import { $, state, on } from './state.js';
import { api, errorText, showMessage } from './api.js';
import { fixed } from './format.js';
import { logEvent } from './events.js';
import { sessionCharts } from './sessions.js';

let revision = null;
const logged = new Set();   // markers already in the event log (session, utc, t, text)

function inline(id, text, kind) {
  const el = $(id);
  el.textContent = text;
  el.className = 'inline-message ' + (kind ? 'message-' + kind : '');
}

// The recording session's own events (the server's: mode changes with their reason, switches),
// shared by every page: one this page saw itself in the frames (the same change within 0.3 s) is
// not logged twice.
function seenHere(e) {
  const m = /^(?:mode )?(\w+ → \w+)/.exec(e.text.replace(/^algorithm /, ''));
  if (!m || typeof e.t_s !== 'number') return false;
  return state.events.some((x) => typeof x.t === 'number' && Math.abs(x.t - e.t_s) < 0.3 && x.text.indexOf(m[1]) >= 0);
}
async function fetchMarkers() {
  const r = await api('GET', '/api/markers');
  if (!r.ok || !r.body) return;
  for (const m of r.body.markers || []) {
    const key = [r.body.session, m.utc, m.t_s, m.text].join('\u0000');
    if (logged.has(key)) continue;
    logged.add(key);
    logEvent('marker', m.text, typeof m.t_s === 'number' ? m.t_s : undefined);
  }
  for (const e of r.body.events || []) {
    const key = ['event', r.body.session, e.t_s, e.text].join('\u0000');
    if (logged.has(key)) continue;
    logged.add(key);
    if (seenHere(e)) continue;
    const kind = /→ FAULT/.test(e.text) ? 'fault' : /^algorithm /.test(e.text) ? 'switch' : 'mode';
    logEvent(kind, e.text + ' (the server\u2019s, session ' + r.body.session + ')', typeof e.t_s === 'number' ? e.t_s : undefined);
  }
}

async function addMarker() {
  const input = $('marker-text');
  const text = input.value.trim();
  if (!text) { showMessage('Type a short note for the marker first', 'warn'); input.focus(); return; }
  const r = await api('POST', '/api/markers', { text: text });
  if (!r.ok) {
    const hint = r.status === 409 && !r.body.field ? ' — markers belong to a recording session (Engage first), ' +
      'or add a note to a recorded session under Sessions' : '';
    showMessage('Marker not added: ' + errorText(r) + hint, 'error');
    return;
  }
  input.value = '';
  showMessage('Marker added to session ' + r.body.session, 'ok');
  await fetchMarkers();
}

function renderSessionNotes(notes) {
  const list = $('session-notes');
  list.textContent = '';
  if (!notes.length) {
    const li = document.createElement('li');
    li.className = 'empty';
    li.textContent = 'no notes yet';
    list.appendChild(li);
  }
  for (const n of notes) {
    const li = document.createElement('li');
    li.className = 'ev ev-marker session-note';
    const time = document.createElement('span');
    time.className = 'ev-time';
    time.textContent = (typeof n.t_s === 'number' ? 't ' + fixed(n.t_s, 1) + ' s' : 'session') + ' · ' +
      (n.utc ? new Date(n.utc).toLocaleString() : '');
    const text = document.createElement('span');
    text.className = 'note-text';
    text.textContent = n.text;
    li.append(time, ' ', text);
    list.appendChild(li);
  }
}

async function loadSessionNotes(id) {
  const r = await api('GET', '/api/sessions/' + encodeURIComponent(id));
  const notes = r.ok && r.body && Array.isArray(r.body.notes) ? r.body.notes : [];
  if (!state.session || state.session.id !== id) return;
  state.sessionNotes = notes;
  state.sessionEvents = r.ok && r.body && Array.isArray(r.body.events) ? r.body.events : [];
  renderSessionNotes(notes);
  renderSessionEvents(state.sessionEvents);
  for (const u of sessionCharts) u.redraw(false);
}

function renderSessionEvents(events) {
  const list = $('session-events');
  list.textContent = '';
  for (const e of events) {
    const li = document.createElement('li');
    li.className = 'ev ' + (/→ FAULT/.test(e.text) ? 'ev-fault' : /^algorithm /.test(e.text) ? 'ev-switch' : 'ev-mode');
    const time = document.createElement('span');
    time.className = 'ev-time';
    time.textContent = typeof e.t_s === 'number' ? 't ' + fixed(e.t_s, 1) + ' s' : '';
    li.append(time, ' ', e.text);
    list.appendChild(li);
  }
  if (!events.length) {
    const li = document.createElement('li');
    li.className = 'empty';
    li.textContent = 'none recorded';
    list.appendChild(li);
  }
}

async function addSessionNote() {
  const id = state.session && state.session.id;
  if (!id) return;
  const text = $('session-note-text').value.trim();
  if (!text) { inline('session-note-message', 'Type the note first', 'warn'); return; }
  const tText = $('session-note-t').value.trim();
  const body = { text: text };
  if (tText !== '') body.t_s = Number(tText);
  const r = await api('POST', '/api/sessions/' + encodeURIComponent(id) + '/notes', body);
  if (!r.ok) { inline('session-note-message', 'Not added: ' + errorText(r), 'error'); return; }
  $('session-note-text').value = '';
  $('session-note-t').value = '';
  inline('session-note-message', 'Note saved with the session', 'ok');
  await loadSessionNotes(id);
}

export function startNotes() {
  on('frame', (f) => {
    if (typeof f.notes_revision !== 'number' || f.notes_revision === revision) return;
    revision = f.notes_revision;
    fetchMarkers();
    if (state.session && !$('session-view').hidden) loadSessionNotes(state.session.id);
  });
  on('session-opened', (id) => {
    renderSessionNotes([]);
    inline('session-note-message', '', '');
    loadSessionNotes(id);
  });
  $('add-marker').addEventListener('click', addMarker);
  $('marker-text').addEventListener('keydown', (e) => { if (e.key === 'Enter') { e.preventDefault(); addMarker(); } });
  $('add-session-note').addEventListener('click', addSessionNote);
}
