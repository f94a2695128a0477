// Otolith live dashboard: the entry module. Wires the page's modules together, opens the stream
// first (the mode and the live charts need nothing else), then loads the configuration, the
// algorithms and the sessions, and the 3-D view (its own bundle, with three.js) last.
import { $, state } from './state.js';
import { api } from './api.js';
import { frameEvents, logEvent, renderEvents } from './events.js';
import { append, clearHistory } from './history.js';
import { buildCharts, drawCharts, RENDER_INTERVAL_MS } from './charts.js';
import { noteFrame, renderControls, renderHeader, loadAlgorithms, startControls } from './controls.js';
import { buildUsage, describePlatform, drawPlatform, renderUsage, sizeCanvas } from './platform.js';
import { followConfig, loadConfig, renderConfigControls, startConfig } from './config.js';
import { refreshSessions, startSessions } from './sessions.js';
import { startNotes } from './notes.js';
import { startCompare } from './compare.js';
import { startConfigFile } from './config_file.js';
import { onFrame, startStream } from './stream.js';
import { exposeForInspection } from './inspect.js';
import { renderWall, startWall } from './wall.js';
import { renderDrives } from './drives.js';
import { startLayout } from './layout.js';
import { latestFrame, renderTimeline, startReplay, startTimeline } from './timeline.js';
import { evaluateAlerts, renderRules, startAlerts } from './alerts.js';
import { live } from './history.js';
import { on } from './state.js';

// The live views (header, tables, the three 2-D views, the charts, the 3-D view) are drawn
// together, in one animation frame at most every RENDER_INTERVAL_MS (charts.js): about 12 times a
// second, so that every chart is redrawn at least 10 times a second, at half the stream's rate
// (every frame redrawn cost the page most of a core with software GL). The frames in between are
// still taken into the history, the events and the alerts (frame() below).
let renderPending = false;
let lastRender = -Infinity;
function scheduleRender() {
  if (renderPending) return;
  renderPending = true;
  const wait = lastRender + RENDER_INTERVAL_MS - performance.now();
  if (wait > 0) setTimeout(() => requestAnimationFrame(render), wait);
  else requestAnimationFrame(render);
}
function render(now) {
  renderPending = false;
  lastRender = now;
  const f = state.last;
  if (!f) return;
  renderHeader(f);
  renderWall(f);
  renderDrives(f);
  renderUsage(f);
  drawPlatform();
  drawCharts(now);
  if (state.view3d && state.view3d.update) state.view3d.update(now);
  if (!view3dRequested) {
    firstDrawn = true;
    // The mode and the charts are on screen from this frame on: the 3-D view's bundle is
    // fetched from the next animation frame, so that it never delays them.
    requestAnimationFrame(loadView3d);
  }
}

function frame(f, prev, prevAt) {
  frameEvents(f, prev, prevAt);
  noteFrame(f);
  if (!append(f)) {   // the server restarted
    clearHistory();
    for (const e of state.events) e.t = null;   // the old clock: kept in the log, no longer on the charts
    logEvent('server', 'the server restarted (its clock went back): charts cleared, configuration reloaded', f.t);
    state.tmax = null;
    append(f);
    loadConfig({ reason: 'restart' });
  }
  evaluateAlerts(live);
  scheduleRender();
}

// The 3-D view after the live page: its bundle (three.js) is fetched once the configuration is in
// and the first frame has been drawn (the mode and the charts painted).
let view3dRequested = false;
let firstDrawn = false;
function loadView3d() {
  if (view3dRequested || !firstDrawn || !state.config || !state.config.kinematics || !state.last) return;
  view3dRequested = true;
  import('./view3d.js').then(({ mountView3d }) => {
    state.view3d = mountView3d({ host: $('view3d'), info: $('view3d-info'), config: state.config,
      latest: latestFrame });
  }).catch((e) => {
    state.view3d = { error: 'the 3-D view did not load: ' + e.message };
    $('view3d-info').textContent = state.view3d.error;
  });
}

function start() {
  exposeForInspection();
  buildUsage();
  buildCharts();
  sizeCanvas();
  drawPlatform();
  renderEvents();
  startControls();
  startConfig();
  startConfigFile();
  startNotes();
  startCompare();
  startWall();
  startAlerts();
  startLayout();
  startTimeline();
  on('config-rendered', () => renderRules());
  window.addEventListener('resize', () => { sizeCanvas(); drawPlatform(); });
  setInterval(() => { if (state.last) describePlatform(state.last); }, 1000);
  startStream({
    onFrame: (f, prev, prevAt) => { frame(f, prev, prevAt); followConfig(f); },
    onReconnect: () => { loadConfig({ reason: 'reconnect' }).then(() => loadAlgorithms()); refreshSessions(); },
    onState: (live) => {
      renderControls(live);
      renderConfigControls(live);
      if (state.last && !live) { renderHeader(state.last); renderWall(state.last); }   // live: every frame renders them
    },
  });
  loadConfig().then(() => loadAlgorithms()).then(async () => {
    const r = await api('GET', '/api/status');
    if (r.ok && r.body && !state.last) onFrame(r.body);
    loadView3d();
  });
  startSessions();
}

if (document.readyState === 'loading') document.addEventListener('DOMContentLoaded', start);
else start();
