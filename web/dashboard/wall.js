// The wall/operator view (?view=wall, key W, the header's "Wall view" button): what a rig operator
// reads from 3 m — the mode, the algorithm, the safety headroom (the smallest remaining fraction of
// any position limit or leg stroke) and the vehicle input's health — in type of at least 15 arcmin
// at 3 m (56 px and more at 96 px per inch), with the page's banners. Honest like the header: a
// mode is claimed only while the stream is live.
import { $, DOFS, MODES, state } from './state.js';
import { at, fixed, num } from './format.js';
import { inputTimeout } from './events.js';

export function wallActive() { return document.body.classList.contains('wall-view'); }

export function setWall(on) {
  document.body.classList.toggle('wall-view', on);
  $('wall').hidden = !on;
  $('wall-toggle').textContent = on ? 'Full page' : 'Wall view';
  $('wall-toggle').setAttribute('aria-pressed', on ? 'true' : 'false');
  const url = new URL(location.href);
  if (on) url.searchParams.set('view', 'wall'); else url.searchParams.delete('view');
  history.replaceState(null, '', url);
  if (on && state.last) renderWall(state.last);
  window.dispatchEvent(new Event('resize'));
}

// The smallest headroom of the frame: {fraction, what} over the six position limits (signed, as
// the position-usage table) and the six legs' strokes.
export function headroom(f) {
  let best = null;
  const pose = (f.command && f.command.pose) || [];
  for (let i = 0; i < 6; i++) {
    const l = state.config && state.config.limits && state.config.limits[DOFS[i]];
    const q = at(pose, i);
    if (!l || q === null) continue;
    const used = q >= 0 ? q / l.max : q / l.min;
    const h = 1 - Math.abs(used);
    if (!best || h < best.fraction) best = { fraction: h, what: DOFS[i] };
  }
  const legs = f.legs && f.legs.usage && f.legs.usage.length;
  if (Array.isArray(legs)) legs.forEach((u, i) => {
    if (num(u) !== null && (!best || 1 - u < best.fraction)) best = { fraction: 1 - u, what: 'leg ' + (i + 1) };
  });
  return best;
}

function setText(id, text, level) {
  const el = $(id);
  if (el.textContent !== text) el.textContent = text;
  el.dataset.level = level || '';
}

export function renderWall(f) {
  if (!wallActive()) return;
  const live = state.conn === 'live';
  const mode = live && MODES.indexOf(f.mode) >= 0 ? f.mode : 'UNKNOWN';
  const m = $('wall-mode');
  if (m.textContent !== mode) m.textContent = mode;
  m.className = 'wall-mode mode mode-' + mode.toLowerCase();
  setText('wall-algorithm', f.algorithm || '—');
  const h = headroom(f);
  setText('wall-headroom', h ? fixed(Math.max(0, h.fraction) * 100, 0) + ' % ' + h.what : '—',
    !h ? '' : h.fraction < 0.1 ? 'bad' : h.fraction < 0.25 ? 'warn' : 'ok');
  const age = f.input ? num(f.input.age_s) : null;
  const stale = age === null || age < 0 || age > inputTimeout();
  setText('wall-input', age === null ? '—' : age < 0 ? 'NO INPUT' : stale ? 'STALE ' + fixed(age, 1) + ' s' :
    (age * 1000).toFixed(0) + ' ms' + (num(f.input.rate_hz) !== null ? ' · ' + f.input.rate_hz.toFixed(0) + ' Hz' : ''), stale ? 'bad' : 'ok');
  setText('wall-link', live ? (f.limiter_active ? 'LIMITER' : 'live') : state.conn.toUpperCase(),
    !live ? 'bad' : f.limiter_active ? 'warn' : 'ok');
}

export function startWall() {
  $('wall-toggle').addEventListener('click', () => setWall(!wallActive()));
  document.addEventListener('keydown', (e) => {
    const t = e.target;
    if (t && (t.tagName === 'INPUT' || t.tagName === 'TEXTAREA' || t.tagName === 'SELECT')) return;
    if ((e.key === 'w' || e.key === 'W') && !e.ctrlKey && !e.metaKey && !e.altKey) setWall(!wallActive());
  });
  if (new URL(location.href).searchParams.get('view') === 'wall') setWall(true);
}
