// compare.js — two or more runs overlaid on the same plots (#/compare/3,5,8), with
// their metrics side by side. Without ids it explains how to pick runs. Each trace says
// which run and airframe it is; a motor's traces also say where that motor sits on
// its airframe, and when the runs' airframes put motor N in different places (motor 1
// is rear-left on paper, front-right on the X525) the chart says so above its traces.
// The motors drawn are those that matter (compareVariablesFor): the stepped motor(s) of
// motor-step runs, all four otherwise. A named run that cannot be loaded (deleted
// meanwhile) is said; with fewer than two loaded nothing is drawn.
import { api, loadCatalogue } from './api.js';
import { h, badge, metricLabel, metricOrder, metricText, errorBox, scrollHint, modeText, noiseText } from './util.js';
import { drawCompare, compareVariablesFor, palette } from './plots.js';

// Why a named run did not load: "#3 no longer exists", or its error.
const whyNot = (id, err) => (err.status === 404 ? `#${id} no longer exists` : `#${id}: ${err.message}`);

export async function compareView(main, arg) {
  // #/compare/1,1 (a hand-made or old link) shows run 1 once: ids deduped, order kept.
  const ids = [...new Set((arg || '').split(',').map(s => s.trim()).filter(s => /^\d+$/.test(s)).map(Number))];
  main.append(h('div', { class: 'titlebar' }, h('h1', {}, 'Compare runs')));
  const canonical = `#/compare/${ids.join(',')}`;
  if (ids.length && location.hash !== canonical && /^#\/compare\//.test(location.hash)) history.replaceState(history.state, '', canonical);
  if (ids.length < 2) {
    main.append(h('div', { class: 'card', id: 'compare-help' }, h('p', {},
      ids.length === 1 ? [`Only run `, h('a', { href: `#/run/${ids[0]}` }, `#${ids[0]}`), ' is named. '] : null,
      'Pick two or more runs in ',
      h('a', { href: '#/runs' }, 'Past runs'), ' (tick their boxes) and press “Compare selected”.')));
    return null;
  }
  const { airframes, scenarios } = await loadCatalogue().catch(() => ({ airframes: [], scenarios: [] }));
  const failed = [];
  const loaded = await Promise.all(ids.map(id => api.get(id).catch(err => { failed.push([id, err]); return null; })));
  let runs = loaded.filter(Boolean).map(run => ({ ...run, frame: airframes.find(a => a.name === run.airframe) }));
  const variables = compareVariablesFor(runs, scenarios);
  const fields = ['t_s', ...variables.map(v => v.field)];
  await Promise.all(runs.map(run => api.samples(run.id, fields, 2000)
    .then(s => { run.cols = s.columns; }, err => { failed.push([run.id, err]); })));
  runs = runs.filter(r => r.cols);
  const notLoaded = failed.sort((a, b) => ids.indexOf(a[0]) - ids.indexOf(b[0])).map(([id, err]) => whyNot(id, err)).join('; ');
  if (runs.length < 2) {
    main.append(h('div', { class: 'card', id: 'compare-help' }, h('p', { class: 'alert warn', id: 'compare-missing' },
      runs.length ? ['Only run ', h('a', { href: `#/run/${runs[0].id}` }, `#${runs[0].id}`), ` could be loaded: ${notLoaded}.`]
        : `None of the named runs could be loaded: ${notLoaded}.`),
    h('p', {}, 'Nothing to compare. Pick two or more runs in ', h('a', { href: '#/runs' }, 'Past runs'),
      ' (tick their boxes) and press “Compare selected”.')));
    return null;
  }
  if (failed.length) main.append(h('p', { class: 'alert warn', id: 'compare-missing' }, `Not compared: ${notLoaded}.`));
  const names = [...new Set(runs.flatMap(r => Object.keys(r.metrics || {})))].sort(metricOrder);
  const table = h('table', { id: 'compare-table' },
    h('thead', {}, h('tr', {}, h('th', {}, ''), runs.map((r, i) => h('th', { class: 'num' },
      h('span', { class: 'swatch', style: undefined }, '■ '), h('a', { href: `#/run/${r.id}` }, `#${r.id}`))))),
    h('tbody', {},
      h('tr', {}, h('td', {}, 'scenario'), runs.map(r => h('td', {}, r.scenario))),
      h('tr', {}, h('td', {}, 'board'), runs.map(r => h('td', {}, r.board))),
      h('tr', {}, h('td', {}, 'airframe'), runs.map(r => h('td', {}, r.airframe))),
      h('tr', { 'data-row': 'mode' }, h('td', {}, 'mode'), runs.map(r => h('td', {}, modeText(r.mode)))),
      h('tr', { 'data-row': 'noise' }, h('td', {}, 'sensor noise'), runs.map(r => h('td', {}, noiseText(r)))),
      h('tr', {}, h('td', {}, 'status'), runs.map(r => h('td', {}, badge(r.status)))),
      names.map(m => h('tr', {}, h('td', {}, metricLabel(m)),
        runs.map(r => h('td', { class: 'num' }, metricText(m, r.metrics?.[m], r.scenario)))))));
  // Colour each run's header like its line.
  table.querySelectorAll('thead .swatch').forEach((el, i) => { el.style.color = palette[i % palette.length]; });
  const plotsEl = h('div', { class: 'grid plots', id: 'compare-plots' });
  // On a phone the table is wider than its card: the runs table's sideways-scroll line.
  const wrap = h('div', { class: 'table-wrap' }, table);
  const hint = scrollHint(wrap, 'compare-scroll-hint');
  main.append(h('div', { class: 'card' }, hint.el, wrap), plotsEl);
  hint.update();
  const charts = drawCompare(plotsEl, runs, variables);
  return () => { hint.disconnect(); charts.forEach(c => c.destroy()); };
}
