// compare.js — two or more runs overlaid on the same plots (#/compare/3,5,8), with
// their metrics side by side. Without ids it explains how to pick runs. Each trace says
// which run and airframe it is; a motor's traces also say where that motor sits on
// its airframe, and when the runs' airframes put motor N in different places (motor 1
// is rear-left on paper, front-right on the X525) the chart says so above its traces.
import { api, loadCatalogue } from './api.js';
import { h, badge, metricLabel, metricOrder, metricText, errorBox, motorLabel } from './util.js';
import { drawCompare, compareVariables, palette } from './plots.js';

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
  const fields = ['t_s', ...compareVariables.map(v => v.field)];
  const runs = [];
  const errors = h('div');
  const { airframes } = await loadCatalogue().catch(() => ({ airframes: [] }));
  main.append(errors);
  for (const id of ids) {
    try {
      const [run, s] = await Promise.all([api.get(id), api.samples(id, fields, 2000)]);
      runs.push({ ...run, cols: s.columns, frame: airframes.find(a => a.name === run.airframe) });
    } catch (err) { errors.append(errorBox(new Error(`run #${id}: ${err.message}`))); }
  }
  const names = [...new Set(runs.flatMap(r => Object.keys(r.metrics || {})))].sort(metricOrder);
  const table = h('table', { id: 'compare-table' },
    h('thead', {}, h('tr', {}, h('th', {}, ''), runs.map((r, i) => h('th', { class: 'num' },
      h('span', { class: 'swatch', style: undefined }, '■ '), h('a', { href: `#/run/${r.id}` }, `#${r.id}`))))),
    h('tbody', {},
      h('tr', {}, h('td', {}, 'scenario'), runs.map(r => h('td', {}, r.scenario))),
      h('tr', {}, h('td', {}, 'board'), runs.map(r => h('td', {}, r.board))),
      h('tr', {}, h('td', {}, 'airframe'), runs.map(r => h('td', {}, r.airframe))),
      h('tr', {}, h('td', {}, 'status'), runs.map(r => h('td', {}, badge(r.status)))),
      names.map(m => h('tr', {}, h('td', {}, metricLabel(m)),
        runs.map(r => h('td', { class: 'num' }, metricText(m, r.metrics?.[m], r.scenario)))))));
  // Colour each run's header like its line.
  table.querySelectorAll('thead .swatch').forEach((el, i) => { el.style.color = palette[i % palette.length]; });
  const plotsEl = h('div', { class: 'grid plots', id: 'compare-plots' });
  main.append(h('div', { class: 'card' }, h('div', { class: 'table-wrap' }, table)), plotsEl);
  const charts = drawCompare(plotsEl, runs, compareVariables);
  return () => charts.forEach(c => c.destroy());
}
