// Recorded sessions: the list (GET /api/sessions, with the server's metrics and the files), and a
// session opened in the page: its CSV split into segments where the algorithm changes, the
// segments' metrics, and charts of the six felt channels with the segment boundaries and the
// operator's markers.
import uPlot from 'uplot';
import { $, COLORS, RAD2DEG, state, emit } from './state.js';
import { api, errorText } from './api.js';
import { escapeHtml, fixed, fmt, num } from './format.js';
import { EVENT_COLORS } from './events.js';
import { thresholds } from './history.js';

const CHANNEL_NAMES = ['f_x', 'f_y', 'f_z', 'w_x', 'w_y', 'w_z'];
import { axes, chartWidth, CHART_HEIGHT, markerLabel, shadeRuns } from './charts.js';
import { startReplay } from './timeline.js';

const SESSIONS_REFRESH_MS = 4000;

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
export async function refreshSessions() {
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
  emit('sessions-listed', list);
}

export const sessionCharts = [];
export function parseCsv(text) {
  const lines = text.split('\n').filter((l) => l.length);
  const head = lines.shift().split(',');
  const col = {};
  head.forEach((h, i) => { col[h] = i; });
  const rows = lines.map((l) => l.split(','));
  return { col: col, rows: rows };
}
// The rows of a session's CSV the charts draw: t, felt[12] (vehicle f, w, then platform f, w; SI).
export function sessionRows(csv) {
  const c = csv.col, rows = csv.rows;
  const names = ['fv_x', 'fv_y', 'fv_z', 'wv_x', 'wv_y', 'wv_z', 'fp_x', 'fp_y', 'fp_z', 'wp_x', 'wp_y', 'wp_z'];
  return { t: rows.map((r) => Number(r[c.t])), felt: names.map((n) => rows.map((r) => Number(r[c[n]]))) };
}

// The server's segments of a session (GET /api/sessions/{id}: its algorithm segments with their
// metrics, as the session's own), in the page's terms: rmse per channel [6] in SI units.
export function serverSegments(info) {
  const names = ['f_x', 'f_y', 'f_z', 'w_x', 'w_y', 'w_z'];
  return ((info && info.segments) || []).map((g) => ({ algorithm: g.algorithm, t0: g.t0_s, t1: g.t1_s, rows: g.rows,
    active: g.active_rows, felt_score: num(g.felt_score), false_cue_rows: g.false_cue_rows,
    rmse: names.map((n) => (g.metrics && g.metrics[n] ? num(g.metrics[n].rmse) : null)) }));
}

// 1 for the rows of `t` inside one of the server's false-cue spans of `channel`, else 0.
export function cueRows(t, spans, channel) {
  const out = new Array(t.length).fill(0);
  const mine = spans.filter((s) => s.channel === channel);
  // The CSV's t has 3 decimals: a row is in a span when it is within 0.6 ms of it.
  const tol = 6e-4;
  let k = 0;
  for (let i = 0; i < t.length; i++) {
    while (k < mine.length && mine[k].t1_s < t[i] - tol) k++;
    if (k < mine.length && t[i] >= mine[k].t0_s - tol && t[i] <= mine[k].t1_s + tol) out[i] = 1;
  }
  return out;
}

export async function openSession(id) {
  const view = $('session-view');
  state.sessionNotes = [];
  view.hidden = false;
  $('session-title').textContent = id;
  $('session-note').textContent = 'loading…';
  let text, info;
  try {
    const [r, meta] = await Promise.all([fetch('/api/sessions/' + encodeURIComponent(id) + '/samples.csv', { cache: 'no-store' }),
      api('GET', '/api/sessions/' + encodeURIComponent(id))]);
    if (!r.ok) throw new Error('HTTP ' + r.status);
    if (!meta.ok) throw new Error(errorText(meta));
    text = await r.text();
    info = meta.body;
  } catch (e) {
    $('session-note').textContent = 'could not load: ' + e.message;
    return;
  }
  const parsed = parseCsv(text);
  const s = sessionRows(parsed);
  s.segments = serverSegments(info);
  const spans = info.false_cues || [];
  state.session = { id: id, segments: s.segments, info: info, csv: parsed };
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
  const th = thresholds();
  const thresholdStyle = { stroke: '#c77700', width: 1, dash: [2, 3], value: () => '' };
  for (let ch = 0; ch < 6; ch++) {
    const k = ch < 3 ? 1 : RAD2DEG;
    const thShown = ch < 3 ? th.f[ch] : th.w[ch - 3];
    const el = document.createElement('div');
    el.className = 'chart';
    el.dataset.channel = String(ch);
    host.appendChild(el);
    const car = s.felt[ch].map((v) => v * k), plat = s.felt[ch + 6].map((v) => v * k);
    // The false cues of the channel (the server's spans), shaded as on the live charts.
    const cue = cueRows(s.t, spans, CHANNEL_NAMES[ch]);
    const n = s.t.length;
    const u = new uPlot({
      title: labels[ch], width: chartWidth(el), height: CHART_HEIGHT,
      cursor: { sync: { key: 'session' } },
      scales: { x: { time: false } },
      axes: axes('time since server start [s]', ''),
      series: [{ label: 't [s]', value: (uu, v) => fmt(v, 2) },
        { label: 'car', stroke: COLORS.car, width: 1.5, value: (uu, v) => fmt(v, 2) },
        { label: 'platform', stroke: COLORS.platform, width: 1.5, value: (uu, v) => fmt(v, 2) },
        Object.assign({ label: 'threshold ±' + fixed(thShown, 2) }, thresholdStyle),
        Object.assign({ label: '−threshold' }, thresholdStyle)],
      hooks: { draw: [(uu) => {
        const cx = uu.ctx;
        cx.save();
        shadeRuns(uu, uu.data[0], cue);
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
    }, [s.t, car, plat, new Array(n).fill(thShown), new Array(n).fill(-thShown)], el);
    for (const e of u.root.querySelectorAll('.u-legend .u-series')) if (/^\s*−threshold/.test(e.textContent)) e.style.display = 'none';
    u.cue = cue;
    sessionCharts.push(u);
  }
  state.session.bounds = bounds;
    emit('session-opened', id);
  view.scrollIntoView({ block: 'start' });
}

export function startSessions() {
  $('sessions').addEventListener('click', (e) => {
    const b = e.target.closest('button.open-session');
    if (b) openSession(b.dataset.session);
  });
  $('session-close').addEventListener('click', () => { $('session-view').hidden = true; });
  $('replay-session').addEventListener('click', () => {
    if (!state.session || !state.session.csv) return;
    startReplay(state.session.id, state.session.csv);
    $('replay-bar').scrollIntoView({ block: 'center' });
  });
  refreshSessions();
  setInterval(refreshSessions, SESSIONS_REFRESH_MS);
}
