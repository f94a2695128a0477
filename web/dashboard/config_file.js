// The configuration file from the page (docs/guide/dashboard.md#saving-the-configuration):
// Save to file (the running algorithm parameters, validated by the server's loader, the previous
// file kept as a backup), the backups and restoring one, Undo of the last run-time change, and
// presets that fill the rows as unsaved edits (applied only by Save).
import { $, state, on } from './state.js';
import { api, errorText } from './api.js';
import { logEvent } from './events.js';
import { configDirty, configOperation, editedRows, fillRows, loadConfig, setConfigMessage } from './config.js';

let presets = null;          // GET /api/config/presets: {algorithm: [{name, description, values}]}
let presetsFor = null;       // the algorithm the selector was filled for

function message(text, kind) {
  const el = $('file-message');
  el.textContent = text;
  el.className = 'inline-message ' + (kind ? 'message-' + kind : '');
}
const basename = (p) => String(p || '').split('/').pop();

async function refreshBackups() {
  const r = await api('GET', '/api/config/backups');
  const list = r.ok && r.body && Array.isArray(r.body.backups) ? r.body.backups : [];
  const select = $('backup-select');
  select.innerHTML = '';
  for (const b of list) {
    const o = document.createElement('option');
    o.value = b.name;
    const when = b.time ? new Date(b.time) : null;
    o.textContent = (when && !isNaN(when.getTime()) ? when.toLocaleString() + ' · ' : '') + b.name;
    select.appendChild(o);
  }
  if (!list.length) {
    const o = document.createElement('option');
    o.value = '';
    o.textContent = '(none yet)';
    select.appendChild(o);
  }
  $('restore-backup').disabled = !list.length;
  state.configBackups = list;
  return list;
}

async function saveFile() {
  if (configDirty()) {
    message('Save or discard the edited rows first: the file gets the running values', 'warn');
    return;
  }
  const button = $('save-file');
  button.disabled = true;
  message('saving…', 'info');
  const r = await api('POST', '/api/config/save');
  button.disabled = false;
  if (!r.ok) {
    message('Not saved: ' + errorText(r) + ' — the file is unchanged', 'error');
    logEvent('config', 'save to file refused: ' + errorText(r));
    return;
  }
  const changed = r.body.changed || [];
  presets = null;   // "file" changed
  await refreshBackups();   // first: the message below names a backup the list then holds
  if (!changed.length) message('The file already holds the running values: nothing written', 'ok');
  else message('Saved ' + changed.length + ' value' + (changed.length > 1 ? 's' : '') + ' to ' + r.body.file +
    ' (the previous file is kept as ' + basename(r.body.backup) + ')', 'ok');
  if (changed.length) logEvent('config', 'saved to ' + r.body.file + ': ' + changed.join(', '));
  await refreshPresets(true);
}

async function restoreBackup() {
  const name = $('backup-select').value;
  if (!name) return;
  $('restore-backup').disabled = true;
  message('restoring ' + name + '…', 'info');
  const r = await api('POST', '/api/config/restore', { backup: name });
  if (!r.ok) {
    message('Not restored: ' + errorText(r) + ' — the file is unchanged', 'error');
    $('restore-backup').disabled = false;
    return;
  }
  presets = null;
  await refreshBackups();   // first: the message below names a backup the list then holds
  message('Restored ' + r.body.restored + ' as ' + r.body.file + ' (the file it replaced is kept as ' +
    basename(r.body.backup) + '). The running values are unchanged: they apply after a restart or SIGHUP', 'ok');
  logEvent('config', 'configuration file restored from ' + r.body.restored);
  await refreshPresets(true);
}

async function undo() {
  $('undo-config').disabled = true;
  const r = await configOperation(() => api('POST', '/api/config/undo'));
  if (!r.ok) {
    setConfigMessage('Nothing undone: ' + errorText(r), 'error');
    return;
  }
  await configOperation(() => loadConfig());
  setConfigMessage('Undone: the parameters of ' + (r.body.undone || []).join(', ') +
    ' are back to their values before the last change (run-time)', 'ok');
  logEvent('config', 'undo: ' + (r.body.undone || []).join(', ') + ' back to the previous values');
}

async function refreshPresets(force) {
  const cfg = state.config;
  const alg = state.configAlgorithm || (cfg && cfg.algorithm);
  if (!alg) return;
  if (!presets || force) {
    const r = await api('GET', '/api/config/presets');
    presets = r.ok && r.body ? r.body : {};
  }
  if (presetsFor === alg && !force) return;
  presetsFor = alg;
  const select = $('preset');
  select.innerHTML = '<option value="">—</option>';
  for (const p of presets[alg] || []) {
    const o = document.createElement('option');
    o.value = p.name;
    o.textContent = p.name;
    o.title = p.description || '';
    o.disabled = !!p.error;
    select.appendChild(o);
  }
}

function applyPreset() {
  const alg = state.configAlgorithm;
  const name = $('preset').value;
  const preset = (presets && presets[alg] || []).find((p) => p.name === name);
  if (!preset) return;
  fillRows(preset.values || {});
  // Only the rows whose value the preset changes are highlighted (and counted).
  const changed = editedRows();
  if (!changed.length) setConfigMessage('Preset "' + name + '": every row already holds its value — nothing to Save', 'info');
  else setConfigMessage('Preset "' + name + '" changed ' + changed.length + ' row' + (changed.length === 1 ? '' : 's') +
    ' (highlighted: ' + changed.join(', ') + '): nothing changes until you Save', 'warn');
}

// After every table render (a load, a save, an algorithm switch).
export function startConfigFile() {
  on('config-rendered', (cfg) => {
    $('undo-config').disabled = !(cfg && cfg.undo_depth > 0);
    $('save-file').disabled = !(cfg && cfg.source_file);
    $('preset').value = '';
    refreshPresets(false);
  });

  $('save-file').addEventListener('click', saveFile);
  $('restore-backup').addEventListener('click', restoreBackup);
  $('undo-config').addEventListener('click', undo);
  $('preset').addEventListener('change', applyPreset);
  refreshBackups();
}
