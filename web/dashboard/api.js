// The HTTP API (docs/reference/http-api.md) and the page's transient messages.
import { $ } from './state.js';

function authHeaders() {
  let token = null;
  try { token = window.localStorage.getItem('otolithToken'); } catch (e) { token = null; }
  return token ? { Authorization: 'Bearer ' + token } : {};
}

// Resolves to {ok, status, body}; never rejects (a network error becomes status 0).
export async function api(method, path, body) {
  const init = { method: method, headers: { Accept: 'application/json' }, cache: 'no-store' };
  if (method !== 'GET') Object.assign(init.headers, authHeaders());
  if (body !== undefined) {
    init.headers['Content-Type'] = 'application/json';
    init.body = JSON.stringify(body);
  }
  let response;
  // 429: an algorithm switch is blending or has just happened (one at a time); the request
  // changed nothing, so it is sent again after Retry-After, a few times at most.
  for (let attempt = 0; ; attempt++) {
    try {
      response = await fetch(path, init);
    } catch (e) {
      return { ok: false, status: 0, body: { error: 'server unreachable (' + e.message + ')' } };
    }
    if (response.status !== 429 || method === 'GET' || attempt >= 4) break;
    const wait = Math.min(5, Math.max(0.2, Number(response.headers.get('Retry-After')) || 1));
    await response.text().catch(() => '');
    await new Promise((resolve) => setTimeout(resolve, wait * 1000));
  }
  let parsed = null;
  const text = await response.text().catch(() => '');
  try { parsed = text ? JSON.parse(text) : null; } catch (e) { parsed = { error: text }; }
  if (!response.ok && !(parsed && parsed.error)) {
    parsed = { error: 'HTTP ' + response.status + (text ? ': ' + text : '') };
  }
  return { ok: response.ok, status: response.status, body: parsed };
}

export function errorText(result) {
  const b = result.body || {};
  let s = b.error || ('HTTP ' + result.status);
  if (b.field && s.indexOf(b.field) < 0) s = b.field + ': ' + s;
  return s;
}

let messageTimer = 0;
export function showMessage(text, kind) {
  const el = $('message');
  el.textContent = text;
  el.className = 'message message-' + (kind || 'info');
  el.hidden = false;
  clearTimeout(messageTimer);
  messageTimer = setTimeout(() => { el.hidden = true; }, kind === 'error' ? 12000 : 4000);
}

// A message next to a control (#id), e.g. the configuration file's.
export function inlineMessage(id, text, kind) {
  const el = $(id);
  el.textContent = text;
  el.className = 'inline-message ' + (kind ? 'message-' + kind : '');
}
