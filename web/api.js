// api.js — the page's calls to the bench's JSON API. Every call that changes something
// sends Content-Type: application/json (the server refuses it otherwise); errors come
// back as {"error": "..."} and are thrown as Error with that text. A bench shared
// beyond loopback (`serve --token-file`) answers 401 to a change without its bearer
// token: the page then asks for the token once and keeps it for this tab only
// (sessionStorage), so it is never written to disk by the page. A request that gets no
// answer at all tells the header's indicator (health.js), and its error is marked
// `unreachable`; any answer (an error status too) tells it the server is back.

import { noteUnreachable, noteReachable } from './health.js';

const TOKEN_KEY = 'hilbench.token';

async function call(method, path, body, retried = false) {
  const opts = { method, headers: {} };
  if (method !== 'GET') {
    opts.headers['Content-Type'] = 'application/json';
    opts.body = body === undefined ? '{}' : JSON.stringify(body);
    if (method === 'DELETE') delete opts.body;
    const token = sessionStorage.getItem(TOKEN_KEY);
    if (token) opts.headers.Authorization = `Bearer ${token}`;
  }
  let res;
  try {
    res = await fetch(path, opts);
  } catch (err) {
    noteUnreachable();
    const e = new Error(`the bench's server cannot be reached (${err.message})`);
    e.unreachable = true;
    throw e;
  }
  noteReachable();
  if (res.status === 401 && method !== 'GET') {
    // A token refused is forgotten: the next try asks again rather than send it anew.
    sessionStorage.removeItem(TOKEN_KEY);
    const token = retried ? null
      : window.prompt('This bench needs its access token to start, stop or delete runs:');
    if (token) {
      sessionStorage.setItem(TOKEN_KEY, token.trim());
      return call(method, path, body, true);
    }
    if (retried) {
      const err = new Error('The server did not accept that access token; try again to give it anew.');
      err.status = 401;
      throw err;
    }
  }
  let data = null;
  try { data = await res.json(); } catch { /* an empty or non-JSON answer */ }
  if (!res.ok) {
    const err = new Error((data && data.error) || `${res.status} ${res.statusText}`);
    err.status = res.status;
    throw err;
  }
  return data;
}

export const api = {
  health: () => call('GET', '/api/health'),
  scenarios: () => call('GET', '/api/scenarios').then(d => d.scenarios),
  boards: () => call('GET', '/api/boards').then(d => d.boards),
  airframes: () => call('GET', '/api/airframes').then(d => d.airframes),
  gains: () => call('GET', '/api/gains').then(d => d.gains),
  start: req => call('POST', '/api/experiments', req),
  list: params => call('GET', '/api/experiments?' + new URLSearchParams(params)),
  get: id => call('GET', `/api/experiments/${id}`),
  samples: (id, fields, maxPoints = 2000) =>
    call('GET', `/api/experiments/${id}/samples?` +
      new URLSearchParams({ fields: fields.join(','), max_points: String(maxPoints) })),
  stop: id => call('POST', `/api/experiments/${id}/stop`),
  remove: id => call('DELETE', `/api/experiments/${id}`),
  liveUrl: id => `/api/experiments/${id}/live`,
  csvUrl: id => `/api/experiments/${id}/samples.csv`,
  jsonUrl: id => `/api/experiments/${id}/export.json`,
};

// Catalogues change only with a new server build: fetch once per page load.
let catalogue = null;
export function loadCatalogue() {
  if (!catalogue) {
    catalogue = Promise.all([api.scenarios(), api.airframes()])
      .then(([scenarios, airframes]) => ({ scenarios, airframes }));
    catalogue.catch(() => { catalogue = null; });
  }
  return catalogue;
}
