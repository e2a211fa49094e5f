// The documented service API (GET /openapi.json), nothing private. The bearer token, when
// the service has one, comes in the page's URL fragment (#token=...) and is kept for the tab.
const fromHash = new URLSearchParams(location.hash.slice(1)).get('token');
if (fromHash) { sessionStorage.setItem('laban-token', fromHash); history.replaceState(null, '', location.pathname + location.search); }
const token = () => sessionStorage.getItem('laban-token');

export function headers(extra = {}) {
  const h = { ...extra };
  if (token()) h['Authorization'] = `Bearer ${token()}`;
  return h;
}

export class ApiError extends Error {
  constructor(status, body) {
    super(body?.error?.message || `HTTP ${status}`);
    this.status = status; this.body = body;
  }
}

// A service started with a token answers 401 without it: ask once, keep it for the tab.
export function askToken() {
  const t = window.prompt('This laban service needs its access token (laban serve --token-file):');
  if (t) sessionStorage.setItem('laban-token', t.trim());
  return Boolean(t);
}

async function call(method, path, body, retried = false) {
  const used = token();
  const init = { method, headers: headers(body === undefined ? {} : { 'Content-Type': 'application/json' }) };
  if (body !== undefined) init.body = JSON.stringify(body);
  const r = await fetch(path, init);
  // several calls may meet the 401 at once: only the first asks, the others retry with its answer
  if (r.status === 401 && !retried && (token() !== used || askToken())) return call(method, path, body, true);
  const type = r.headers.get('content-type') || '';
  const data = type.includes('json') ? await r.json() : await r.text();
  if (!r.ok) throw new ApiError(r.status, data);
  return data;
}

export const api = {
  lint: (text, filename) => call('POST', '/v1/lint', { text, filename }),
  format: (text) => call('POST', '/v1/format', { text }),
  staff: (text) => call('POST', '/v1/staff', { text }),
  compile: (req) => call('POST', '/v1/compile', req),
  gesture: (req) => call('POST', '/v1/gesture', req),
  speech: (req) => call('POST', '/v1/speech', req),
  gestures: () => call('GET', '/v1/gestures'),
  gestureSource: (name) => call('GET', `/v1/gestures/${encodeURIComponent(name)}`),
  robots: () => call('GET', '/v1/robots'),
  workspace: () => call('GET', '/v1/workspace'),
  readFile: (path) => call('GET', `/v1/workspace/files/${path.split('/').map(encodeURIComponent).join('/')}`),
  saveFile: (path, text) => call('PUT', `/v1/workspace/files/${path.split('/').map(encodeURIComponent).join('/')}`, { text }),
  openapi: () => call('GET', '/openapi.json'),
};
