// The motion controllers: each `otolith drive` the server hears (/api/status `drives`, in every
// frame), what it sends its controller (docs/guide/drive.md). Names come from the wire: text only.
import { $ } from './state.js';
import { fmt, fmtUs } from './format.js';

let drivesKey = '';
export function renderDrives(f) {
  const drives = Array.isArray(f.drives) ? f.drives : [];
  const tbody = $('drives').tBodies[0];
  const rows = drives.map((d) => {
    const bad = d.stale || d.link_up !== true || d.state === 'HOLD' || d.state === 'PARK';
    const holds = (d.holds || 0) + ' · ' + (d.parks || 0) + (d.last_hold_reason ? ' (' + d.last_hold_reason + ')' : '');
    const frames = (d.frames_sent || 0) + ' · ' + (d.frames_dropped || 0) + ' · ' + (d.write_errors || 0);
    return { cls: bad ? 'warn' : '', cells: [
      (d.protocol || '?') + ' · ' + (d.port || '?') + (d.link_up === true ? '' : ' — LINK DOWN') + (d.last_error ? ' — ' + d.last_error : ''),
      d.stale ? 'silent ' + fmt(d.age_s, 1) + ' s' : (d.state || '—'),
      fmt(d.measured_rate_hz, 0) + ' (' + fmt(d.rate_hz, 0) + ') Hz', frames, holds,
      fmtUs(d.latency_p50_us) + ' / ' + fmtUs(d.latency_p99_us)] };
  });
  const key = JSON.stringify(rows);
  if (key === drivesKey) return;
  drivesKey = key;
  tbody.textContent = '';
  if (rows.length === 0) {
    const tr = tbody.insertRow();
    tr.className = 'empty';
    const td = tr.insertCell();
    td.colSpan = 6;
    td.textContent = 'no otolith drive on this domain';
    return;
  }
  for (const r of rows) {
    const tr = tbody.insertRow();
    tr.className = r.cls;
    for (const c of r.cells) tr.insertCell().textContent = c;
  }
}
