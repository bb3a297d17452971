// app.js — the page's router: the URL hash names a view (#/start, #/live/ID, #/runs,
// #/run/ID, #/compare/1,2), which is drawn into <main>. A view may return a cleanup
// function (close a live stream, drop charts) that runs before the next view.
import { startHealth } from './health.js';
import { h, errorBox } from './util.js';
import { startView } from './start.js';
import { liveView } from './live.js';
import { runsView } from './runs.js';
import { runView } from './run.js';
import { compareView } from './compare.js';

const views = { start: startView, live: liveView, runs: runsView, run: runView, compare: compareView };
let cleanup = null;

async function route() {
  const [name = 'start', arg = ''] = location.hash.replace(/^#\/?/, '').split('/');
  const view = views[name] ? name : 'start';
  for (const a of document.querySelectorAll('.top nav a')) {
    const v = a.dataset.view;
    a.classList.toggle('active', v === view || (v === 'runs' && view === 'run'));
  }
  if (cleanup) { try { cleanup(); } catch { /* the old view is gone anyway */ } cleanup = null; }
  const main = document.getElementById('view');
  main.replaceChildren();
  main.dataset.view = view;
  try {
    cleanup = (await views[view](main, decodeURIComponent(arg))) || null;
  } catch (err) {
    main.replaceChildren(h('h1', {}, 'Something went wrong'), errorBox(err));
  }
}

window.addEventListener('hashchange', route);
route();
startHealth();
