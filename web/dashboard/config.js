// The configuration table: the active algorithm's parameters with their specs (bounds, unit,
// default, description), edited row by row and applied at run time with PUT /api/config (the
// server validates; a refusal is shown in the offending row), the platform's limits, and the
// effective parameters exported as YAML.
import { $, DOFS, RAD2DEG, state, emit } from './state.js';
import { api, errorText, showMessage } from './api.js';
import { escapeHtml, fmt, isAngle } from './format.js';
import { logEvent } from './events.js';

let configRows = [];   // {param, inputs, row, error}

export function setConfigMessage(text, kind) {
  const el = $('config-message');
  el.textContent = text;
  el.className = 'inline-message ' + (kind ? 'message-' + kind : '');
}

// Names of a vector's elements, so that each input says what it is: the parameter's own
// (`elements` in /api/algorithms, declared with the parameter in the server); an any-count vector
// has one name, its elements numbered ("move 1", "move 2", …).
function elementLabels(p, n) {
  const names = Array.isArray(p.elements) ? p.elements : [];
  if (names.length === n) return names.slice();
  if (names.length === 1) return Array.from({ length: n }, (v, i) => names[0] + ' ' + (i + 1));
  return Array.from({ length: n }, (v, i) => '[' + i + ']');
}

function boundsText(p) {
  const lo = p.min, hi = p.max;
  const show = (v) => Array.isArray(v) ? '[' + v.join(', ') + ']' : String(v);
  if (p.type === 'choice') return (p.choices || []).join(' | ');
  if (p.type === 'boolean') return '';
  if (lo === undefined && hi === undefined) return '';
  return (lo === undefined || lo === null ? '−∞' : show(lo)) + ' … ' + (hi === undefined || hi === null ? '∞' : show(hi));
}
function valueText(v) {
  if (v === undefined) return '';
  if (Array.isArray(v)) return '[' + v.join(', ') + ']';
  return String(v);
}
function boundAt(b, i) { return Array.isArray(b) ? b[i] : b; }

function makeInput(p, v, i, label) {
  let input;
  if (p.type === 'boolean') {
    input = document.createElement('input');
    input.type = 'checkbox';
    input.checked = !!v;
  } else if (p.type === 'choice') {
    input = document.createElement('select');
    for (const c of p.choices || []) {
      const o = document.createElement('option');
      o.value = c; o.textContent = c;
      input.appendChild(o);
    }
    input.value = v;
  } else {
    input = document.createElement('input');
    input.type = 'number';
    input.step = p.type === 'integer' ? '1' : 'any';
    const lo = boundAt(p.min, i), hi = boundAt(p.max, i);
    if (typeof lo === 'number') input.min = String(lo);
    if (typeof hi === 'number') input.max = String(hi);
    input.value = String(v);
    sizeToValue(input);
    input.addEventListener('input', () => sizeToValue(input));
  }
  input.dataset.param = p.name;
  input.dataset.index = String(i);
  input.setAttribute('aria-label', p.name + (label ? ' ' + label : ''));
  input.addEventListener('input', onConfigEdit);
  input.addEventListener('change', onConfigEdit);
  return input;
}

// A number input as wide as its value (long MPC values are not clipped), at least 6 characters.
function sizeToValue(input) {
  if (input.type !== 'number') return;
  input.style.width = 'calc(' + Math.max(6, input.value.length + 1) + 'ch + 22px)';
}

function readInput(p, input) {
  if (p.type === 'boolean') return input.checked;
  if (p.type === 'choice') return input.value;
  if (input.value.trim() === '') return NaN;
  return Number(input.value);
}

function rowValue(r) {
  const vals = r.inputs.map((inp) => readInput(r.param, inp));
  return Array.isArray(r.param.value) ? vals : vals[0];
}

function rowChanged(r) {
  const v = rowValue(r), orig = r.param.value;
  if (Array.isArray(orig)) return v.some((x, i) => x !== orig[i]);
  return v !== orig;
}

export function configDirty() { return configRows.some(rowChanged); }
// The names of the rows that differ from the server's values.
export function editedRows() { return configRows.filter(rowChanged).map((r) => r.param.name); }

function clearRowError(r) {
  r.row.classList.remove('rejected');
  r.error.textContent = '';
  r.error.hidden = true;
  for (const inp of r.inputs) inp.classList.remove('bad');
}
// The error sits in the offending row, the offending elements are marked, and the row is
// brought into view with the first of them focused.
function showRowError(r, text, elements) {
  r.row.classList.add('rejected');
  r.error.textContent = text;
  r.error.hidden = false;
  for (const i of elements) if (r.inputs[i]) r.inputs[i].classList.add('bad');
  const first = r.inputs[elements.length ? elements[0] : 0];
  r.row.scrollIntoView({ block: 'center' });
  if (first) first.focus({ preventScroll: true });
}
// Elements outside the spec's bounds (the bounds the server checks), with why.
function elementProblems(r) {
  const p = r.param;
  if (p.type === 'boolean' || p.type === 'choice') return [];
  const vals = Array.isArray(p.value) ? rowValue(r) : [rowValue(r)];
  const labels = Array.isArray(p.value) ? elementLabels(p, vals.length) : null;
  const out = [];
  vals.forEach((v, i) => {
    const name = p.name + (labels ? '[' + i + '] (' + labels[i] + ')' : '');
    const lo = boundAt(p.min, i), hi = boundAt(p.max, i);
    if (typeof v !== 'number' || !isFinite(v)) out.push({ i: i, text: name + ' is not a number' });
    else if (typeof lo === 'number' && v < lo) out.push({ i: i, text: name + ' = ' + v + ' is below its minimum ' + lo });
    else if (typeof hi === 'number' && v > hi) out.push({ i: i, text: name + ' = ' + v + ' is above its maximum ' + hi });
    else if (p.type === 'integer' && Math.round(v) !== v) out.push({ i: i, text: name + ' must be a whole number' });
  });
  return out;
}

function discardRow(r) {
  const p = r.param;
  const values = Array.isArray(p.value) ? p.value : [p.value];
  r.inputs.forEach((inp, i) => {
    if (p.type === 'boolean') inp.checked = !!values[i];
    else { inp.value = String(values[i]); sizeToValue(inp); }
  });
  clearRowError(r);
  onConfigEdit();
}
// Fills rows with `values` ({param: value}) as unsaved edits (a preset): applied only on Save.
export function fillRows(values) {
  const filled = [];
  for (const r of configRows) {
    if (!(r.param.name in values)) continue;
    const v = values[r.param.name];
    const list = Array.isArray(v) ? v : [v];
    if (list.length !== r.inputs.length) continue;
    r.inputs.forEach((inp, i) => {
      if (r.param.type === 'boolean') inp.checked = !!list[i];
      else { inp.value = String(list[i]); sizeToValue(inp); }
    });
    filled.push(r.param.name);
  }
  onConfigEdit();
  return filled;
}
function onConfigEdit() {
  let dirty = false;
  for (const r of configRows) {
    const changed = rowChanged(r);
    r.row.classList.toggle('changed', changed);
    r.actions.hidden = !changed;
    r.actions.querySelector('.row-save').disabled = state.conn !== 'live';
    if (r.row.classList.contains('rejected')) clearRowError(r);
    if (changed) dirty = true;
  }
  $('save-config').disabled = !dirty || state.conn !== 'live';
  $('reset-config').disabled = !dirty;
  if (dirty) setConfigMessage('unsaved changes (run-time only)', 'warn');
  else setConfigMessage('', '');
}

export function renderConfig() {
  const cfg = state.config;
  const tbody = $('config-table').tBodies[0];
  tbody.innerHTML = '';
  configRows = [];
  if (!cfg) return;
  $('config-file').textContent = cfg.source_file || '(built-in defaults)';
  const alg = state.active || cfg.algorithm;
  state.configAlgorithm = alg;
  $('config-table').dataset.algorithm = alg;
  $('config-title').textContent = alg ? 'parameters of ' + alg : '';
  const params = (cfg.parameters && cfg.parameters[alg]) || [];
  if (!params.length) {
    const tr = document.createElement('tr');
    tr.className = 'empty';
    tr.innerHTML = '<td colspan="5">' + escapeHtml(alg || '?') + ' has no parameters</td>';
    tbody.appendChild(tr);
  }
  for (const p of params) {
    const tr = document.createElement('tr');
    tr.dataset.param = p.name;
    const nameTd = document.createElement('td');
    nameTd.className = 'pname';
    nameTd.textContent = p.name;
    nameTd.title = p.description || '';
    if (p.description) nameTd.classList.add('has-desc');
    const valueTd = document.createElement('td');
    valueTd.className = 'pvalue';
    const isVector = Array.isArray(p.value);
    const values = isVector ? p.value : [p.value];
    const labels = isVector ? elementLabels(p, values.length) : [null];
    const inputs = values.map((v, i) => makeInput(p, v, i, labels[i]));
    const wrap = document.createElement('div');
    wrap.className = isVector ? 'vec' : 'scalar';
    inputs.forEach((inp, i) => {
      if (!isVector) { wrap.appendChild(inp); return; }
      const l = document.createElement('label');
      l.className = 'el';
      const s = document.createElement('span');
      s.className = 'el-name';
      s.textContent = labels[i];
      l.append(s, inp);
      wrap.appendChild(l);
    });
    const err = document.createElement('div');
    err.className = 'row-error';
    err.setAttribute('role', 'alert');
    err.hidden = true;
    // Save / Discard next to the edited row (shown while it differs from the server's value).
    const actions = document.createElement('span');
    actions.className = 'row-actions';
    actions.hidden = true;
    const rowSave = document.createElement('button');
    rowSave.type = 'button';
    rowSave.className = 'row-save';
    rowSave.textContent = 'Save';
    rowSave.title = 'Apply this row now (run-time; "Save to file" keeps it)';
    const rowDiscard = document.createElement('button');
    rowDiscard.type = 'button';
    rowDiscard.className = 'row-discard';
    rowDiscard.textContent = 'Discard';
    rowDiscard.title = 'Put back the server\'s value of this row';
    actions.append(rowSave, rowDiscard);
    valueTd.append(wrap, actions, err);
    const unitTd = document.createElement('td');
    unitTd.className = 'punit';
    unitTd.textContent = p.unit && p.unit !== '-' ? p.unit : '';
    const boundsTd = document.createElement('td');
    boundsTd.className = 'pbounds';
    boundsTd.textContent = boundsText(p);
    boundsTd.title = boundsText(p);
    const defTd = document.createElement('td');
    defTd.className = 'pdefault';
    defTd.textContent = valueText(p.default);
    defTd.title = 'default ' + valueText(p.default);
    tr.append(nameTd, valueTd, unitTd, boundsTd, defTd);
    if (p.default !== undefined && valueText(p.default) !== valueText(p.value)) tr.classList.add('non-default');
    tbody.appendChild(tr);
    const entry = { param: p, inputs: inputs, row: tr, error: err, actions: actions };
    rowSave.addEventListener('click', () => saveConfig([entry]));
    rowDiscard.addEventListener('click', () => discardRow(entry));
    configRows.push(entry);
  }
  $('save-config').disabled = true;
  $('reset-config').disabled = true;
  renderLimits();
  emit('config-rendered', cfg);
}

function renderLimits() {
  const cfg = state.config;
  const tbody = $('limits-table').tBodies[0];
  tbody.innerHTML = '';
  const lim = cfg.limits || {};
  let h = '<tr><th></th><th>min</th><th>max</th><th>velocity</th><th>acceleration</th></tr>';
  for (const d of DOFS) {
    const l = lim[d];
    if (!l) continue;
    const k = isAngle(d) ? RAD2DEG : 1;
    const u = isAngle(d) ? ['°', '°/s', '°/s²'] : ['m', 'm/s', 'm/s²'];
    h += '<tr><th>' + d + '</th><td>' + fmt(l.min * k, 3) + ' ' + u[0] + '</td><td>' + fmt(l.max * k, 3) + ' ' + u[0] +
      '</td><td>' + fmt(l.velocity * k, 3) + ' ' + u[1] + '</td><td>' + fmt(l.acceleration * k, 2) + ' ' + u[2] + '</td></tr>';
  }
  const loop = cfg.loop || {};
  const loopText = Object.keys(loop).map((k) => k + ' = ' + valueText(loop[k])).join(', ');
  if (loopText) h += '<tr><th>loop</th><td colspan="4">' + escapeHtml(loopText) + '</td></tr>';
  tbody.innerHTML = h;
}

// opts.reason: 'reconnect' | 'restart' (the page says so; unsaved edits are replaced by the
// server's values, since they were made against values that may no longer hold).
export async function loadConfig(opts) {
  const reason = opts && opts.reason;
  const dirty = configDirty();
  const r = await api('GET', '/api/config');
  if (!r.ok || !r.body) {
    setConfigMessage('Could not read the configuration: ' + errorText(r), 'error');
    return false;
  }
  state.config = r.body;
  state.configLoads = (state.configLoads || 0) + 1;
  if (r.body.algorithm && (reason || !state.active)) state.active = r.body.algorithm;
  renderConfig();
  if (reason) {
    setConfigMessage('Reloaded from the server after a ' + reason + (dirty ? '; your unsaved edits were discarded' : '') +
      ' — run-time edits made before a server restart are gone', 'warn');
  }
  return true;
}

// The effective algorithm parameters as YAML (the `algorithm:` and `algorithms:` sections of
// config/otolith.yaml): what to merge into the file to keep the run-time edits.
function yamlScalar(v) {
  if (typeof v === 'number') return String(v);
  if (typeof v === 'boolean') return v ? 'true' : 'false';
  return JSON.stringify(String(v));   // a JSON string is a valid YAML double-quoted scalar
}
export function configYaml(cfg) {
  if (!cfg) return '';
  const lines = ['# Effective algorithm parameters exported by the Otolith dashboard at ' + new Date().toISOString(),
    '# from ' + (cfg.source_file || 'the built-in defaults') + ' plus run-time edits (units as the field names say).',
    'algorithm: ' + yamlScalar(cfg.algorithm || state.active), 'algorithms:'];
  for (const name of Object.keys(cfg.parameters || {}).sort()) {
    const params = cfg.parameters[name];
    if (!params.length) continue;
    lines.push('  ' + name + ':');
    for (const p of params) {
      // By element name where the order changed (old_order): a list could be read either way.
      const named = Array.isArray(p.value) && p.old_order && p.elements && p.elements.length === p.value.length;
      const v = named ? '{' + p.value.map((x, i) => p.elements[i] + ': ' + yamlScalar(x)).join(', ') + '}'
        : Array.isArray(p.value) ? '[' + p.value.map(yamlScalar).join(', ') + ']' : yamlScalar(p.value);
      lines.push('    ' + p.name + ': ' + v);
    }
  }
  return lines.join('\n') + '\n';
}
export async function exportConfig() {
  // The server's values now (another client may have changed some), without touching the table.
  const r = await api('GET', '/api/config');
  const cfg = r.ok && r.body && r.body.parameters ? r.body : state.config;
  if (!r.ok) showMessage('Exporting the values last received: ' + errorText(r), 'warn');
  const blob = new Blob([configYaml(cfg)], { type: 'application/yaml' });
  const a = document.createElement('a');
  a.href = URL.createObjectURL(blob);
  a.download = 'otolith-effective.yaml';
  document.body.appendChild(a);
  a.click();
  setTimeout(() => { URL.revokeObjectURL(a.href); a.remove(); }, 1000);
}

// Applies the changed rows (all, or `only`: a row's own Save) at run time with PUT /api/config.
export async function saveConfig(only) {
  const changes = {};
  const changedRows = [];
  const rows = Array.isArray(only) ? only : configRows;
  const keep = Array.isArray(only) ? configRows.filter((r) => only.indexOf(r) < 0 && rowChanged(r))
    .map((r) => ({ name: r.param.name, value: rowValue(r) })) : [];
  for (const r of rows) clearRowError(r);
  for (const r of rows) {
    if (!rowChanged(r)) continue;
    const v = rowValue(r);
    const bad = (Array.isArray(v) ? v : [v]).some((x) => typeof x === 'number' && !isFinite(x));
    if (bad) {
      const probs = elementProblems(r).filter((x) => /not a number/.test(x.text));
      showRowError(r, probs.map((x) => x.text).join('; ') || r.param.name + ': not a number', probs.map((x) => x.i));
      setConfigMessage('Not saved: ' + (probs.length ? probs[0].text : r.param.name + ': not a number') + ' (see the row)', 'error');
      return;
    }
    changes[r.param.name] = v;
    changedRows.push(r);
  }
  if (!changedRows.length) return;
  const alg = state.configAlgorithm;
  const body = { algorithms: {} };
  body.algorithms[alg] = changes;
  $('save-config').disabled = true;
  setConfigMessage('saving…', 'info');
  const r = await configOperation(() => api('PUT', '/api/config', body));
  if (r.ok) {
    if (r.body && r.body.parameters) state.config = r.body;
    else await loadConfig();
    renderConfig();
    // A row's own Save leaves the other rows' edits pending.
    if (keep.length) fillRows(keep.reduce((o, k) => { o[k.name] = k.value; return o; }, {}));
    emit('config-applied', alg, changes);
    setConfigMessage('Saved ' + Object.keys(changes).join(', ') + ' (' + alg + ') — run-time only, lost on restart unless saved to file', 'ok');
    showMessage('Configuration saved (run-time only)', 'ok');
    logEvent('config', 'saved ' + Object.keys(changes).map((k) => k + ' = ' + valueText(changes[k])).join(', ') + ' (' + alg + ', from this page)');
  } else {
    const field = (r.body && r.body.field) || '';
    const leaf = field.split('.').pop().split('[')[0];
    let shown = false;
    for (const row of changedRows) {
      if (field && (field === row.param.name || leaf === row.param.name)) {
        const probs = elementProblems(row);
        const detail = probs.length ? ' — ' + probs.map((x) => x.text).join('; ') : '';
        showRowError(row, errorText(r) + detail, probs.map((x) => x.i));
        shown = true;
      }
    }
    if (!shown && changedRows.length === 1) { showRowError(changedRows[0], errorText(r), []); shown = true; }
    setConfigMessage('Not saved: ' + errorText(r) + (shown ? ' (see the highlighted row)' : ''), 'error');
    logEvent('config', 'save refused: ' + errorText(r));
    $('save-config').disabled = false;
  }
}

// The save buttons as the link allows (called by the stream's state check).
export function renderConfigControls(live) {
  $('save-config').disabled = !live || !configDirty();
  for (const r of configRows) r.actions.querySelector('.row-save').disabled = !live;
}

export function startConfig() {
  $('save-config').addEventListener('click', saveConfig);
  $('export-config').addEventListener('click', exportConfig);
  $('reset-config').addEventListener('click', () => { renderConfig(); setConfigMessage('', ''); });
}

// ---------------------------------------------------------------- changes made elsewhere
// Another client, SIGHUP or an undo changed the parameters: every frame carries config_revision,
// GET /api/config its revision; when they differ the table is fetched again (unsaved edits kept)
// and the change logged. This page's own changes are made under configOperation(), so that their
// revision is not taken for someone else's.
let busy = 0;
let following = false;
export async function configOperation(fn) {
  busy++;
  try { return await fn(); } finally { busy--; }
}

function parameterValues(cfg) {
  const out = {};
  for (const [alg, params] of Object.entries((cfg && cfg.parameters) || {}))
    for (const p of params) out[alg + '.' + p.name] = valueText(p.value);
  return out;
}

export async function followConfig(f) {
  const rev = f && f.config_revision;
  if (typeof rev !== 'number' || !state.config || typeof state.config.revision !== 'number' ||
      rev === state.config.revision || following || busy > 0) return;
  following = true;
  const before = parameterValues(state.config);
  const edits = {};
  for (const r of configRows) if (rowChanged(r)) edits[r.param.name] = rowValue(r);
  const editedFor = state.configAlgorithm;
  let ok = false;
  try { ok = await loadConfig(); } finally { following = false; }
  if (!ok) return;
  const after = parameterValues(state.config);
  const changed = Object.keys(after).filter((k) => after[k] !== before[k]).map((k) => k + ' = ' + after[k]);
  const kept = Object.keys(edits).length && state.configAlgorithm === editedFor ? fillRows(edits) : [];
  if (!changed.length) return;
  logEvent('config', 'changed elsewhere (another client, SIGHUP or an undo): ' + changed.join(', '));
  setConfigMessage('Updated from the server: ' + changed.join(', ') + ' (changed by another client, SIGHUP or an undo)' +
    (kept.length ? '; your unsaved edits are kept' : ''), 'warn');
}
