// The platform's state in numbers and pictures without WebGL: the constraint usage of every DOF
// (position, velocity, acceleration; the session peak), the signed position usage with its
// headroom, and three orthographic views of the commanded pose inside the workspace envelope.
import { $, COLORS, DARK, DOFS, RAD2DEG, state } from './state.js';
import { at, fixed, isAngle, num, setText } from './format.js';

const USAGE_HIGH = 0.95;         // at or above: a limit is (about to be) hit
const USAGE_KINDS = ['position', 'velocity', 'acceleration'];
const usageCells = [];   // [dof][kind] = {cell, fill, peak, val}

export function buildUsage() {
  canvas = $('platform-view');
  ctx = canvas.getContext('2d');
  const tbody = $('usage').tBodies[0];
  for (let d = 0; d < 6; d++) {
    const tr = document.createElement('tr');
    const th = document.createElement('th');
    th.textContent = DOFS[d];
    tr.appendChild(th);
    const row = [];
    for (let k = 0; k < 3; k++) {
      const td = document.createElement('td');
      td.innerHTML = '<div class="bar"><div class="fill"></div><div class="peak"></div><span class="val">—</span></div>';
      td.title = DOFS[d] + ' ' + USAGE_KINDS[k];
      tr.appendChild(td);
      row.push({ cell: td, fill: td.querySelector('.fill'), peak: td.querySelector('.peak'), val: td.querySelector('.val') });
    }
    tbody.appendChild(tr);
    usageCells.push({ tr: tr, cells: row });
  }
}

// Signed position usage per DOF: q / max on the positive side, q / |min| on the negative (pitch
// has −23/+25°), the headroom to that side's limit, and the session peak, as numbers.
function renderPositionUsage(f) {
  state.usageFrame = f;   // the frame the numbers show (the browser test reads them together)
  const tbody = $('position-usage').tBodies[0];
  const pose = (f.command && f.command.pose) || [];
  const peak = (f.peak_usage && f.peak_usage.position) || [];
  if (!tbody.rows.length) {
    tbody.innerHTML = DOFS.map((d) => '<tr data-dof="' + d + '"><th>' + d + '</th><td class="now"></td><td class="lim"></td>' +
      '<td class="used"></td><td class="head"></td><td class="peak"></td></tr>').join('');
  }
  for (let i = 0; i < 6; i++) {
    const dof = DOFS[i];
    const tr = tbody.rows[i];
    const l = state.config && state.config.limits && state.config.limits[dof];
    const q = at(pose, i);
    const ang = isAngle(dof);
    const k = ang ? RAD2DEG : 100;
    const unit = ang ? '°' : ' cm';
    const show = (v) => (v === null ? '—' : fixed(v * k, 1) + unit);
    const cell = (name) => tr.querySelector('td.' + name);
    setText(cell('now'), show(q));
    if (!l || q === null) continue;
    setText(cell('lim'), '[' + show(l.min) + ', ' + show(l.max) + ']');
    const used = q >= 0 ? q / l.max : -q / l.min;   // l.min < 0: negative on that side
    const usedText = fixed(used * 100, 0);
    setText(cell('used'), (Number(usedText) > 0 ? '+' : '') + usedText + ' %');
    setText(cell('head'), show(q >= 0 ? l.max - q : q - l.min));
    const p = at(peak, i);
    setText(cell('peak'), p === null ? '—' : fixed(p * 100, 0) + ' %');
    tr.classList.toggle('high', Math.abs(used) >= USAGE_HIGH);
  }
}

export function renderUsage(f) {
  renderPositionUsage(f);
  const usage = f.usage || {}, peak = f.peak_usage || {};
  for (let d = 0; d < 6; d++) {
    let hot = false;
    for (let k = 0; k < 3; k++) {
      const c = usageCells[d].cells[k];
      const u = at(usage[USAGE_KINDS[k]], d);
      const p = at(peak[USAGE_KINDS[k]], d);
      const uc = u === null ? 0 : Math.max(0, Math.min(1, u));
      const pc = p === null ? 0 : Math.max(0, Math.min(1, p));
      c.fill.style.width = (uc * 100).toFixed(1) + '%';
      c.peak.style.left = (pc * 100).toFixed(1) + '%';
      c.peak.style.display = p === null ? 'none' : '';
      setText(c.val, u === null ? '—' : (u * 100).toFixed(0) + ' %');
      const high = u !== null && u >= USAGE_HIGH;
      const peakHigh = p !== null && p >= USAGE_HIGH;
      c.cell.classList.toggle('high', high);
      c.cell.classList.toggle('peak-high', peakHigh);
      c.cell.title = DOFS[d] + ' ' + USAGE_KINDS[k] + ': ' + (u === null ? '—' : (u * 100).toFixed(1) + '%') +
        ' of the limit, session peak ' + (p === null ? '—' : (p * 100).toFixed(1) + '%');
      if (high) hot = true;
    }
    usageCells[d].tr.classList.toggle('high', hot);
  }
}

// ---------------------------------------------------------------- platform picture

let canvas = null;
let ctx = null;
let canvasCss = { w: 600, h: 230 };

export function sizeCanvas() {
  const ratio = window.devicePixelRatio || 1;
  const w = Math.max(300, Math.floor(canvas.clientWidth || 600));
  const h = Math.round(w * 0.38);
  canvas.style.height = h + 'px';
  canvas.width = Math.round(w * ratio);
  canvas.height = Math.round(h * ratio);
  ctx.setTransform(ratio, 0, 0, ratio, 0, 0);
  canvasCss = { w: w, h: h };
}

function limitsM(dof, fallback) {
  const l = state.config && state.config.limits && state.config.limits[dof];
  if (l && num(l.min) !== null && num(l.max) !== null) return { min: l.min, max: l.max };
  return fallback;
}

// One orthographic view. h, v: world coordinates shown right and down; envelope in the same.
// rot: screen rotation of the cockpit (canvas convention: positive is clockwise).
function drawView(x0, w, h, title, hLim, vLim, hPos, vPos, rot, shape, angleText, vUp) {
  const margin = 8;
  const cockpit = shape.extent;   // half-size of the schematic cockpit [m]
  const spanH = (hLim.max - hLim.min) + 2 * cockpit;
  const spanV = (vLim.max - vLim.min) + 2 * cockpit;
  const s = Math.min((w - 2 * margin) / spanH, (h - 2 * margin - 14) / spanV);
  const cx = x0 + w / 2, cy = 14 + h / 2;
  const midH = (hLim.max + hLim.min) / 2, midV = (vLim.max + vLim.min) / 2;
  const sx = (hv) => cx + (hv - midH) * s;
  const sy = (vv) => vUp ? cy - (vv - midV) * s : cy + (vv - midV) * s;

  ctx.fillStyle = DARK ? '#bcccdc' : '#52606d';
  ctx.font = '12px system-ui, sans-serif';
  ctx.textAlign = 'left';
  ctx.fillText(title, x0 + 8, 14);
  ctx.textAlign = 'right';
  ctx.fillText(angleText, x0 + w - 8, 14);

  // Workspace envelope: where the reference point may go.
  const left = sx(hLim.min), right = sx(hLim.max);
  const top = Math.min(sy(vLim.min), sy(vLim.max)), bottom = Math.max(sy(vLim.min), sy(vLim.max));
  ctx.strokeStyle = '#9aa5b1';
  ctx.setLineDash([5, 4]);
  ctx.lineWidth = 1;
  ctx.strokeRect(left, top, right - left, bottom - top);
  ctx.setLineDash([]);
  ctx.strokeStyle = DARK ? '#3e4c59' : '#d9e2ec';
  ctx.beginPath();
  ctx.moveTo(sx(0), top); ctx.lineTo(sx(0), bottom);
  ctx.moveTo(left, sy(0)); ctx.lineTo(right, sy(0));
  ctx.stroke();

  // Reference point hitting a bound: the envelope side turns red.
  const eps = 0.995;
  ctx.strokeStyle = COLORS.platform;
  ctx.lineWidth = 2;
  ctx.beginPath();
  if (hPos >= hLim.max * eps) { ctx.moveTo(right, top); ctx.lineTo(right, bottom); }
  if (hPos <= hLim.min * eps) { ctx.moveTo(left, top); ctx.lineTo(left, bottom); }
  if (vPos >= vLim.max * eps) { const y = sy(vLim.max); ctx.moveTo(left, y); ctx.lineTo(right, y); }
  if (vPos <= vLim.min * eps) { const y = sy(vLim.min); ctx.moveTo(left, y); ctx.lineTo(right, y); }
  ctx.stroke();

  ctx.save();
  ctx.translate(sx(hPos), sy(vPos));
  ctx.rotate(rot);
  ctx.scale(s * SHAPE_SCALE, s * SHAPE_SCALE);
  shape.draw(ctx, s * SHAPE_SCALE);
  ctx.restore();

  // The reference point itself.
  ctx.fillStyle = COLORS.command;
  ctx.beginPath();
  ctx.arc(sx(hPos), sy(vPos), 3, 0, 2 * Math.PI);
  ctx.fill();
}

function strokeShape(c, s, path) {
  c.lineWidth = 1.6 / s;
  c.strokeStyle = COLORS.car;
  c.fillStyle = 'rgba(37, 99, 235, 0.10)';
  c.beginPath();
  path();
  c.fill();
  c.stroke();
}

// Schematic cockpits in metres about the reference point, drawn in view coordinates
// (right, down). Not to scale with the envelope: the point is the motion, not the size.
const SHAPE_SCALE = 0.8;
const SIDE = {   // seen from the right: forward to the right, z down
  extent: 0.13,
  draw: (c, s) => {
    strokeShape(c, s, () => {
      c.moveTo(-0.14, 0.06); c.lineTo(0.15, 0.06); c.lineTo(0.15, -0.01);
      c.lineTo(0.04, -0.05); c.lineTo(-0.06, -0.11); c.lineTo(-0.14, -0.11); c.closePath();
    });
    c.beginPath(); c.arc(-0.07, -0.07, 0.022, 0, 2 * Math.PI); c.stroke();   // head
    c.beginPath(); c.moveTo(-0.14, 0.08); c.lineTo(0.15, 0.08); c.stroke();  // platform deck
  },
};
const REAR = {   // seen from behind: right to the right, z down
  extent: 0.13,
  draw: (c, s) => {
    strokeShape(c, s, () => {
      c.moveTo(-0.13, 0.06); c.lineTo(0.13, 0.06); c.lineTo(0.11, -0.06);
      c.lineTo(0.06, -0.11); c.lineTo(-0.06, -0.11); c.lineTo(-0.11, -0.06); c.closePath();
    });
    c.beginPath(); c.arc(-0.045, -0.06, 0.022, 0, 2 * Math.PI); c.stroke();  // left-seat driver
    c.beginPath(); c.moveTo(-0.15, 0.08); c.lineTo(0.15, 0.08); c.stroke();
  },
};
const TOP = {    // seen from above: forward up, right to the right
  extent: 0.13,
  draw: (c, s) => {
    strokeShape(c, s, () => {
      c.moveTo(-0.08, 0.14); c.lineTo(0.08, 0.14); c.lineTo(0.08, -0.08);
      c.lineTo(0, -0.15); c.lineTo(-0.08, -0.08); c.closePath();
    });
    c.beginPath(); c.arc(-0.035, 0.03, 0.022, 0, 2 * Math.PI); c.stroke();
  },
};

export function drawPlatform() {
  const w = canvasCss.w, h = canvasCss.h;
  ctx.clearRect(0, 0, w, h);
  const f = state.last;
  const pose = (f && f.command && f.command.pose) || [];
  const p = (i) => { const v = at(pose, i); return v === null ? 0 : v; };
  const lx = limitsM('x', { min: -0.18, max: 0.18 });
  const ly = limitsM('y', { min: -0.27, max: 0.27 });
  const lz = limitsM('z', { min: -0.26, max: 0.26 });
  const deg = (v) => fixed(v * RAD2DEG, 1) + '°';
  const third = w / 3;
  // Side: x right, z down; nose-up pitch turns the nose up (counter-clockwise on screen).
  drawView(0, third, h, 'side', lx, lz, p(0), p(2), -p(4), SIDE, 'pitch ' + deg(p(4)), false);
  // Rear: y right, z down; positive roll lowers the right side (clockwise).
  drawView(third, third, h, 'rear', ly, lz, p(1), p(2), p(3), REAR, 'roll ' + deg(p(3)), false);
  // Top: y right, x up; positive yaw turns the nose right (clockwise).
  drawView(2 * third, third, h, 'top', ly, lx, p(1), p(0), p(5), TOP, 'yaw ' + deg(p(5)), true);
  ctx.strokeStyle = '#e4e7eb';
  ctx.lineWidth = 1;
  ctx.beginPath();
  ctx.moveTo(third, 20); ctx.lineTo(third, h - 6);
  ctx.moveTo(2 * third, 20); ctx.lineTo(2 * third, h - 6);
  ctx.stroke();
}

// The text alternatives of the 3-D view and of the three views above: the pose in numbers, the
// legs' lengths and the most used one (refreshed once a second by main.js).
export function describePlatform(f) {
  const pose = (f && f.command && f.command.pose) || [];
  const parts = DOFS.map((d, i) => {
    const v = at(pose, i);
    return d + ' ' + (v === null ? '—' : isAngle(d) ? fixed(v * RAD2DEG, 1) + '°' : fixed(v * 100, 1) + ' cm');
  });
  const legs = f && f.legs;
  let legText = '';
  if (legs && Array.isArray(legs.length) && legs.length.length === 6) {
    const len = legs.length.filter((v) => num(v) !== null);
    const use = (legs.usage && legs.usage.length) || [];
    let most = 0;
    for (let i = 1; i < 6; i++) if ((num(use[i]) || 0) > (num(use[most]) || 0)) most = i;
    if (len.length) legText = '; legs ' + fixed(Math.min(...len), 3) + ' to ' + fixed(Math.max(...len), 3) + ' m long, the most used leg ' +
      (most + 1) + ' at ' + fixed((num(use[most]) || 0) * 100, 0) + ' % of its stroke';
  }
  const pose3 = 'The platform in 3-D at the commanded pose: ' + parts.join(', ') + legText;
  const views = 'Side, rear and top views of the commanded pose inside the workspace envelope: ' + parts.join(', ');
  const v3 = $('view3d'), v2 = $('platform-view');
  if (v3.getAttribute('aria-label') !== pose3) v3.setAttribute('aria-label', pose3);
  if (f && typeof f.t === 'number') v3.dataset.t = String(f.t);   // the frame described (the browser tests check it)
  if (v2.getAttribute('aria-label') !== views) v2.setAttribute('aria-label', views);
}
