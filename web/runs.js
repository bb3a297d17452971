// runs.js — Past runs: a table of experiments with filters (scenario, status, board,
// dates, a metric threshold), sorting by any column (by mouse or keyboard), paging, delete (after asking), and
// a selection to compare. The From / Until dates are days in the student's time zone:
// they go to the server as that day's first and last instants, since the server reads
// a bare date as a UTC day. Filters, sort and page are kept in the URL
// (#/runs?status=done&sort=rms_error&order=asc&page=2), so a reload or a bookmark shows
// the same list; #/runs alone, from another view, shows the list as it was last left in
// this tab. Each change the student makes (a filter applied, Clear, a sort, a page, the
// page size) is a new history entry, so Back and Forward step through them: the view
// reads the list's state from the URL again and asks for it, without being drawn anew.
// The board filter suggests the boards the server lists and those seen in the table.
//
// The selection to compare is kept across filters and pages (a student filters to find
// the second run after ticking the first): a line above the table lists every selected
// run, says how many of them the table does not show now, lets any be dropped, and
// "Compare selected (N)" compares exactly those N. "Compare…" on a run's page selects
// that run (selectForCompare) before it opens this view.
import { api, loadCatalogue } from './api.js';
import { onHealthChange } from './health.js';
import { h, badge, fmtNum, fmtTime, confirmDialog, errorBox, metricLabel, metricText, scrollHint, unreadable } from './util.js';

const PAGE_SIZES = [10, 25, 50, 100];
const STATUSES = ['queued', 'running', 'done', 'aborted', 'failed', 'interrupted'];
// While a row shown is queued or running, the list is read again this often (its
// status, metrics and Delete change when the run ends); not while none is.
const ACTIVE_POLL_MS = 3000;
const DEFAULTS = { sort: 'id', order: 'desc', limit: 25 };
const state = { filters: {}, ...DEFAULTS, offset: 0, selected: new Set() };
const selectedInfo = new Map(); // id -> its scenario, for naming a run the table does not show
const FILTER_KEYS = ['scenario', 'status', 'board', 'since', 'until', 'metric', 'min', 'max'];
const boardsSeen = new Set(); // every board a list answer named, in this tab

// 'YYYY-MM-DD' (a local day) -> the ISO instant it starts at, or (end) its last millisecond.
function dayBound(date, end) {
  const t = new Date(`${date}T00:00`); // no offset: local time
  if (Number.isNaN(t.getTime())) return date; // let the server say what is wrong with it
  if (end) t.setDate(t.getDate() + 1);
  return new Date(t.getTime() - (end ? 1 : 0)).toISOString();
}

// A run deleted elsewhere (its own page) leaves the compare selection too.
export function forgetRun(id) { state.selected.delete(Number(id)); selectedInfo.delete(Number(id)); }

// A run's page "Compare…": that run is selected when Past runs opens.
export function selectForCompare(run) {
  state.selected.add(Number(run.id));
  selectedInfo.set(Number(run.id), run.scenario);
}

const columns = [
  { key: 'id', label: '#', sort: 'id', cell: e => h('a', { href: `#/run/${e.id}` }, `#${e.id}`) },
  { key: 'scenario', label: 'scenario', sort: 'scenario', cell: e => e.scenario },
  { key: 'board', label: 'board', sort: 'board', cell: e => e.board },
  { key: 'airframe', label: 'airframe', sort: 'airframe', cell: e => e.airframe },
  { key: 'status', label: 'status', sort: 'status', cell: e => badge(e.status) },
  { key: 'created_at', label: 'created', sort: 'created_at', cell: e => fmtTime(e.created_at) },
  { key: 'duration_s', label: 'duration (s)', sort: 'duration_s', num: true, cell: e => fmtNum(e.duration_s) },
  { key: 'overshoot_pct', label: 'overshoot (%)', sort: 'overshoot_pct', num: true, cell: e => fmtNum(e.metrics?.overshoot_pct) },
  { key: 'rise_time_s', label: 'rise (s)', sort: 'rise_time_s', num: true, cell: e => fmtNum(e.metrics?.rise_time_s) },
  { key: 'rms_error', label: 'rms error', sort: 'rms_error', num: true, cell: e => metricText('rms_error', e.metrics?.rms_error, e.scenario, 3) },
];

const metricNames = ['overshoot_pct', 'rise_time_s', 'settling_time_s', 'steady_state_error',
  'step_error', 'rms_error', 'link_rate_hz', 'latency_p99_ms', 'jitter_p99_us', 'frames_lost', 'wall_s'];

// The list's state from the URL's query (#/runs?...), when it has one: what a reload or
// a bookmark asks for. A value the page does not know (a sort, a page size) is left at
// its default; the filters go to the server, which says what is wrong with one.
// bare: what #/runs without a query means: the list as last left (false, from another
// view) or the defaults (true: a Back or Forward within Past runs to such an entry).
function readHash(bare = false) {
  const at = location.hash.indexOf('?');
  if (at < 0 && !bare) return;
  const q = new URLSearchParams(at < 0 ? '' : location.hash.slice(at + 1));
  // Emptied in place: the view holds this object.
  for (const k of Object.keys(state.filters)) delete state.filters[k];
  for (const k of FILTER_KEYS) if (q.get(k)) state.filters[k] = q.get(k);
  const sorts = new Set([...columns.map(c => c.sort), ...metricNames]);
  state.sort = sorts.has(q.get('sort')) ? q.get('sort') : DEFAULTS.sort;
  state.order = q.get('order') === 'asc' || q.get('order') === 'desc' ? q.get('order') : DEFAULTS.order;
  const per = Number(q.get('per'));
  state.limit = PAGE_SIZES.includes(per) ? per : DEFAULTS.limit;
  const page = Number(q.get('page'));
  state.offset = Number.isInteger(page) && page > 1 ? (page - 1) * state.limit : 0;
}

// The state into the URL (only what differs from the defaults), without a hashchange
// (which would route anew): a change the student made is a new history entry (push),
// anything else (the view drawn, a page corrected) rewrites the current one. Only while
// Past runs is shown.
function writeHash(push = false) {
  if (!/^#\/runs(\?|$)/.test(location.hash)) return;
  const q = new URLSearchParams();
  for (const k of FILTER_KEYS) if (state.filters[k] !== undefined && state.filters[k] !== '') q.set(k, state.filters[k]);
  if (state.sort !== DEFAULTS.sort || state.order !== DEFAULTS.order) { q.set('sort', state.sort); q.set('order', state.order); }
  if (state.limit !== DEFAULTS.limit) q.set('per', String(state.limit));
  if (state.offset > 0) q.set('page', String(Math.floor(state.offset / state.limit) + 1));
  const hash = `#/runs${[...q].length ? `?${q}` : ''}`;
  // The header's "Past runs" link leads to the list as last left (also from Past runs
  // itself, where a bare #/runs would be the defaults: the entry Back returns to).
  document.querySelector('.top nav a[data-view="runs"]')?.setAttribute('href', hash);
  if (location.hash === hash) return;
  if (push) history.pushState(null, '', hash);
  else history.replaceState(history.state, '', hash);
}

function input(attrs) { return h('input', attrs); }
function field(label, el) { return h('div', { class: 'field' }, h('label', { for: el.id }, label), el); }

export async function runsView(main) {
  const [{ scenarios }, listed] = await Promise.all([loadCatalogue(), api.boards().catch(() => [])]);
  readHash();
  const f = state.filters;
  const knownBoards = () => [...new Set([...listed.map(b => b.spec), ...boardsSeen])].sort();
  const scenarioSel = h('select', { id: 'flt-scenario' }, h('option', { value: '' }, 'any'),
    scenarios.map(s => h('option', { value: s.name, selected: f.scenario === s.name }, s.name)));
  const statusSel = h('select', { id: 'flt-status' }, h('option', { value: '' }, 'any'),
    STATUSES.map(s => h('option', { value: s, selected: f.status === s }, s)));
  // A list of statuses (status=done,aborted, from a link or the Live view's query) is
  // an option of its own, shown as what it filters and kept when another filter
  // changes; it stays in the list for this view.
  const statusOption = v => {
    if (!v || [...statusSel.options].some(o => o.value === v)) return;
    statusSel.append(h('option', { value: v, 'data-list': 'true' }, v.split(',').map(x => x.trim()).join(' or ')));
  };
  statusOption(f.status);
  statusSel.value = f.status || '';
  // Board names are matched exactly: the list suggests them as one types.
  const boardList = h('datalist', { id: 'flt-board-list' });
  const fillBoards = () => boardList.replaceChildren(...knownBoards().map(b => h('option', { value: b })));
  fillBoards();
  const board = input({ id: 'flt-board', type: 'text', placeholder: 'any', value: f.board || '',
    list: 'flt-board-list', autocomplete: 'off', spellcheck: 'false' });
  const since = input({ id: 'flt-since', type: 'date', value: f.since || '' });
  const until = input({ id: 'flt-until', type: 'date', value: f.until || '' });
  const metricSel = h('select', { id: 'flt-metric' }, h('option', { value: '' }, '—'),
    metricNames.map(m => h('option', { value: m, selected: f.metric === m }, metricLabel(m))));
  const mmin = input({ id: 'flt-min', type: 'number', step: 'any', placeholder: 'min', value: f.min ?? '' });
  const mmax = input({ id: 'flt-max', type: 'number', step: 'any', placeholder: 'max', value: f.max ?? '' });
  const errors = h('div');
  const tableEl = h('div', { class: 'table-wrap' });
  // On a narrow screen (a phone) the table is wider than its card and scrolls sideways:
  // a line above it says so while columns are hidden to the right.
  const hint = scrollHint(tableEl, 'runs-scroll-hint');
  const pager = h('div', { class: 'pager' });
  const pageSize = h('select', { id: 'page-size', 'aria-label': 'runs per page' },
    PAGE_SIZES.map(n => h('option', { value: n, selected: n === state.limit }, `${n} per page`)));
  pageSize.addEventListener('change', () => { state.limit = Number(pageSize.value); state.offset = 0; change(); });
  const compareBtn = h('button', { class: 'btn primary', id: 'compare-selected', disabled: true }, 'Compare selected');

  const filterInputs = [scenarioSel, statusSel, board, since, until, metricSel, mmin, mmax];
  const clearMarks = () => { for (const el of filterInputs) el.removeAttribute('aria-invalid'); };
  const readFilters = () => {
    clearMarks();
    // A bound the browser could not read ("1e", half a date) would be sent as no bound.
    const bad = unreadable([since, until, mmin, mmax]);
    if (bad) {
      errors.replaceChildren(errorBox(new Error(bad.message.replace('Nothing was sent', 'The filters were not applied'))));
      for (const el of bad.inputs) el.setAttribute('aria-invalid', 'true');
      bad.inputs[0].focus();
      return;
    }
    Object.assign(f, { scenario: scenarioSel.value, status: statusSel.value, board: board.value.trim(),
      since: since.value, until: until.value, metric: metricSel.value, min: mmin.value, max: mmax.value });
    state.offset = 0;
    change();
  };
  // novalidate: a bound the browser cannot read is said by readFilters, in words.
  const filterForm = h('form', { class: 'card', id: 'filters', novalidate: true },
    h('div', { class: 'form' }, field('Scenario', scenarioSel), field('Status', statusSel),
      h('div', { class: 'field' }, h('label', { for: board.id }, 'Board'), board, boardList), field('From', since), field('Until', until),
      field('Metric', metricSel), field('Metric at least', mmin), field('Metric at most', mmax)),
    h('div', { class: 'actions' }, h('button', { class: 'btn', type: 'submit' }, 'Apply filters'),
      h('button', { class: 'btn', type: 'reset' }, 'Clear')));
  filterForm.addEventListener('submit', ev => { ev.preventDefault(); readFilters(); });
  // Clear empties every filter: a form reset would go back to the filters the view was
  // drawn with (its controls' initial values), not to none.
  filterForm.addEventListener('reset', ev => {
    ev.preventDefault();
    for (const el of filterInputs) el.value = '';
    readFilters();
  });
  for (const el of [scenarioSel, statusSel, metricSel]) el.addEventListener('change', readFilters);

  compareBtn.addEventListener('click', async () => {
    compareBtn.disabled = true;
    await dropGone();
    updateCompare();
    if (state.selected.size >= 2) location.hash = `#/compare/${selectedIds().join(',')}`;
  });
  const selectedIds = () => [...state.selected].sort((a, b) => a - b);
  const selectionEl = h('div', { class: 'selection', id: 'runs-selection', 'aria-live': 'polite', hidden: true });
  let shownIds = new Set(); // the rows of the table now
  // A selected run the table does not show may have been deleted elsewhere (another
  // student, another tab): each is asked for (GET /api/experiments/ID) and one that is
  // gone (404) leaves the selection, said in a note. Other failures leave it selected.
  const goneNote = h('p', { class: 'alert warn', id: 'runs-selection-gone', hidden: true });
  const dropGone = async () => {
    const hidden = selectedIds().filter(id => !shownIds.has(id));
    const gone = [];
    await Promise.all(hidden.map(id => api.get(id).catch(err => { if (err.status === 404) gone.push(id); })));
    if (!gone.length) return;
    gone.sort((a, b) => a - b).forEach(forgetRun);
    goneNote.textContent = `${gone.length === 1 ? 'Run' : 'Runs'} ${gone.map(id => `#${id}`).join(', ')} no longer ` +
      `${gone.length === 1 ? 'exists' : 'exist'} (deleted elsewhere): dropped from the selection.`;
    goneNote.hidden = false;
    syncBoxes();
    updateCompare();
  };
  const updateCompare = () => {
    const ids = selectedIds();
    const hidden = ids.filter(id => !shownIds.has(id));
    compareBtn.disabled = ids.length < 2;
    compareBtn.textContent = `Compare selected (${ids.length})`;
    selectionEl.hidden = !ids.length;
    if (!ids.length) { selectionEl.replaceChildren(); return; }
    const clear = h('button', { class: 'btn small', type: 'button', id: 'runs-selection-clear' }, 'Clear selection');
    clear.addEventListener('click', () => { state.selected.clear(); selectedInfo.clear(); syncBoxes(); updateCompare(); });
    selectionEl.replaceChildren(
      h('span', { id: 'runs-selected-count' }, `${ids.length} selected`,
        hidden.length ? ` (${hidden.length} not in the table: hidden by the filters or on another page)` : ''),
      ...ids.map(id => {
        const drop = h('button', { type: 'button', title: `unselect run ${id}`, 'aria-label': `unselect run ${id}` }, '×');
        drop.addEventListener('click', () => { forgetRun(id); syncBoxes(); updateCompare(); });
        return h('span', { class: `chip${shownIds.has(id) ? '' : ' hidden-row'}`, 'data-id': id },
          `#${id}${selectedInfo.get(id) ? ` ${selectedInfo.get(id)}` : ''}`, drop);
      }),
      clear);
  };
  const syncBoxes = () => {
    for (const tr of tableEl.querySelectorAll('#runs-table tbody tr')) {
      const box = tr.querySelector('input[type=checkbox]');
      if (box) box.checked = state.selected.has(Number(tr.dataset.id));
    }
  };

  let focusSort = null; // the header sorted from the keyboard: focused again once drawn

  async function remove(e) {
    if (!(await confirmDialog(`Delete run #${e.id} (${e.scenario}) and all its samples? This cannot be undone.`, 'Delete'))) return;
    try {
      await api.remove(e.id);
      forgetRun(e.id);
      load();
    } catch (err) { errors.replaceChildren(errorBox(err)); }
  }

  function render(res) {
    // The last rows of the last page deleted (here or elsewhere): show the page before.
    if (!res.experiments.length && state.offset > 0 && res.total > 0) {
      state.offset = Math.floor((res.total - 1) / state.limit) * state.limit;
      load();
      return;
    }
    // Sortable headers work from the keyboard too: each is a tab stop, Enter or Space
    // sorts, aria-sort says the order, and the focus stays on it once the table is
    // drawn anew.
    const head = h('tr', {}, h('th', {}, ''), columns.map(c => {
      const sorted = state.sort === c.sort;
      const th = h('th', { class: `sortable${c.num ? ' num' : ''}${sorted ? ' sorted' : ''}${sorted && state.order === 'asc' ? ' asc' : ''}`,
        'data-sort': c.sort, title: `sort by ${c.label}`, tabindex: '0', scope: 'col',
        'aria-sort': sorted ? (state.order === 'asc' ? 'ascending' : 'descending') : 'none' }, c.label);
      const sort = () => {
        if (state.sort === c.sort) state.order = state.order === 'asc' ? 'desc' : 'asc';
        else { state.sort = c.sort; state.order = c.num ? 'asc' : 'desc'; }
        state.offset = 0;
        change();
      };
      th.addEventListener('click', sort);
      th.addEventListener('keydown', ev => {
        if (ev.key !== 'Enter' && ev.key !== ' ') return;
        ev.preventDefault(); // Space would scroll the page
        focusSort = c.sort;
        sort();
      });
      return th;
    }), h('th', {}, ''));
    const body = res.experiments.map(e => {
      const box = h('input', { type: 'checkbox', 'aria-label': `select run ${e.id}`, checked: state.selected.has(e.id) });
      box.addEventListener('change', () => {
        if (box.checked) { state.selected.add(e.id); selectedInfo.set(e.id, e.scenario); } else forgetRun(e.id);
        updateCompare();
      });
      const del = h('button', { class: 'btn small danger', title: 'delete this run',
        disabled: e.status === 'running' || e.status === 'queued' }, 'Delete');
      del.addEventListener('click', () => remove(e));
      return h('tr', { 'data-id': e.id }, h('td', {}, box),
        columns.map(c => h('td', { class: c.num ? 'num' : '' }, c.cell(e))), h('td', {}, del));
    });
    for (const e of res.experiments) {
      boardsSeen.add(e.board);
      if (state.selected.has(e.id)) selectedInfo.set(e.id, e.scenario);
    }
    shownIds = new Set(res.experiments.map(e => e.id));
    fillBoards();
    tableEl.replaceChildren(res.experiments.length
      ? h('table', { id: 'runs-table' }, h('thead', {}, head), h('tbody', {}, body))
      : h('p', { class: 'muted', id: 'runs-none' }, 'No runs match these filters.', boardHint()));
    hint.update();
    if (focusSort) {
      tableEl.querySelector(`th[data-sort="${focusSort}"]`)?.focus();
      focusSort = null;
    }
    const from = res.total ? state.offset + 1 : 0, to = state.offset + res.experiments.length;
    const prev = h('button', { class: 'btn small', id: 'runs-prev', disabled: state.offset === 0 }, '‹ Previous');
    const next = h('button', { class: 'btn small', id: 'runs-next', disabled: to >= res.total }, 'Next ›');
    prev.addEventListener('click', () => { state.offset = Math.max(0, state.offset - state.limit); change(); });
    next.addEventListener('click', () => { state.offset += state.limit; change(); });
    pager.replaceChildren(h('span', { class: 'muted', id: 'runs-range' }, `${from}–${to} of ${res.total}`), pageSize, prev, next);
    updateCompare();
    dropGone();
  }

  // A board typed that no run or server list names: say that names are exact, and which
  // one was perhaps meant.
  function boardHint() {
    const known = knownBoards();
    if (!f.board || known.includes(f.board)) return null;
    const near = known.filter(b => b.toLowerCase().includes(f.board.toLowerCase()));
    return ` No board is called '${f.board}': board names are matched exactly` +
      (near.length ? ` (did you mean ${near.map(b => `'${b}'`).join(' or ')}?)` : ` (known: ${known.join(', ')})`) + '.';
  }

  // Each load is numbered: an answer that comes after a newer load was asked for (a
  // page, a filter or a sort clicked meanwhile) is dropped, so the table and the pager
  // always show the last request, never an older one drawn over it.
  let generation = 0;
  let pollTimer = null, retryWhenUp = false, gone = false;
  // What the filters say that no list can match, checked before asking: a metric bound
  // with no metric (it would be left out, listing every run), a From day after the
  // Until day. [message, the fields to mark] or null.
  function filterProblem() {
    const hasMin = f.min !== '' && f.min !== undefined, hasMax = f.max !== '' && f.max !== undefined;
    if ((hasMin || hasMax) && !f.metric) {
      return ['“Metric at least” and “Metric at most” bound the metric picked in “Metric”: pick one (or clear the bound).',
        [metricSel, ...(hasMin ? [mmin] : []), ...(hasMax ? [mmax] : [])]];
    }
    if (f.since && f.until && /^\d{4}-\d{2}-\d{2}$/.test(f.since) && /^\d{4}-\d{2}-\d{2}$/.test(f.until) && f.since > f.until) {
      return [`“From” ${f.since} is after “Until” ${f.until}: no run can lie between them (swapped?).`, [since, until]];
    }
    return null;
  }
  // The server's words name the query it was sent: the dates as the instants they were
  // turned into (dayBound), the bounds as min_METRIC. Said in the form's words: the
  // days the student typed, the field labels.
  function inFormWords(message, q) {
    let m = message;
    if (q.since) m = m.split(q.since).join(f.since);
    if (q.until) m = m.split(q.until).join(f.until);
    return m.replace(/^since\b/, '“From”').replace(/^until\b/, '“Until”')
      .replace(/\buntil earlier than since\b/, '“Until” earlier than “From”')
      .replace(new RegExp(`\\bmin_${f.metric}\\b`), '“Metric at least”').replace(new RegExp(`\\bmax_${f.metric}\\b`), '“Metric at most”');
  }
  // A list that could not be had: the table and the pager are emptied (they would show
  // another query's rows under this URL), and when the server was unreachable the list
  // is asked for again as soon as it answers.
  function failed(err, marks = []) {
    errors.replaceChildren(errorBox(err));
    for (const el of marks) el.setAttribute('aria-invalid', 'true');
    tableEl.replaceChildren(h('p', { class: 'muted', id: 'runs-unlisted' },
      err.unreachable ? 'The list could not be read: the server does not answer. It is read again as soon as it does.'
        : 'No list for these filters: see the error above.'));
    pager.replaceChildren(h('span', { class: 'muted', id: 'runs-range' }, '—'), pageSize);
    shownIds = new Set();
    updateCompare();
    retryWhenUp = !!err.unreachable;
  }
  // poll: the read again while a run shown is active; it leaves the errors and marks
  // shown (a filter not applied, a refused Delete) until the student acts again.
  async function load(push = false, poll = false) {
    const mine = ++generation;
    clearTimeout(pollTimer);
    writeHash(push);
    if (!poll) {
      errors.replaceChildren();
      clearMarks();
    }
    retryWhenUp = false;
    const problem = filterProblem();
    if (problem) { failed(new Error(problem[0]), problem[1]); return; }
    const q = { sort: state.sort, order: state.order, limit: state.limit, offset: state.offset };
    for (const k of ['scenario', 'status', 'board']) if (f[k]) q[k] = f[k];
    if (f.since) q.since = dayBound(f.since, false);
    if (f.until) q.until = dayBound(f.until, true);
    if (f.metric && f.min !== '' && f.min !== undefined) q[`min_${f.metric}`] = f.min;
    if (f.metric && f.max !== '' && f.max !== undefined) q[`max_${f.metric}`] = f.max;
    try {
      const res = await api.list(q);
      if (mine !== generation || gone) return;
      render(res);
      // A run shown queued or running ends (or starts) meanwhile: read again.
      if (res.experiments.some(e => e.status === 'queued' || e.status === 'running')) {
        pollTimer = setTimeout(() => { if (mine === generation && !gone) load(false, true); }, ACTIVE_POLL_MS);
      }
    } catch (err) {
      if (mine !== generation || gone) return;
      const e = new Error(inFormWords(err.message, q));
      e.unreachable = err.unreachable;
      e.status = err.status;
      const marks = /^“From”/.test(e.message) ? [since] : /^“Until”/.test(e.message) ? [until]
        : [[mmin, /“Metric at least”/], [mmax, /“Metric at most”/]].filter(([, re]) => re.test(e.message)).map(([el]) => el);
      failed(e, marks);
    }
  }
  const stopHealth = onHealthChange(up => { if (up && retryWhenUp && !gone) load(); });

  // A change the student made: a new history entry.
  function change() { return load(true); }

  // The controls as the state says (after Back or Forward).
  function syncControls() {
    scenarioSel.value = f.scenario || '';
    statusOption(f.status);
    statusSel.value = f.status || '';
    board.value = f.board || '';
    since.value = f.since || '';
    until.value = f.until || '';
    metricSel.value = f.metric || '';
    mmin.value = f.min ?? '';
    mmax.value = f.max ?? '';
    pageSize.value = String(state.limit);
  }

  main.append(h('div', { class: 'titlebar' }, h('h1', {}, 'Past runs'), h('span', { class: 'spacer' }), compareBtn),
    filterForm, errors, h('div', { class: 'card' }, goneNote, selectionEl, hint.el, tableEl, pager));
  updateCompare();
  await load();
  const cleanup = () => { gone = true; clearTimeout(pollTimer); stopHealth(); hint.disconnect(); };
  // Back / Forward (or a typed URL) within Past runs: app.js hands the new hash here
  // instead of drawing the view anew.
  cleanup.reroute = () => {
    readHash(true);
    syncControls();
    load();
    return true;
  };
  return cleanup;
}
