// The page's shared state and constants, imported by every module that needs them (no globals).
// Frames follow docs/design/frames.md: x forward, y right, z down; angles in rad on the wire.

export const KEEP_S = 180;              // history kept in the page (pause, zoom and scroll back over it)
export const WINDOWS_S = [10, 20, 30, 60, 120];
export const DOFS = ['x', 'y', 'z', 'roll', 'pitch', 'yaw'];
export const MODES = ['PARKED', 'ENGAGING', 'ACTIVE', 'PARKING', 'FAULT'];
export const RAD2DEG = 180 / Math.PI;

// Dark mode follows prefers-color-scheme (read once: the charts' canvas colours are set at creation).
export const DARK = !!(window.matchMedia && window.matchMedia('(prefers-color-scheme: dark)').matches);
export const COLORS = {
  car: DARK ? '#e4e7eb' : '#1f2933',
  axis: DARK ? '#bcccdc' : '#1f2933',
  grid: DARK ? '#2f3a46' : '#eceff3',
  platform: '#d64545',
  command: '#2563eb',
  limit: '#8a94a6',
};

export const $ = (id) => document.getElementById(id);

// What the page knows. Each field is written by one module (named after it) and read by others.
export const state = {
  frames: 0,               // stream: frames received
  last: null,              // stream: the newest frame
  lastFrameAt: 0,          // stream: performance.now() of the newest frame
  lastFrameWall: 0,        // stream: wall-clock ms of the newest frame
  tmax: null,              // history: server time of the newest frame
  conn: 'connecting',      // stream: connecting | live | stale | closed: what the page can honestly claim
  everLive: false,
  lostAt: 0,               // stream: wall-clock ms when the stream was lost (closed or silent)
  openedAt: 0,             // stream: performance.now() when the socket last opened
  reconnectAt: 0,          // stream: performance.now() of the next connection attempt
  limiterUntil: 0,         // controls: the limiter banner stays until then
  config: null,            // config: GET /api/config
  active: null,            // controls: active algorithm as last reported by the server
  algorithmPending: false,
  configAlgorithm: null,   // config: the algorithm whose parameters the table shows
  lastMode: null,
  requested: null,         // controls: {what, at} of this page's last engage/park/switch request
  paused: false,           // charts
  windowS: 20,
  view: null,              // charts: {min, max} of the x axis while paused (zoom)
  events: [],              // events: {t (server s), wall (ms), kind, text}
  falseCues: 0,            // history: false-cue onsets seen by this page (any channel)
};

// A few page-wide notifications between modules that must not import each other's internals:
// 'frame' (f), 'config-rendered' (cfg), 'config-applied' (algorithm, changes), 'events' (event),
// 'sessions-listed' (list), 'session-opened' (id).
const listeners = new Map();
export function on(topic, fn) {
  if (!listeners.has(topic)) listeners.set(topic, []);
  listeners.get(topic).push(fn);
}
export function emit(topic, ...args) {
  for (const fn of listeners.get(topic) || []) fn(...args);
}

// A takeover of the vehicle input is shown this long (badge, banner) [s].
export const TAKEOVER_SHOWN_S = 120;
