// health.js — the header's server indicator. It asks /api/health every 10 s while the
// server answers and every 3 s while it does not, and at once when any other request
// of the page (api.js, the live stream) fails to reach the server, so a student sees
// "server unreachable" within seconds, on a phone too. The check is a plain fetch, not
// api.js, which reports its own network failures here. Any answer the page gets
// (api.js, the live stream opening again) says at once that the server is back: the
// indicator turns green and the notes that said the server could not be reached
// (errorBox of an `unreachable` error) leave the page, without waiting for the next
// check.

const UP_EVERY_MS = 10000;
const DOWN_EVERY_MS = 3000;
let timer = null, inFlight = false, down = false, lastVersion = '';
const listeners = new Set();

function show(up, version) {
  const el = document.getElementById('health');
  if (!el) return;
  const label = up ? (version ? `server ${version}` : 'server answers') : 'server unreachable';
  el.replaceChildren(
    Object.assign(document.createElement('span'), { className: 'dot', ariaHidden: 'true' }),
    Object.assign(document.createElement('span'), { className: 'label', textContent: label }));
  el.title = up ? `the bench's server answers (${version})` : 'the bench\'s server does not answer; the page retries';
  el.classList.toggle('down', !up);
  el.setAttribute('role', 'status');
}

function schedule() {
  clearTimeout(timer);
  timer = setTimeout(checkHealth, down ? DOWN_EVERY_MS : UP_EVERY_MS);
}

export async function checkHealth() {
  if (inFlight) return;
  inFlight = true;
  let up = false, version = '';
  try {
    const res = await fetch('/api/health', { cache: 'no-store' });
    const data = await res.json();
    up = res.ok && data.ok === true;
    version = data.version || '';
  } catch { /* unreachable, or not the bench answering */ }
  inFlight = false;
  if (up) lastVersion = version;
  setUp(up, version);
}

function setUp(up, version) {
  const changed = up === down;
  down = !up;
  show(up, version);
  if (up) for (const el of document.querySelectorAll('.alert.unreachable')) el.remove();
  if (changed) for (const f of listeners) f(up);
  schedule();
}

// A request got an answer (any status): the server is reachable now.
export function noteReachable() {
  if (down) setUp(true, lastVersion);
}

// A request failed before any answer came (the server or the network is gone).
export function noteUnreachable() {
  if (!down) checkHealth();
}

// f(up) on every change between reachable and unreachable.
export function onHealthChange(f) {
  listeners.add(f);
  return () => listeners.delete(f);
}

export function startHealth() {
  checkHealth();
  window.addEventListener('online', checkHealth);
  document.addEventListener('visibilitychange', () => { if (!document.hidden) checkHealth(); });
}
