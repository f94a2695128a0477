// A read-only view of the page's state for the browser console and the browser tests
// (window.otolith). No module of the page reads it: they import what they use.
import { state } from './state.js';
import { buf } from './history.js';
import { charts } from './charts.js';
import { sessionCharts } from './sessions.js';
import { replayState } from './timeline.js';

export function exposeForInspection() {
  const extra = { buf: buf, charts: charts, sessionCharts: sessionCharts, get replay() { return replayState(); } };
  const view = new Proxy({}, {
    get: (target, key) => (key in extra ? extra[key] : state[key]),
    set: () => false,
    has: (target, key) => key in extra || key in state,
  });
  Object.defineProperty(window, 'otolith', { value: view });
  Object.defineProperty(window, 'otolithFrames', { get: () => state.frames });
}
