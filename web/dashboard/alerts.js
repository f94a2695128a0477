// Alert rules: a threshold on any signal (signals.js paths, in the units the page shows them:
// deg/s, %, µs…), e.g. loop jitter, input age, headroom or the false-cue rate. Rules come from the
// configuration file (dashboard.alerts, served by GET /api/config) and from the page (kept in the
// layout). Every page evaluates them on the same frames of the stream: a rule that holds for for_s
// raises an event (and its end another), shows in the header and a banner, and colours the signal
// on the charts that show it (its threshold line, the time it held shaded).
import { $, state } from './state.js';
import { fixed, setText } from './format.js';
import { logEvent } from './events.js';
import { catalogue } from './signals.js';

let mine = [];                 // the page's rules
const status = new Map();      // rule key -> {since, active}

function key(r) { return [r.signal, r.above, r.below, r.for_s, r.name].join('|'); }
export function normalise(r) {
  if (!r || typeof r.signal !== 'string' || !r.signal) throw new Error('an alert needs a signal');
  const above = typeof r.above === 'number' && isFinite(r.above), below = typeof r.below === 'number' && isFinite(r.below);
  if (above === below) throw new Error('an alert on ' + r.signal + ' needs exactly one of above and below');
  const out = { signal: r.signal, for_s: typeof r.for_s === 'number' && r.for_s > 0 ? r.for_s : 0 };
  if (above) out.above = r.above; else out.below = r.below;
  out.name = typeof r.name === 'string' && r.name ? r.name : r.signal + (above ? ' > ' + r.above : ' < ' + r.below);
  return out;
}
// Normalised once per configuration (they are read at every frame).
let fileRules = { config: undefined, list: [] };
export function serverRules() {
  if (fileRules.config !== state.config) {
    const list = (state.config && Array.isArray(state.config.alerts)) ? state.config.alerts : [];
    const out = [];
    for (const r of list) { try { out.push(Object.assign(normalise(r), { from: 'file' })); } catch (e) { /* the server validated them */ } }
    fileRules = { config: state.config, list: out };
  }
  return fileRules.list.slice();
}
export function pageRules() { return mine.map((r) => ({ name: r.name, signal: r.signal, above: r.above, below: r.below, for_s: r.for_s })); }
export function setPageRules(list) {
  mine = list.map(normalise).map((r) => Object.assign(r, { from: 'page' }));
  renderRules();
}
export function rules() { return serverRules().concat(mine); }
export function holds(r, v) { return typeof v === 'number' && (r.above !== undefined ? v > r.above : v < r.below); }

// Once per frame of the live history `h` (the newest row).
export function evaluateAlerts(h) {
  const n = h.buf.t.length;
  if (!n) return;
  const t = h.buf.t[n - 1];
  const active = [];
  for (const r of rules()) {
    const col = h.signals.cols.get(r.signal);
    const v = col ? col[n - 1] : null;
    const k = key(r);
    const s = status.get(k) || { since: null, active: false };
    if (holds(r, v)) {
      if (s.since === null) s.since = t;
      if (!s.active && t - s.since >= r.for_s) {
        s.active = true;
        const sig = catalogue.get(r.signal);
        logEvent('alert', r.name + ': ' + (sig ? sig.label : r.signal) + ' = ' + fixed(v, 3) + (sig && sig.unit ? ' ' + sig.unit : '') +
          (r.above !== undefined ? ' above ' + r.above : ' below ' + r.below) + (r.for_s ? ' for ' + r.for_s + ' s' : ''), t);
      }
    } else {
      if (s.active) logEvent('alert', r.name + ': back within its limit', t);
      s.since = null;
      s.active = false;
    }
    status.set(k, s);
    if (s.active) active.push(r.name);
  }
  state.alerts = active;
  // Written only when changed: a write to the page at every frame would make the browser run its
  // style, layout and paint at the stream's rate, between the page's own redraws (main.js).
  const badge = $('alert-badge');
  if (badge.hidden !== !active.length) badge.hidden = !active.length;
  setText(badge, 'ALERT ' + active.length);
  if (badge.title !== active.join('\n')) badge.title = active.join('\n');
}

// The rules on `path` (for the charts that draw `path`).
export function rulesOn(path) { return rules().filter((r) => r.signal === path); }

export function renderRules() {
  const list = $('alert-rules');
  if (!list) return;
  list.textContent = '';
  for (const r of rules()) {
    const li = document.createElement('li');
    li.dataset.signal = r.signal;
    li.textContent = r.name + ' — ' + r.signal + (r.above !== undefined ? ' > ' + r.above : ' < ' + r.below) +
      (r.for_s ? ' for ' + r.for_s + ' s' : '') + (r.from === 'file' ? ' (configuration file)' : '');
    if (r.from === 'page') {
      const b = document.createElement('button');
      b.type = 'button';
      b.textContent = 'Remove';
      b.setAttribute('aria-label', 'Remove the alert ' + r.name);
      b.addEventListener('click', () => { mine = mine.filter((x) => x !== r); renderRules(); window.dispatchEvent(new Event('otolith-layout')); });
      li.append(' ', b);
    }
    list.appendChild(li);
  }
  if (!list.children.length) {
    const li = document.createElement('li');
    li.className = 'empty';
    li.textContent = 'no alert rules';
    list.appendChild(li);
  }
}

export function startAlerts() {
  $('alert-signal').addEventListener('focus', () => {
    const dl = $('alert-signals');
    if (dl.children.length === catalogue.size) return;
    dl.textContent = '';
    for (const s of catalogue.values()) {
      const o = document.createElement('option');
      o.value = s.path;
      o.label = s.label + (s.unit ? ' [' + s.unit + ']' : '');
      dl.appendChild(o);
    }
  });
  $('add-alert').addEventListener('click', () => {
    const signal = $('alert-signal').value.trim();
    const value = Number($('alert-value').value);
    const forS = Number($('alert-for').value || 0);
    try {
      const r = normalise({ signal: signal, [$('alert-op').value]: $('alert-value').value.trim() === '' ? NaN : value, for_s: forS,
        name: $('alert-name').value.trim() });
      mine.push(Object.assign(r, { from: 'page' }));
      renderRules();
      $('alert-message').textContent = 'Alert added: ' + r.name;
      window.dispatchEvent(new Event('otolith-layout'));
    } catch (e) {
      $('alert-message').textContent = 'Not added: ' + e.message;
    }
  });
  renderRules();
}
