// defect_checks.mjs — the page's known defects of issue 6, each checked against a
// server of its own (board none, short lockstep runs): "Compare…" on a run's page
// selects that run; the selection to compare says how many of its runs the table does
// not show and Compare takes exactly the runs it counts; Back and Forward step through
// the filters, sorts and pages of Past runs; a "server unreachable" note leaves the page
// as soon as a request is answered again; the Start form's errors name the form's
// labels, not the API's field names; #/compare/1,1 shows run 1 once; small numbers in
// readable form; motor traces of runs on different airframes say which airframe (and
// where the motor sits) each is from. And the live stream (server/api_live.c): more rows
// than an event carries are thinned to buckets that keep each field's min and max, so a
// spike between kept rows still reaches the live plot.
// The second review's: Compare draws the motors that matter (a motor-step run's stepped
// motor, else all four); a selected run deleted elsewhere leaves the selection when
// Compare is pressed or the list reloads, and Compare says which named run is gone;
// the Start form's parameter and gain errors read as sentences, and a field is marked
// invalid only while its error is shown; the "Past runs" link shows the list as last
// left; on a phone the compare table says it scrolls, legends keep label, colon and
// value together, and a chip's × is a 32 px target.
import fs from 'node:fs';
import { check, liveEvents, request, sleep, startServer, waitFinal } from '../api/lib.mjs';

const post = (srv, body) => request(srv.base, { method: 'POST', path: '/api/experiments', body });

// The first `samples` event of a run's live stream.
async function firstSamplesEvent(srv, id, ms = 10000) {
  let first = null;
  await liveEvents(srv.base, id, (ev, data) => { if (ev === 'samples') first = data; return first !== null; }, ms);
  if (first === null) throw new Error('no samples event');
  return first;
}

const near = (a, b) => a === b || (a !== null && b !== null && Math.abs(a - b) <= 1e-9 * Math.max(1, Math.abs(b)));

// A stream opened 6 s into a real-time run finds ~600 rows in its ring: its first event
// carries at most 200 points, and for every field they reach the same min and max as
// the rows the ring holds over that time (every stored row: the ring keeps each
// window's min and max).
async function liveThinning(srv) {
  const rate = 100; // server/queue.c: each window of steps as a min/max pair of rows
  const r = await post(srv, { scenario: 'hover', board: 'none', mode: 'realtime', duration_s: 8, rate_hz: rate });
  if (!check(r.status === 201 || r.status === 200, 'live thinning: a real-time run starts', r.text)) return;
  const id = r.json.id;
  for (let i = 0; i < 200; i++) {
    const e = (await request(srv.base, { path: `/api/experiments/${id}` })).json;
    if (e.progress >= 0.75 || ['done', 'failed', 'aborted'].includes(e.status)) break;
    await sleep(100);
  }
  const ev = await firstSamplesEvent(srv, id);
  const done = await waitFinal(srv.base, id, 20000);
  const stored = (await request(srv.base, { path: `/api/experiments/${id}/samples?max_points=0&fields=${ev.fields.join(',')}` })).json.columns;
  const t = ev.columns.t_s;
  const t0 = t[0], t1 = t[t.length - 1];
  // The stored rows the ring's windows took in: every row with t_s in [t0, t1].
  const rows = stored.t_s.map((ts, i) => i).filter(i => stored.t_s[i] >= t0 - 1e-9 && stored.t_s[i] <= t1 + 1e-9);
  check(done.status === 'done' && rows.length > 300 && t.length <= 200,
    'live thinning: the first event covers more rows than it carries (at most 200 points)',
    { status: done.status, ringRows: rows.length, points: t.length });
  const lost = [];
  for (const f of ev.fields) {
    if (f === 't_s') continue;
    const want = rows.map(i => stored[f][i]).filter(v => v !== null);
    const got = ev.columns[f].filter(v => v !== null);
    if (!want.length) continue;
    const [wmin, wmax] = [Math.min(...want), Math.max(...want)];
    const [gmin, gmax] = [Math.min(...got), Math.max(...got)];
    if (!near(gmin, wmin) || !near(gmax, wmax)) lost.push({ f, want: [wmin, wmax], got: [gmin, gmax] });
  }
  check(lost.length === 0, 'live thinning: every field\'s min and max over the rows reach the stream', lost);
}

// The rows the runs table shows, once drawn, and the list request's query.
async function rowsAfter(page, action) {
  const [resp] = await Promise.all([
    page.waitForResponse(r => /\/api\/experiments\?/.test(r.url()) && r.request().method() === 'GET', { timeout: 10000 }),
    action()]);
  const ids = (await resp.json()).experiments.map(e => e.id);
  await page.waitForFunction(want => JSON.stringify([...document.querySelectorAll('#runs-table tbody tr')]
    .map(tr => Number(tr.dataset.id))) === want, JSON.stringify(ids), { timeout: 3000 }).catch(() => {});
  return page.$$eval('#runs-table tbody tr', trs => trs.map(tr => Number(tr.dataset.id)));
}

// A new document at hash (the page's module state, such as the selection, starts afresh).
async function fresh(page, srv, hash, ready) {
  await page.goto('about:blank');
  await page.goto(`${srv.base}/${hash}`);
  await page.waitForSelector(ready);
}

const selectionText = page => page.$eval('#runs-selected-count', el => el.textContent).catch(() => null);

async function compareFromRun(page, srv, hoverId, motorIds) {
  // Past runs left filtered to the motor tests; then the hover run's page, Compare….
  await fresh(page, srv, '#/runs?scenario=motor-step', '#runs-table');
  await page.evaluate(id => { location.hash = `#/run/${id}`; }, hoverId);
  await page.waitForSelector('#metrics');
  await page.click('#compare-this');
  await page.waitForSelector('#runs-table');
  await page.waitForFunction(() => document.querySelector('#runs-selected-count'), null, { timeout: 5000 }).catch(() => {});
  const text = await selectionText(page);
  const btn = await page.textContent('#compare-selected');
  check(/^1 selected \(1 not in the table/.test(text || '') && /\(1\)/.test(btn) &&
    await page.$(`#runs-selection .chip[data-id="${hoverId}"]`) !== null,
  'Compare… on a run\'s page: Past runs opens with that run selected (and says the filter hides it)', { text, btn });
  await page.check(`#runs-table tr[data-id="${motorIds[0]}"] input[type=checkbox]`);
  const text2 = await selectionText(page);
  check(/^2 selected \(1 not in the table/.test(text2 || '') && /\(2\)/.test(await page.textContent('#compare-selected')),
    'one more ticked: 2 selected, 1 of them not in the table', text2);
  await page.click('#compare-selected');
  await page.waitForURL(/#\/compare\//);
  const want = [hoverId, motorIds[0]].sort((a, b) => a - b).join(',');
  check(page.url().endsWith(`#/compare/${want}`), 'Compare takes exactly the runs counted', page.url());
}

async function selectionCount(page, srv, ids) {
  await fresh(page, srv, '#/runs', '#runs-table');
  const [a, b, c] = ids; // a, b motor tests; c a hover run
  for (const id of [a, b, c]) await page.check(`#runs-table tr[data-id="${id}"] input[type=checkbox]`);
  check(/^3 selected$/.test((await selectionText(page)) || ''), 'three ticked: "3 selected"', await selectionText(page));
  await rowsAfter(page, () => page.selectOption('#flt-scenario', 'hover'));
  const text = await selectionText(page);
  const btn = await page.textContent('#compare-selected');
  check(/^3 selected \(2 not in the table: hidden by the filters/.test(text || '') && /\(3\)/.test(btn),
    'a filter hides two of them: "3 selected (2 not in the table: hidden by the filters…)", Compare (3)', { text, btn });
  await page.click(`#runs-selection .chip[data-id="${b}"] button`);
  const text2 = await selectionText(page);
  check(/^2 selected \(1 not in the table/.test(text2 || '') && /\(2\)/.test(await page.textContent('#compare-selected')),
    'a hidden run dropped from the selection: 2 selected, 1 hidden', text2);
  await page.click('#compare-selected');
  await page.waitForURL(/#\/compare\//);
  const want = [a, c].sort((x, y) => x - y).join(',');
  check(page.url().endsWith(`#/compare/${want}`), 'Compare takes the 2 counted, the hidden one too', page.url());
}

async function history(page, srv, base) {
  await fresh(page, srv, '#/start', '#start');
  await page.evaluate(() => { location.hash = '#/runs'; });
  await page.waitForSelector('#runs-table');
  const api = async q => (await request(srv.base, { path: `/api/experiments?${q}` })).json.experiments.map(e => e.id);
  const r10 = await rowsAfter(page, () => page.selectOption('#page-size', '10'));
  const r10b = await rowsAfter(page, () => page.click('#runs-next'));
  const rMotor = await rowsAfter(page, () => page.selectOption('#flt-scenario', 'motor-step'));
  const rAsc = await rowsAfter(page, () => page.click('#runs-table th[data-sort="id"]'));
  const steps = [
    { url: '#/runs?scenario=motor-step&per=10', rows: rMotor, scenario: 'motor-step' },
    { url: '#/runs?per=10&page=2', rows: r10b, scenario: '' },
    { url: '#/runs?per=10', rows: r10, scenario: '' },
  ];
  check(page.url().endsWith('#/runs?scenario=motor-step&sort=id&order=asc&per=10') &&
    JSON.stringify(rAsc) === JSON.stringify(await api('scenario=motor-step&sort=id&order=asc&limit=10')),
  'Past runs: page size, Next, a filter and a sort each change the URL', page.url());
  for (const s of steps) {
    const rows = await rowsAfter(page, () => page.goBack());
    const scen = await page.inputValue('#flt-scenario');
    check(page.url().endsWith(s.url) && JSON.stringify(rows) === JSON.stringify(s.rows) && scen === s.scenario,
      `Back: ${s.url}, its rows and its filter shown`, { url: page.url(), rows, want: s.rows, scen });
  }
  const rows = await rowsAfter(page, () => page.goForward());
  check(page.url().endsWith('#/runs?per=10&page=2') && JSON.stringify(rows) === JSON.stringify(r10b),
    'Forward: page 2 again', { url: page.url(), rows });
  const back = await rowsAfter(page, () => page.goBack());
  const defaults = await rowsAfter(page, () => page.goBack());
  check(JSON.stringify(back) === JSON.stringify(r10) && page.url().endsWith('#/runs') &&
    JSON.stringify(defaults) === JSON.stringify(base) && await page.inputValue('#page-size') === '25',
  'Back to the entry the view opened at: the default list and page size', { url: page.url(), defaults });
}

async function unreachable(page, srv) {
  await fresh(page, srv, '#/runs', '#runs-table');
  await page.waitForSelector('#health:not(.down) .dot');
  const abort = route => route.abort('connectionrefused');
  await page.route('**/api/**', abort);
  await page.click('#filters button[type=submit]');
  await page.waitForSelector('#view .alert.unreachable', { timeout: 5000 });
  await page.waitForSelector('#health.down', { timeout: 5000 });
  // The server is back, but its health check hangs (a slow answer): the next request
  // answered must clear the note and the header at once.
  const held = [];
  await page.unroute('**/api/**', abort);
  await page.route('**/api/health', route => { held.push(route); });
  await rowsAfter(page, () => page.click('#filters button[type=submit]'));
  await page.waitForTimeout(300);
  const st = await page.evaluate(() => ({ down: document.querySelector('#health').classList.contains('down'),
    label: document.querySelector('#health').textContent, notes: document.querySelectorAll('.alert.unreachable').length }));
  check(!st.down && st.notes === 0 && /^server /.test(st.label) && !/unreachable/.test(st.label),
    'a request answered again: "server unreachable" leaves the header at once', st);
  // On Start: a start that could not reach the server leaves its note until an answer comes.
  await page.unroute('**/api/health');
  for (const r of held) await r.continue().catch(() => {});
  await page.evaluate(() => { location.hash = '#/start'; });
  await page.waitForSelector('#start');
  await page.route('**/api/**', abort);
  await page.selectOption('#board', 'none');
  await page.click('#start');
  await page.waitForSelector('#start-form .alert.unreachable', { timeout: 5000 });
  await page.waitForSelector('#health.down', { timeout: 5000 });
  await page.unroute('**/api/**', abort);
  // The header's own retry (every 3 s while down) is the next answer here.
  const gone = await page.waitForFunction(() => !document.querySelector('.alert.unreachable') &&
    !document.querySelector('#health').classList.contains('down'), null, { timeout: 6000 }).then(() => true, () => false);
  check(gone, 'on Start, the "cannot be reached" note leaves once the server answers again');
}

async function startLabels(page, srv) {
  await page.goto(`${srv.base}/#/start`);
  await page.waitForSelector('#start');
  await page.selectOption('#scenario', 'hover');
  await page.selectOption('#board', 'none');
  await page.fill('#duration', '100000');
  const before = (await request(srv.base, { path: '/api/experiments?limit=1' })).json.total;
  await page.click('#start');
  await page.waitForSelector('#start-form .alert.error');
  const box = await page.$eval('#start-form .alert.error', el => ({ msg: el.querySelector('.msg')?.textContent ?? el.textContent,
    detail: el.querySelector('.detail')?.textContent || '' }));
  const focus = await page.evaluate(() => ({ id: document.activeElement?.id, invalid: document.querySelector('#duration').getAttribute('aria-invalid') }));
  const after = (await request(srv.base, { path: '/api/experiments?limit=1' })).json.total;
  check(/Duration \(s\)/.test(box.msg) && !/duration_s/.test(box.msg) && /duration/.test(box.detail) &&
    focus.id === 'duration' && focus.invalid === 'true' && after === before,
  'Start: a refused duration is named by its label ("Duration (s)"), the server\'s words as detail, the field focused', { box, focus });
  await page.fill('#duration', '2');
  await page.fill('#rate', '100000');
  await page.click('#start');
  await page.waitForFunction(() => /Rate/.test(document.querySelector('#start-form .alert.error .msg')?.textContent || ''), null, { timeout: 5000 }).catch(() => {});
  const msg = await page.$eval('#start-form .alert.error', el => el.querySelector('.msg')?.textContent ?? el.textContent);
  check(/Rate \(steps\/s\)/.test(msg) && !/rate_hz/.test(msg), 'Start: a refused rate is named "Rate (steps/s)"', msg);
}

async function compareDedupe(page, srv, a, b) {
  await page.goto(`${srv.base}/#/compare/${a},${b},${a}`);
  await page.waitForSelector('#compare-table');
  const cols = await page.$$eval('#compare-table thead th a', as => as.map(x => x.textContent));
  check(JSON.stringify(cols) === JSON.stringify([`#${a}`, `#${b}`]) && page.url().endsWith(`#/compare/${a},${b}`),
    `#/compare/${a},${b},${a}: each run once, in order`, { cols, url: page.url() });
  await page.goto(`${srv.base}/#/compare/${a},${a}`);
  await page.waitForSelector('#compare-help');
  check(!(await page.$('#compare-table')) && /Only run #/.test(await page.textContent('#compare-help')),
    `#/compare/${a},${a}: one run, said so, not drawn twice`);
}

async function numbers(page, srv, runId) {
  await page.goto(`${srv.base}/#/run/${runId}`);
  await page.waitForSelector('#metrics');
  const f = await page.evaluate(async () => {
    const { fmtNum, metricText } = await import('/util.js');
    return [fmtNum(1.2e-5), fmtNum(0.000123), fmtNum(0.00123), fmtNum(0.5), fmtNum(12.3456), fmtNum(-4.56e-7),
      metricText('rms_error', 0.00042, 'hover'), metricText('rms_error', 2e-5, 'step-roll')];
  });
  const x = '\u202f×\u202f'; // narrow no-break spaces around the times sign
  const want = [`1.2${x}10⁻⁵`, '0.000123', '0.00123', '0.5', '12.346', `-4.56${x}10⁻⁷`, '0.00042 m', `2${x}10⁻⁵ rad (0.00115°)`];
  check(JSON.stringify(f) === JSON.stringify(want), 'small numbers: significant digits, a power of ten only below 1e-4, written out', { f, want });
  const cells = await page.$$eval('#view .kv td, #runs-table td', tds => tds.map(td => td.textContent));
  check(cells.length > 5 && !cells.some(t => /\de[-+]?\d/.test(t)), 'a run\'s page shows no number in e-notation', cells.filter(t => /\de[-+]?\d/.test(t)));
}

async function airframes(page, srv, paperId, x525Id, x525Id2) {
  await page.goto(`${srv.base}/#/compare/${paperId},${x525Id}`);
  await page.waitForFunction(() => document.querySelectorAll('#compare-plots .plot canvas').length >= 4, null, { timeout: 15000 });
  const info = await page.evaluate(() => {
    const card = [...document.querySelectorAll('#compare-plots .plot')].find(c => c.dataset.plot === 'Motor 1 PWM');
    return { labels: [...card.querySelectorAll('.u-legend .u-series .u-label')].map(l => l.textContent).filter(t => t.startsWith('#')),
      note: card.querySelector('.motor-mismatch')?.textContent || null,
      row: [...document.querySelectorAll('#compare-table tbody tr')].find(tr => tr.cells[0].textContent === 'airframe')?.textContent };
  });
  const [lp, lx] = info.labels;
  check(info.labels.length === 2 && /paper/.test(lp) && /M1 rear-left/.test(lp) && /x525/.test(lx) && /M1 front-right/.test(lx),
    'compare motor 1 across airframes: each trace names its airframe and where motor 1 sits on it', info.labels);
  check(/Motor 1 is not in the same place/.test(info.note || '') && /paper: rear-left/.test(info.note) && /x525: front-right/.test(info.note) &&
    /paper/.test(info.row || '') && /x525/.test(info.row || ''),
  'the Motor 1 chart says motor 1 sits in different places; the table has each run\'s airframe', info);
  await page.goto(`${srv.base}/#/compare/${x525Id},${x525Id2}`);
  await page.waitForFunction(() => document.querySelectorAll('#compare-plots .plot canvas').length >= 4, null, { timeout: 15000 });
  check(!(await page.$('#compare-plots .motor-mismatch')), 'two runs on the same airframe: no mismatch note');
}

// Compare's motor charts: two motor-step runs of motor 3 draw motor 3 (not motor 1);
// two hover runs draw all four motors.
async function compareMotors(page, srv, m3, hovers) {
  const titles = async ids => {
    await page.goto(`${srv.base}/#/compare/${ids.join(',')}`);
    await page.waitForFunction(() => document.querySelectorAll('#compare-plots .plot canvas').length >= 4, null, { timeout: 15000 });
    return page.$$eval('#compare-plots .plot', cs => cs.map(c => c.dataset.plot).filter(t => /^Motor/.test(t)));
  };
  const t3 = await titles(m3);
  check(JSON.stringify(t3) === JSON.stringify(['Motor 3 PWM', 'Motor 3 speed']),
    'compare two motor-step runs of motor 3: motor 3\'s PWM and speed are drawn, not motor 1\'s', t3);
  const t4 = await titles(hovers);
  const want = [1, 2, 3, 4].flatMap(n => [`Motor ${n} PWM`, `Motor ${n} speed`]);
  check(JSON.stringify(t4) === JSON.stringify(want), 'compare two hover runs: all four motors drawn', t4);
}

// A selected run deleted elsewhere: Compare drops it (said), the list's reload does too,
// and #/compare naming it says it is gone instead of drawing one run.
async function goneRuns(page, srv, quick) {
  const mk = async scenario => (await quick({ scenario, duration_s: scenario === 'hover' ? 0.3 : 1 })).json.id;
  const [x, y, z, w] = [await mk('hover'), await mk('motor-step'), await mk('motor-step'), await mk('hover')];
  // Deleted elsewhere: another client's DELETE (a JSON content type, as the server asks).
  const del = async id => {
    const r = await request(srv.base, { method: 'DELETE', path: `/api/experiments/${id}`, headers: { 'Content-Type': 'application/json' } });
    check(r.status === 200, `run #${id} deleted by another client`, r.status);
  };
  for (const id of [x, y, z, w]) await waitFinal(srv.base, id, 30000);
  await fresh(page, srv, '#/runs', '#runs-table');
  for (const id of [x, y, z]) await page.check(`#runs-table tr[data-id="${id}"] input[type=checkbox]`);
  await rowsAfter(page, () => page.selectOption('#flt-scenario', 'motor-step'));
  await del(x);
  await page.click('#compare-selected');
  await page.waitForURL(/#\/compare\//);
  check(page.url().endsWith(`#/compare/${y},${z}`), 'Compare pressed: a selected run deleted elsewhere is dropped', page.url());
  // The list reloading finds one gone too.
  await fresh(page, srv, '#/runs', '#runs-table');
  for (const id of [y, w]) await page.check(`#runs-table tr[data-id="${id}"] input[type=checkbox]`);
  await rowsAfter(page, () => page.selectOption('#flt-scenario', 'motor-step'));
  await del(w);
  await rowsAfter(page, () => page.click('#filters button[type=submit]'));
  const gone = await page.waitForFunction(id => !document.querySelector(`#runs-selection .chip[data-id="${id}"]`) &&
    /no longer exist/.test(document.querySelector('#runs-selection-gone:not([hidden])')?.textContent || ''), w, { timeout: 5000 })
    .then(() => true, () => false);
  check(gone && /^1 selected$/.test((await selectionText(page)) || ''),
    'the list reloaded: the deleted run leaves the selection, with a note', { text: await selectionText(page) });
  await page.goto(`${srv.base}/#/compare/${y},${x}`);
  await page.waitForSelector('#compare-help');
  const msg = await page.textContent('#compare-help');
  check(new RegExp(`Only run #${y} could be loaded: #${x} no longer exists`).test(msg) && !(await page.$('#compare-table')),
    '#/compare naming a deleted run: "only run #Y could be loaded: #X no longer exists", nothing drawn', msg);
}

// The Start form's parameter and gain errors as sentences; a field marked invalid only
// while its error is the one shown.
async function startSentences(page, srv) {
  await fresh(page, srv, '#/start', '#start');
  await page.selectOption('#scenario', 'step-roll');
  await page.selectOption('#board', 'none');
  await page.fill('#duration', '2');
  const msg = async () => { await page.waitForSelector('#start-form .alert.error');
    return page.$eval('#start-form .alert.error', el => el.querySelector('.msg')?.textContent ?? el.textContent); };
  const invalid = () => page.$$eval('#start-form [aria-invalid]', els => els.map(e => e.dataset.param || e.dataset.gain || e.id));
  await page.fill('input[data-param="step_time_s"]', '50');
  await page.click('#start');
  const m1 = await msg();
  check(/^Parameter “step_time_s” \(s\) = 50 s is not before the end of the 2 s run/.test(m1) && !/“step_time_s \(s\)”/.test(m1),
    'Start: a step time past the end reads "Parameter “step_time_s” (s) = 50 s is not before the end…"', m1);
  const i1 = await invalid();
  await page.fill('#duration', '100000');
  await page.click('#start');
  await page.waitForFunction(() => /Duration/.test(document.querySelector('#start-form .alert.error .msg')?.textContent || ''), null, { timeout: 5000 }).catch(() => {});
  const i2 = await invalid();
  check(JSON.stringify(i1) === '["step_time_s"]' && JSON.stringify(i2) === '["duration"]',
    'Start: the next error moves the invalid mark (the step time, not edited, is no longer marked)', { i1, i2 });
  await page.fill('#duration', '2');
  await page.fill('input[data-param="step_time_s"]', '0.5');
  await page.evaluate(() => { document.querySelector('#gains').open = true; });
  await page.fill('input[data-gain="ATC_ANG_RLL_P"]', '1e9');
  await page.click('#start');
  await page.waitForFunction(() => /gain/i.test(document.querySelector('#start-form .alert.error .msg')?.textContent || ''), null, { timeout: 5000 }).catch(() => {});
  const m2 = await msg();
  check(/^Flight gain “ATC_ANG_RLL_P”( \(1\/s\))? = 1000000000 is out of range \(0 to 20\)/.test(m2) && JSON.stringify(await invalid()) === '["ATC_ANG_RLL_P"]',
    'Start: a gain out of range reads "Flight gain “ATC_ANG_RLL_P” = 1000000000 is out of range (0 to 20)", only it marked', m2);
}

// The header's "Past runs" link: the list as last left, from Past runs itself too; Back
// still leaves it.
async function runsLink(page, srv) {
  await fresh(page, srv, '#/start', '#start');
  await page.evaluate(() => { location.hash = '#/runs'; });
  await page.waitForSelector('#runs-table');
  await rowsAfter(page, () => page.selectOption('#flt-scenario', 'motor-step'));
  const left = await rowsAfter(page, () => page.click('#runs-table th[data-sort="id"]'));
  const url = page.url();
  await page.click('.top nav a[data-view="runs"]');
  await page.waitForTimeout(500);
  const st = { url: page.url(), scen: await page.inputValue('#flt-scenario'),
    rows: await page.$$eval('#runs-table tbody tr', trs => trs.map(tr => Number(tr.dataset.id))) };
  check(st.url === url && st.scen === 'motor-step' && JSON.stringify(st.rows) === JSON.stringify(left),
    'the "Past runs" link on a filtered list: the list stays as it was', { ...st, want: url });
  await page.click('.top nav a[data-view="start"]');
  await page.waitForSelector('#start');
  await page.click('.top nav a[data-view="runs"]');
  await page.waitForSelector('#runs-table');
  const back = { url: page.url(), scen: await page.inputValue('#flt-scenario') };
  await page.goBack();
  await page.waitForSelector('#start');
  check(back.url === url && back.scen === 'motor-step' && /#\/start$/.test(page.url()),
    'from Start, the link shows the list as last left; Back returns to Start', { back, now: page.url() });
}

// A phone (390 px): the compare table's sideways-scroll hint, legends whose label, colon
// and value stay on one line, a chip's × at least 32×32 px.
async function phone(page, srv, ids) {
  await page.setViewportSize({ width: 390, height: 844 });
  try {
    await page.goto(`${srv.base}/#/compare/${ids.join(',')}`);
    await page.waitForFunction(() => document.querySelectorAll('#compare-plots .plot canvas').length >= 4, null, { timeout: 15000 });
    await page.waitForTimeout(200);
    const hint = await page.evaluate(() => {
      const wrap = document.querySelector('#compare-table').closest('.table-wrap');
      const el = document.querySelector('#compare-scroll-hint');
      return { overflows: wrap.scrollWidth > wrap.clientWidth + 2, shown: !!el && el.offsetParent !== null };
    });
    check(hint.overflows && hint.shown, 'phone: the compare table scrolls sideways and says so', hint);
    const bad = await page.evaluate(() => [...document.querySelectorAll('#compare-plots .u-legend tr.u-series')].slice(0, 12).map(tr => {
      // The label's last line, the colon (th::after, at the end of the th's last line)
      // and the value (td) on one line, the value right of the colon.
      const last = el => [...el.getClientRects()].at(-1);
      const th = last(tr.querySelector('th')), td = last(tr.querySelector('td')), lab = last(tr.querySelector('.u-label'));
      const sameLine = (a, b) => a.top < b.bottom && a.bottom > b.top;
      return { label: tr.querySelector('.u-label').textContent.slice(0, 30), oneLine: sameLine(td, th) && td.left >= th.right - 1,
        colonBeside: sameLine(lab, th) && th.right - lab.right < 40 };
    }).filter(x => !x.oneLine || !x.colonBeside));
    const wrapped = await page.$$eval('#compare-plots .u-legend tr.u-series .u-label', ls => ls.filter(l => l.getBoundingClientRect().height > 1.5 * parseFloat(getComputedStyle(l).fontSize)).length);
    check(wrapped > 0 && bad.length === 0, 'phone: each compare legend entry keeps its label, colon and value together (long labels wrap)', { wrapped, bad });
    await fresh(page, srv, '#/runs', '#runs-table');
    await page.check(`#runs-table tr[data-id="${ids[0]}"] input[type=checkbox]`);
    const box = await page.$eval(`#runs-selection .chip[data-id="${ids[0]}"] button`, b => { const r = b.getBoundingClientRect(); return { w: r.width, h: r.height }; });
    check(box.w >= 32 && box.h >= 32, 'phone: a selection chip\'s × is at least 32×32 px', box);
  } finally {
    await page.setViewportSize({ width: 1280, height: 900 });
  }
}

export async function defectChecks(ctx, browser) {
  const srv = await startServer({ args: [] });
  const page = await browser.newPage();
  page.setDefaultTimeout(8000);
  const errors = [];
  page.on('pageerror', e => errors.push(String(e)));
  try {
    const quick = body => post(srv, { board: 'none', mode: 'lockstep', ...body });
    const ids = { hover: [], motor: [] };
    for (let i = 0; i < 7; i++) ids.hover.push((await quick({ scenario: 'hover', duration_s: 0.3 })).json.id);
    ids.motor.push((await quick({ scenario: 'motor-step', duration_s: 1, airframe: 'paper' })).json.id);
    for (let i = 0; i < 5; i++) ids.motor.push((await quick({ scenario: 'motor-step', duration_s: 1, airframe: 'x525' })).json.id);
    const motor3 = [];
    for (let i = 0; i < 2; i++) motor3.push((await quick({ scenario: 'motor-step', duration_s: 1, params: { motor: 3 } })).json.id);
    for (const id of [...ids.hover, ...ids.motor, ...motor3]) await waitFinal(srv.base, id, 30000);
    // A real-time run for the live stream's thinning goes on meanwhile (its rows are
    // read from its stream 6 s in); the page's checks start no run that flies.
    const thin = liveThinning(srv);
    await sleep(300);
    const base = (await request(srv.base, { path: '/api/experiments?limit=25' })).json.experiments.map(e => e.id);
    // Each check on its own: one that fails (a missing control) does not skip the rest.
    const steps = [
      () => compareFromRun(page, srv, ids.hover[0], ids.motor),
      () => selectionCount(page, srv, [ids.motor[1], ids.motor[2], ids.hover[1]]),
      () => history(page, srv, base),
      () => unreachable(page, srv),
      () => startLabels(page, srv),
      () => compareDedupe(page, srv, ids.hover[0], ids.hover[1]),
      () => numbers(page, srv, ids.motor[3]),
      () => airframes(page, srv, ids.motor[0], ids.motor[1], ids.motor[2]),
      () => compareMotors(page, srv, motor3, [ids.hover[2], ids.hover[3]]),
      () => goneRuns(page, srv, quick),
      () => startSentences(page, srv),
      () => runsLink(page, srv),
      () => phone(page, srv, [...motor3, ids.motor[1], ids.motor[2]]),
    ];
    for (const step of steps) {
      try { await step(); } catch (err) {
        check(false, `defect check ${/=> (\w+)/.exec(String(step))[1]} ran to its end`, err.message.split('\n')[0]);
        await page.unrouteAll({ behavior: 'ignoreErrors' }).catch(() => {});
      }
    }
    await thin;
    check(errors.length === 0, 'defect checks: no script errors', errors);
  } finally {
    await page.close();
    await srv.stop();
    fs.rmSync(srv.dir, { recursive: true, force: true }); // its store: no temp dir left behind
  }
}
