// Recorded sessions: the list (GET /api/sessions, with the server's metrics and the files), and a
// session opened in the page: its CSV split into segments where the algorithm changes, the
// segments' metrics, and charts of the six felt channels with the segment boundaries and the
// operator's markers.
import uPlot from 'uplot';
import { $, COLORS, RAD2DEG, state, emit } from './state.js';
import { api, errorText } from './api.js';
import { escapeHtml, fixed, fmt, num } from './format.js';
import { EVENT_COLORS } from './events.js';
import { falseCue, F_THRESHOLD, W_THRESHOLD } from './history.js';
import { chartWidth, CHART_HEIGHT, markerLabel, niceSplits, tickText } from './charts.js';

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
    tbody.innerHTML = '<tr class="empty"><td colspan="12">no sessions yet</td></tr>';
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
export function sessionSegments(csv) {
  const c = csv.col, rows = csv.rows;
  const names = ['fv_x', 'fv_y', 'fv_z', 'wv_x', 'wv_y', 'wv_z', 'fp_x', 'fp_y', 'fp_z', 'wp_x', 'wp_y', 'wp_z'];
  const felt = names.map((n) => rows.map((r) => Number(r[c[n]])));
  const t = rows.map((r) => Number(r[c.t]));
  const alg = rows.map((r) => r[c.algorithm]);
  const active = rows.map((r) => r[c.mode] === 'ACTIVE');
  const segs = [];
  for (let k = 0; k < rows.length; k++) {
    if (!segs.length || segs[segs.length - 1].algorithm !== alg[k]) segs.push({ algorithm: alg[k], from: k, to: k });
    else segs[segs.length - 1].to = k;
  }
  const th = F_THRESHOLD.concat(W_THRESHOLD.map((d) => d / RAD2DEG));
  // As the recorder: only ENGAGING and ACTIVE rows are kept for the metrics, and each ACTIVE one
  // is paired with the row right after it when that one is kept (never across a PARKING stretch).
  const kept = (k) => rows[k][c.mode] === 'ENGAGING' || rows[k][c.mode] === 'ACTIVE';
  const next = new Array(rows.length).fill(-1);
  for (let k = 0; k + 1 < rows.length; k++) if (kept(k) && kept(k + 1)) next[k] = k + 1;
  for (const s of segs) {
    const sq = [0, 0, 0, 0, 0, 0];
    let n = 0, score = 0, cues = 0;
    for (let k = s.from; k <= s.to; k++) {
      let cue = false;
      for (let ch = 0; ch < 6; ch++) if (falseCue(felt[ch][k], felt[ch + 6][k], th[ch])) cue = true;
      if (cue) cues++;
      const k1 = next[k];
      if (!active[k] || k1 < 0) continue;
      n++;
      for (let ch = 0; ch < 6; ch++) {
        const e = felt[ch + 6][k] - felt[ch][k1];
        sq[ch] += e * e;
        score += (e / th[ch]) * (e / th[ch]);
      }
    }
    s.active = n;
    s.rmse = sq.map((v) => (n ? Math.sqrt(v / n) : null));
    s.felt_score = n ? Math.sqrt(score / (6 * n)) : null;
    s.false_cue_rows = cues;
    s.t0 = t[s.from];
    s.t1 = t[s.to];
  }
  return { t: t, felt: felt, segments: segs };
}
export async function openSession(id) {
  const view = $('session-view');
  state.sessionNotes = [];
  view.hidden = false;
  $('session-title').textContent = id;
  $('session-note').textContent = 'loading…';
  let text;
  try {
    const r = await fetch('/api/sessions/' + encodeURIComponent(id) + '/samples.csv', { cache: 'no-store' });
    if (!r.ok) throw new Error('HTTP ' + r.status);
    text = await r.text();
  } catch (e) {
    $('session-note').textContent = 'could not load: ' + e.message;
    return;
  }
  const s = sessionSegments(parseCsv(text));
  state.session = { id: id, segments: s.segments };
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
  for (let ch = 0; ch < 6; ch++) {
    const k = ch < 3 ? 1 : RAD2DEG;
    const el = document.createElement('div');
    el.className = 'chart';
    host.appendChild(el);
    const u = new uPlot({
      title: labels[ch], width: chartWidth(el), height: CHART_HEIGHT,
      cursor: { sync: { key: 'session' } },
      scales: { x: { time: false } },
      axes: [{ label: 'time since server start [s]', labelSize: 12, labelGap: 0, labelFont: '11px system-ui, sans-serif', size: 34,
        values: tickText, stroke: COLORS.axis, grid: { stroke: COLORS.grid } },
        { size: 50, splits: niceSplits, values: tickText, stroke: COLORS.axis, grid: { stroke: COLORS.grid } }],
      series: [{ label: 't [s]', value: (uu, v) => fmt(v, 2) },
        { label: 'car', stroke: COLORS.car, width: 1.5, value: (uu, v) => fmt(v, 2) },
        { label: 'platform', stroke: COLORS.platform, width: 1.5, value: (uu, v) => fmt(v, 2) }],
      hooks: { draw: [(uu) => {
        const cx = uu.ctx;
        cx.save();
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
    }, [s.t, s.felt[ch].map((v) => v * k), s.felt[ch + 6].map((v) => v * k)], el);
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
  refreshSessions();
  setInterval(refreshSessions, SESSIONS_REFRESH_MS);
}
