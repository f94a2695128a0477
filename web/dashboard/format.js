// Number and text formatting shared by the page's modules.

// toFixed without the "-0.0" of a value that rounds to zero.
export function fixed(v, digits) {
  const s = v.toFixed(digits);
  return /^-0(\.0*)?$/.test(s) ? s.slice(1) : s;
}
export function fmt(v, digits) {
  return typeof v === 'number' && isFinite(v) ? fixed(v, digits) : '—';
}
export function fmtUs(us) {
  if (typeof us !== 'number' || !isFinite(us)) return '—';
  return us >= 1000 ? (us / 1000).toFixed(2) + ' ms' : us.toFixed(0) + ' µs';
}
export function fmtAgo(ms) {
  const s = ms / 1000;
  return s < 60 ? s.toFixed(0) + ' s' : Math.floor(s / 60) + ' min ' + (s % 60).toFixed(0) + ' s';
}
export function clock(ms) { return new Date(ms).toLocaleTimeString(); }
export function isAngle(dof) { return dof === 'roll' || dof === 'pitch' || dof === 'yaw'; }
export function escapeHtml(s) {
  return String(s).replace(/[&<>"']/g, (c) =>
    ({ '&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;', "'": '&#39;' })[c]);
}
export function num(v) { return typeof v === 'number' && isFinite(v) ? v : null; }
export function at(a, i) { return Array.isArray(a) ? num(a[i]) : null; }
// Sets an element's text only when it changed: assigning textContent replaces the text node even
// when the text is the same, and costs the page a style, layout and text-shaping pass.
export function setText(el, text) {
  if (el.textContent !== text) el.textContent = text;
}
