// run.js — one run's page: what it was (scenario, board, airframe, mode, rate, seed,
// times), its parameters, provenance and metrics, its events (the board's messages,
// warnings, status changes with their reasons), its plots, and CSV / JSON downloads.
import { api, loadCatalogue } from './api.js';
import { h, badge, fmtNum, fmtTime, metricLabel, metricOrder, metricText, confirmDialog, errorBox, eventList, modeText, noiseText } from './util.js';
import { RunPlots, runFields, showsStepRate } from './plots.js';
import { forgetRun, selectForCompare } from './runs.js';

function kv(rows) {
  return h('table', { class: 'kv' }, h('tbody', {}, rows.map(([k, v]) => h('tr', {}, h('td', {}, k), h('td', {}, v)))));
}

// While the run is queued or running its page is read again this often: the status,
// the metrics, Delete and the plots follow the run until it ends.
const ACTIVE_POLL_MS = 2000;
const active = run => run.status === 'queued' || run.status === 'running';

// #/run/ (no id), #/run/abc, or a run that does not exist: said so, with the way on.
function noSuchRun(main, id, err) {
  main.append(h('div', { class: 'titlebar' }, h('h1', {}, 'No such run')),
    h('div', { class: 'card', id: 'no-such-run' }, h('p', {},
      id ? (err ? `There is no run #${id}${err.status === 404 ? ' (it may have been deleted)' : `: ${err.message}`}. ` : `“${id}” is not a run number. `)
        : 'No run is named in this address. ',
      'Pick one in ', h('a', { href: '#/runs' }, 'Past runs'), '.')));
  return null;
}

export async function runView(main, id) {
  if (!/^\d+$/.test(id || '')) return noSuchRun(main, id);
  let first;
  try {
    first = await Promise.all([api.get(id), loadCatalogue()]);
  } catch (err) {
    if (err.status === 404 || err.status === 400) return noSuchRun(main, id, err);
    throw err;
  }
  const [run0, { airframes }] = first;
  let shown = await drawRun(main, run0, airframes);
  let gone = false, timer = null;
  // Read again while it runs: a new status (it ended, it started) draws the page anew
  // (metrics, events, Delete), keeping the scroll; otherwise the plots take the rows
  // stored since.
  const poll = async () => {
    try {
      const cur = await api.get(run0.id);
      if (gone) return;
      if (cur.status !== shown.run.status) {
        const y = window.scrollY;
        shown.destroy();
        main.replaceChildren();
        shown = await drawRun(main, cur, airframes);
        if (gone) { shown.destroy(); return; }
        window.scrollTo(0, y);
      } else if (cur.samples !== shown.run.samples) {
        shown.run = cur;
        await shown.redrawPlots();
      }
    } catch { /* the next look tries again */ }
    if (!gone && active(shown.run)) timer = setTimeout(poll, ACTIVE_POLL_MS);
  };
  if (active(run0)) timer = setTimeout(poll, ACTIVE_POLL_MS);
  return () => { gone = true; clearTimeout(timer); shown.destroy(); };
}

// The page of one run into main: {run, redrawPlots(), destroy()}.
async function drawRun(main, run, airframes) {
  const airframe = airframes.find(a => a.name === run.airframe);
  const errors = h('div');
  const del = h('button', { class: 'btn danger', id: 'delete-run',
    disabled: run.status === 'running' || run.status === 'queued' }, 'Delete');
  del.addEventListener('click', async () => {
    if (!(await confirmDialog(`Delete run #${run.id} and all its samples? This cannot be undone.`, 'Delete'))) return;
    try { await api.remove(run.id); forgetRun(run.id); location.hash = '#/runs'; } catch (err) { errors.replaceChildren(errorBox(err)); }
  });
  // Compare…: Past runs opens with this run already selected; the student picks the rest.
  const compareLink = h('a', { class: 'btn', href: '#/runs', id: 'compare-this',
    title: 'compare this run with others: it is selected in Past runs, pick the others there' }, 'Compare…');
  compareLink.addEventListener('click', () => selectForCompare(run));
  const live = run.status === 'running' || run.status === 'queued'
    ? h('a', { class: 'btn', href: `#/live/${run.id}` }, 'Watch live') : null;

  const summary = kv([
    ['status', h('span', {}, badge(run.status), run.reason ? ` ${run.reason}` : '')],
    ['scenario', run.scenario], ['board', run.board], ['airframe', run.airframe],
    ['mode', modeText(run.mode)], ['rate', `${fmtNum(run.rate_hz)} steps/s`],
    ['duration', `${fmtNum(run.duration_s)} s`], ['seed', String(run.seed)],
    ['sensor noise', noiseText(run)],
    ['propellers off', run.props_off ? 'confirmed' : 'not asked'],
    ['samples', fmtNum(run.samples)],
    ['created', fmtTime(run.created_at)], ['started', fmtTime(run.started_at)],
    ['finished', fmtTime(run.finished_at)],
  ]);
  const metrics = Object.entries(run.metrics || {}).sort((a, b) => metricOrder(a[0], b[0]));
  const metricsEl = metrics.length
    ? kv(metrics.map(([k, v]) => [metricLabel(k), h('span', { class: 'num' }, metricText(k, v, run.scenario))]))
    : h('p', { class: 'muted' }, 'No metrics (yet).');
  const params = Object.entries(run.params || {});
  const paramsEl = params.length ? kv(params.map(([k, v]) => [k, fmtNum(v, 6)]))
    : h('p', { class: 'muted' }, 'Scenario defaults.');
  const prov = run.provenance || {};
  const events = run.events || [];
  const eventsEl = h('div', { class: 'card', id: 'events' },
    h('h2', {}, 'Events ', h('span', { class: 'muted' }, `(${events.length})`)),
    events.length ? eventList(events, 'run-events') : h('p', { class: 'muted' }, 'No events stored.'));

  const plotsEl = h('div', { class: 'grid plots' });
  main.append(
    h('div', { class: 'titlebar' }, h('h1', {}, `Run #${run.id}`), badge(run.status),
      h('span', { class: 'muted' }, `${run.scenario} on ${run.board}`), h('span', { class: 'spacer' }),
      live,
      h('a', { class: 'btn', href: api.csvUrl(run.id), download: `hilbench-${run.id}.csv`, id: 'download-csv' }, '⬇ CSV'),
      h('a', { class: 'btn', href: api.jsonUrl(run.id), download: `hilbench-${run.id}.json`, id: 'download-json' }, '⬇ JSON'),
      compareLink,
      del),
    errors,
    h('div', { class: 'grid two' },
      h('div', {}, h('div', { class: 'card' }, h('h2', {}, 'Run'), summary), eventsEl),
      h('div', {},
        h('div', { class: 'card', id: 'metrics' }, h('h2', {}, 'Metrics'), metricsEl),
        h('div', { class: 'card' }, h('h2', {}, 'Parameters'), paramsEl),
        h('div', { class: 'card' }, h('details', {}, h('summary', {}, 'Provenance'),
          h('pre', {}, JSON.stringify(prov, null, 2)))))),
    plotsEl);

  const plots = new RunPlots(plotsEl, airframe, run.rate_hz || 250, { stepRate: showsStepRate(run) });
  const redrawPlots = async () => {
    try {
      const res = await api.samples(run.id, runFields, 2000);
      plots.draw(res.columns);
    } catch (err) { errors.replaceChildren(errorBox(err)); }
  };
  await redrawPlots();
  return { run, redrawPlots, destroy: () => plots.destroy() };
}
