// app.js — the page's router: the URL hash names a view (#/start, #/live/ID, #/runs,
// #/run/ID, #/compare/1,2; #/runs?status=done keeps Past runs' filters), which is drawn into <main>. A view may return a cleanup
// function (close a live stream, stop a poll, drop charts) that runs before the next
// view, or as soon as it resolves when the route changed while it loaded. A cleanup
// with a reroute() method follows a new hash of its own view itself (Past runs: Back
// and Forward through its filters and pages).
import { startHealth } from './health.js';
import { h, errorBox } from './util.js';
import { startView } from './start.js';
import { liveView } from './live.js';
import { runsView } from './runs.js';
import { runView } from './run.js';
import { compareView } from './compare.js';

const views = { start: startView, live: liveView, runs: runsView, run: runView, compare: compareView };
// Each route is one generation: a view still loading when the user moved on (its data
// came late) is cleaned up the moment it resolves and never drawn, so no poller or
// live stream outlives its view and no view draws into another's page. Each view
// draws into its own pane, which leaves the page when the route changes.
let generation = 0;
let cleanup = null;
let shown = null; // the view drawn now

function runCleanup(fn) {
  try { if (fn) fn(); } catch { /* the old view is gone anyway */ }
}

async function route() {
  const gen = ++generation;
  // A view's own state may follow a '?' (#/runs?status=done&page=2): the view reads it.
  const [name = 'start', arg = ''] = location.hash.replace(/^#\/?/, '').split('?')[0].split('/');
  const view = views[name] ? name : 'start';
  for (const a of document.querySelectorAll('.top nav a')) {
    const v = a.dataset.view;
    a.classList.toggle('active', v === view || (v === 'runs' && view === 'run'));
  }
  // The same view at a new hash (Back or Forward within Past runs): a view that can
  // follow its own URL (its cleanup's reroute) does so rather than being drawn anew.
  if (view === shown && cleanup && typeof cleanup.reroute === 'function' && cleanup.reroute()) return;
  shown = view;
  runCleanup(cleanup);
  cleanup = null;
  const main = document.getElementById('view');
  const pane = h('div', { class: 'view-pane' });
  main.replaceChildren(pane);
  main.dataset.view = view;
  let done = null, failed = null;
  try {
    done = (await views[view](pane, decodeURIComponent(arg))) || null;
  } catch (err) {
    failed = err;
  }
  if (gen !== generation) { runCleanup(done); return; } // moved on meanwhile
  cleanup = done;
  if (failed) pane.replaceChildren(h('h1', {}, 'Something went wrong'), errorBox(failed));
}

window.addEventListener('hashchange', route);
route();
startHealth();
