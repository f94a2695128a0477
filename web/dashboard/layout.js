// Charts of any signal the stream carries (signals.js), chosen in the page, and the layout they
// make — the charts' signals, the time window and the page's alert rules (alerts.js) — kept in
// the address (?layout=…: a link shares it), in the browser's storage, and saved to or loaded from a
// JSON file.
import { $, WINDOWS_S, state } from './state.js';
import { showMessage } from './api.js';
import { catalogue, groupedSignals } from './signals.js';
import { makeCustomChart, removeChart, setWindow } from './charts.js';
import { pageRules, setPageRules } from './alerts.js';

const custom = [];   // {id, paths, card, host, c}
let nextId = 0;
const STORAGE_KEY = 'otolithLayout';

export function currentLayout() {
  return { version: 1, window_s: state.windowS, charts: custom.map((x) => ({ signals: x.paths.slice() })), alerts: pageRules() };
}
function encode(obj) {
  const bytes = new TextEncoder().encode(JSON.stringify(obj));
  let s = '';
  for (const b of bytes) s += String.fromCharCode(b);
  return btoa(s).replace(/\+/g, '-').replace(/\//g, '_').replace(/=+$/, '');
}
function decode(text) {
  const s = atob(text.replace(/-/g, '+').replace(/_/g, '/'));
  return JSON.parse(new TextDecoder().decode(Uint8Array.from(s, (c) => c.charCodeAt(0))));
}
export function layoutUrl() {
  const url = new URL(location.href);
  if (custom.length || pageRules().length || state.windowS !== 20) url.searchParams.set('layout', encode(currentLayout()));
  else url.searchParams.delete('layout');
  return url.toString();
}
// After every change: the address and the storage follow.
export function persistLayout() {
  history.replaceState(null, '', layoutUrl());
  try { window.localStorage.setItem(STORAGE_KEY, JSON.stringify(currentLayout())); } catch (e) { /* private mode */ }
  $('layout-link').value = layoutUrl();
}

// Throws with a reason when `obj` is not a layout.
export function applyLayout(obj) {
  if (!obj || typeof obj !== 'object' || obj.version !== 1 || !Array.isArray(obj.charts)) throw new Error('not an Otolith layout (version 1)');
  for (const x of custom.slice()) dropChart(x);
  for (const ch of obj.charts) {
    if (!ch || !Array.isArray(ch.signals) || !ch.signals.every((p) => typeof p === 'string')) throw new Error('a chart without a list of signals');
    addChart(ch.signals, false);
  }
  if (WINDOWS_S.indexOf(obj.window_s) >= 0) setWindow(obj.window_s);
  if (Array.isArray(obj.alerts)) setPageRules(obj.alerts);
  persistLayout();
}

function fillPicker(select) {
  if (select.dataset.known === String(catalogue.size)) return;
  select.dataset.known = String(catalogue.size);
  const keep = select.value;
  select.textContent = '';
  const first = document.createElement('option');
  first.value = '';
  first.textContent = catalogue.size ? 'a signal…' : '(waiting for the stream)';
  select.appendChild(first);
  for (const [group, list] of groupedSignals()) {
    const g = document.createElement('optgroup');
    g.label = group;
    for (const s of list) {
      const o = document.createElement('option');
      o.value = s.path;
      o.textContent = s.label + (s.unit ? ' [' + s.unit + ']' : '');
      g.appendChild(o);
    }
    select.appendChild(g);
  }
  select.value = keep;
}

function remake(x) {
  if (x.c) removeChart(x.c);
  x.c = makeCustomChart(x.host, x.paths, x.id);
  x.list.textContent = '';
  x.paths.forEach((p, i) => {
    const s = catalogue.get(p);
    const b = document.createElement('button');
    b.type = 'button';
    b.className = 'signal-chip';
    b.dataset.signal = p;
    b.textContent = (s ? s.label : p) + ' ×';
    b.title = 'Remove ' + p + ' from this chart';
    b.setAttribute('aria-label', 'Remove ' + (s ? s.label : p) + ' from this chart');
    b.addEventListener('click', () => { x.paths.splice(i, 1); remake(x); persistLayout(); });
    x.list.appendChild(b);
  });
}

export function addChart(paths, persist = true) {
  const id = nextId++;
  const card = document.createElement('div');
  card.className = 'custom-card';
  card.dataset.chart = String(id);
  const tools = document.createElement('div');
  tools.className = 'custom-tools';
  const select = document.createElement('select');
  select.className = 'signal-picker';
  select.setAttribute('aria-label', 'Signal to add to this chart');
  fillPicker(select);
  for (const ev of ['focus', 'mousedown', 'keydown']) select.addEventListener(ev, () => fillPicker(select));
  const add = document.createElement('button');
  add.type = 'button';
  add.textContent = 'Add signal';
  const drop = document.createElement('button');
  drop.type = 'button';
  drop.textContent = 'Remove chart';
  const list = document.createElement('span');
  list.className = 'signal-list';
  tools.append(select, add, list, drop);
  const host = document.createElement('div');
  card.append(tools, host);
  $('charts-custom').appendChild(card);
  const x = { id: id, paths: paths.slice(), card: card, host: host, list: list, c: null };
  custom.push(x);
  add.addEventListener('click', () => {
    if (!select.value || x.paths.indexOf(select.value) >= 0) return;
    x.paths.push(select.value);
    remake(x);
    persistLayout();
  });
  drop.addEventListener('click', () => { dropChart(x); persistLayout(); });
  remake(x);
  if (persist) persistLayout();
  return x;
}
function dropChart(x) {
  if (x.c) removeChart(x.c);
  x.card.remove();
  custom.splice(custom.indexOf(x), 1);
}

function saveFile() {
  const blob = new Blob([JSON.stringify(currentLayout(), null, 1) + '\n'], { type: 'application/json' });
  const a = document.createElement('a');
  a.href = URL.createObjectURL(blob);
  a.download = 'otolith-layout.json';
  document.body.appendChild(a);
  a.click();
  setTimeout(() => { URL.revokeObjectURL(a.href); a.remove(); }, 1000);
}
async function loadFile(input) {
  const file = input.files && input.files[0];
  if (!file) return;
  try {
    applyLayout(JSON.parse(await file.text()));
    showMessage('Layout loaded from ' + file.name, 'ok');
  } catch (e) {
    showMessage('Layout not loaded from ' + file.name + ': ' + e.message, 'error');
  }
  input.value = '';
}

export function startLayout() {
  $('add-chart').addEventListener('click', () => addChart([]));
  $('save-layout').addEventListener('click', saveFile);
  $('load-layout').addEventListener('change', (e) => loadFile(e.target));
  $('copy-layout').addEventListener('click', async () => {
    const link = $('layout-link');
    link.value = layoutUrl();
    try { await navigator.clipboard.writeText(link.value); showMessage('Link to this layout copied', 'ok'); } catch (e) { link.select(); }
  });
  $('window').addEventListener('change', persistLayout);
  window.addEventListener('otolith-layout', persistLayout);
  // The address first (a shared link), else the layout this browser used last.
  const fromUrl = new URL(location.href).searchParams.get('layout');
  let stored = null;
  try { stored = window.localStorage.getItem(STORAGE_KEY); } catch (e) { stored = null; }
  try {
    if (fromUrl) applyLayout(decode(fromUrl));
    else if (stored) applyLayout(JSON.parse(stored));
  } catch (e) {
    showMessage('The layout ' + (fromUrl ? 'in the address' : 'kept by this browser') + ' was not used: ' + e.message, 'error');
  }
  $('layout-link').value = layoutUrl();
}
