// review_checks.mjs — the page's fixes for the reviewer's findings (issue 6), against a
// server of its own (board none and the virtual board): plot axes drawn in the page's
// ink in dark mode (and redrawn when the scheme changes); a number the browser cannot
// read ("3e", "-") refused by name with nothing sent (Start and the Past-runs bounds);
// a flat plot (a motor test's attitude, exactly 0) with short y labels; a run's events
// all reachable on a phone, each with its clock time and, where it has one, its run time
// apart; the board filter suggesting the boards and saying when a name matches none;
// the Past-runs filters, sort and page kept in the URL across a reload.
import fs from 'node:fs';
import path from 'node:path';
import { ROOT, check, request, sleep, startServer, waitFinal } from '../api/lib.mjs';

const ART = path.join(ROOT, 'tests/artifacts');
const post = (srv, body) => request(srv.base, { method: 'POST', path: '/api/experiments', body });
const total = async srv => (await request(srv.base, { path: '/api/experiments?limit=1' })).json.total;

// The charts of the page as drawn: plots.js's Chart.draw noted (as browser_test.mjs does).
async function hookCharts(page) {
  await page.evaluate(async () => {
    const { Chart } = await import('/plots.js');
    if (Chart.prototype.drawUnhooked) return;
    Chart.prototype.drawUnhooked = Chart.prototype.draw;
    Chart.prototype.draw = function (x, ys) { this.drawUnhooked(x, ys); (window.hilCharts ||= new Set()).add(this); };
  });
}

// Each drawn plot's y axes: the labels uPlot drew, its range, and the ink of the
// opaque pixels in the left axis' strip (its tick labels and title): mean luminance 0-255.
const axesOf = page => page.evaluate(() => [...(window.hilCharts || [])].filter(c => c.card.isConnected && c.u).map(c => {
  const u = c.u, cv = u.ctx.canvas, dpr = cv.width / cv.getBoundingClientRect().width;
  const strip = u.ctx.getImageData(0, 0, Math.round(48 * dpr), Math.round(u.bbox.height + u.bbox.top)).data;
  let n = 0, lum = 0;
  for (let i = 0; i < strip.length; i += 4) {
    if (strip[i + 3] > 200) { n++; lum += 0.2126 * strip[i] + 0.7152 * strip[i + 1] + 0.0722 * strip[i + 2]; }
  }
  const y = u.axes.find(a => a.side === 3);
  return { title: c.card.dataset.plot, labels: (y._values || []).map(String), min: u.scales.y.min, max: u.scales.y.max,
    ink: n ? Math.round(lum / n) : null, inked: n, stroke: typeof y.stroke === 'function' ? y.stroke(u, 1) : y.stroke };
}));

async function openRun(page, srv, id, plots) {
  // Loaded on another view first, so the hook is in place before the run's plots draw.
  await page.goto('about:blank');
  await page.goto(`${srv.base}/#/start`);
  await page.waitForSelector('#start');
  await hookCharts(page);
  await page.evaluate(rid => { location.hash = `#/run/${rid}`; }, id);
  await page.waitForFunction(n => document.querySelectorAll('#view .plot canvas').length >= n &&
    [...(window.hilCharts || [])].filter(c => c.card.isConnected && c.u).length >= n, plots, { timeout: 15000 });
  await page.waitForTimeout(300);
}

async function darkMode(page, srv, rollId) {
  await page.emulateMedia({ colorScheme: 'light' });
  await openRun(page, srv, rollId, 4);
  const light = await axesOf(page);
  check(light.length >= 4 && light.every(a => a.inked > 30 && a.ink < 90),
    'light scheme: every plot\'s axis labels are dark ink', light.map(a => `${a.title}: ${a.ink} (${a.inked} px)`));
  await page.emulateMedia({ colorScheme: 'dark' }); // the scheme changes under the page
  await page.waitForTimeout(400);
  const switched = await axesOf(page);
  check(switched.length >= 4 && switched.every(a => a.inked > 30 && a.ink > 170),
    'switched to dark: the plots are redrawn with light axis labels and titles',
    switched.map(a => `${a.title}: ${a.ink} (${a.inked} px), ${a.stroke}`));
  await openRun(page, srv, rollId, 4); // and loaded in dark
  const dark = await axesOf(page);
  const card = await page.$eval('#view .plot', el => getComputedStyle(el).backgroundColor);
  check(dark.length >= 4 && dark.every(a => a.ink > 170 && /^rgb\(/.test(a.stroke)),
    'loaded in dark: axis labels light on the dark card (a colour the canvas can draw)',
    { card, axes: dark.map(a => `${a.title}: ${a.ink}, ${a.stroke}`) });
  await page.screenshot({ path: path.join(ART, 'run-dark.png'), fullPage: true });
  await page.emulateMedia({ colorScheme: 'light' });
}

async function flatPlots(page, srv, motorId) {
  await openRun(page, srv, motorId, 4);
  const axes = await axesOf(page);
  const att = axes.find(a => /^Attitude/.test(a.title));
  const long = axes.filter(a => a.labels.some(l => l.length > 7));
  check(att && att.labels.length >= 2 && att.labels.every(l => l.length <= 5) && att.max - att.min >= 1,
    'a motor test\'s attitude (exactly 0): short y labels over a readable span', att);
  check(long.length === 0, 'every plot of the motor test has y labels of at most 7 characters', axes.map(a => `${a.title}: ${a.labels.join(' ')}`));
  // Constant and nearly constant series: short labels, ticks that differ.
  const probes = await page.evaluate(async () => {
    const { Chart } = await import('/plots.js');
    const out = [];
    for (const [a, b] of [[0, 0], [1, 1], [1, 1 + 7e-9], [0, 1e-9], [1500, 1500], [4690.841004, 4690.842], [-3.2e-7, 3.2e-7], [0.002, 0.002]]) {
      const div = document.createElement('div');
      div.style.width = '360px';
      document.body.append(div);
      const c = new Chart(div, 'probe', [{ label: 'v', color: '#000' }], ['unit']);
      c.draw([0, 1], [[a, b]]);
      await new Promise(r => setTimeout(r, 50)); // uPlot lays out its axes at its first paint
      const labels = (c.u?.axes[1]._values || []).map(String);
      out.push({ a, b, labels });
      c.destroy();
      div.remove();
    }
    return out;
  });
  const bad = probes.filter(p => p.labels.length < 2 || p.labels.some(l => l.length > 7) || new Set(p.labels).size !== p.labels.length);
  check(bad.length === 0, 'constant and nearly constant series: distinct y labels of at most 7 characters', bad.length ? bad : probes);
  await page.screenshot({ path: path.join(ART, 'run-flat.png'), fullPage: true });
}

async function badNumbers(page, srv) {
  const posts = [];
  const onRequest = r => { if (r.method() === 'POST' && /\/api\/experiments$/.test(new URL(r.url()).pathname)) posts.push(r.url()); };
  page.on('request', onRequest);
  try {
    await page.goto('about:blank');
    await page.goto(`${srv.base}/#/start`);
    await page.waitForSelector('#scenario option[value="step-roll"]', { state: 'attached' });
    await page.selectOption('#scenario', 'step-roll');
    await page.selectOption('#board', 'none');
    const typeInto = async (sel, text) => { await page.fill(sel, ''); await page.locator(sel).pressSequentially(text); };
    const tryStart = async () => {
      const before = await total(srv);
      posts.length = 0;
      await page.click('#start');
      await page.waitForFunction(() => document.querySelector('#start-form .alert.error') || /#\/live\//.test(location.hash),
        null, { timeout: 5000 }).catch(() => {});
      await page.waitForTimeout(300);
      const text = await page.evaluate(() => document.querySelector('#start-form .alert.error')?.textContent ?? null);
      return { text, posted: posts.length, stored: (await total(srv)) - before, url: page.url() };
    };
    await typeInto('#duration', '3e');
    const dur = await page.$eval('#duration', el => ({ value: el.value, bad: el.validity.badInput }));
    const r1 = await tryStart();
    check(dur.bad && dur.value === '' && /Duration \(s\): not a number/.test(r1.text || '') && r1.posted === 0 && r1.stored === 0 &&
      /#\/start/.test(r1.url), 'Duration "3e": refused by name ("Duration (s): not a number"), no POST, no run', { dur, ...r1 });
    await page.fill('#duration', '1');
    await typeInto('input[data-param="step_deg"]', '-');
    const r2 = await tryStart();
    check(/step_deg[^:]*: not a number/.test(r2.text || '') && r2.posted === 0 && r2.stored === 0,
      'step_deg "-": refused by name, no POST, no run', r2);
    await page.screenshot({ path: path.join(ART, 'start-bad-number.png'), fullPage: true });
    await page.fill('input[data-param="step_deg"]', '');
    await page.fill('#duration', '3');
    const r3 = await tryStart(); // an empty field is the default: the run starts
    check(r3.posted === 1 && r3.stored === 1 && /#\/live\//.test(r3.url), 'corrected (left empty: its default), the run starts', r3);
    if (r3.stored === 1) await waitFinal(srv.base, Number(r3.url.match(/#\/live\/(\d+)/)[1]), 30000);
    // Past runs: a threshold the browser cannot read is not applied as none.
    await page.goto(`${srv.base}/#/runs`);
    await page.waitForSelector('#runs-table tbody tr');
    await page.selectOption('#flt-metric', 'rms_error');
    await page.waitForTimeout(300);
    let lists = 0;
    const onList = r => { if (/\/api\/experiments\?/.test(r.url())) lists++; };
    page.on('request', onList);
    await typeInto('#flt-min', '1e');
    await page.click('#filters button[type=submit]');
    await page.waitForTimeout(400);
    page.off('request', onList);
    const text = await page.textContent('#view .alert.error').catch(() => null);
    check(/Metric at least: not a number/.test(text || '') && lists === 0,
      'Past runs, "at least" "1e": refused by name, no list request', { text, lists });
    await page.fill('#flt-min', '');
    await page.selectOption('#flt-metric', '');
  } finally {
    page.off('request', onRequest);
  }
}

async function events(page, srv, virtId) {
  await page.setViewportSize({ width: 390, height: 844 });
  try {
    await page.goto('about:blank');
    await page.goto(`${srv.base}/#/run/${virtId}`);
    await page.waitForSelector('#run-events li');
    const stored = (await request(srv.base, { path: `/api/experiments/${virtId}` })).json.events;
    const got = await page.evaluate(() => {
      const ul = document.querySelector('#run-events');
      const lis = [...ul.querySelectorAll('li')];
      const last = lis[lis.length - 1];
      last.scrollIntoView({ block: 'center' });
      const r = last.getBoundingClientRect(), u = ul.getBoundingClientRect();
      return { n: lis.length, scrolls: ul.scrollHeight > ul.clientHeight + 1, lastText: last.textContent,
        lastInView: r.top >= 0 && r.bottom <= window.innerHeight && r.top >= u.top - 1 && r.bottom <= u.bottom + 1,
        when: lis.map(li => li.querySelector('.when').textContent),
        runT: lis.map(li => li.querySelector('.run-t')?.textContent ?? null) };
    });
    const clock = got.when.every(w => /^\d{2}:\d{2}:\d{2}$/.test(w));
    const runTs = stored.map(e => (Number.isFinite(e.t_s) ? `t = ${e.t_s.toFixed(2)} s` : null));
    check(stored.length >= 8 && got.n === stored.length && !got.scrolls && got.lastInView && got.lastText.includes(stored[stored.length - 1].message),
      `phone: all ${stored.length} events of a virtual-board run shown, the last one in view (no inner scroll)`, got);
    check(clock && runTs.some(Boolean) && same(got.runT, runTs),
      'every event\'s time is its clock time; those in flight say their run time apart ("t = 1.99 s")', { when: got.when, runT: got.runT, runTs });
    await page.screenshot({ path: path.join(ART, 'run-events-phone.png'), fullPage: true });
    // A long list: its first and last events, and a visible button for the rest.
    const fold = await page.evaluate(async () => {
      const { eventList } = await import('/util.js');
      const evs = Array.from({ length: 40 }, (_, i) => ({ at: new Date(Date.UTC(2026, 0, 1, 10, 0, i)).toISOString(),
        t_s: i < 39 ? i / 10 : null, kind: i < 39 ? 'board' : 'status', message: i < 39 ? `message ${i}` : 'aborted: stopped' }));
      const card = document.querySelector('#events');
      const ul = eventList(evs, 'probe-events');
      card.append(ul);
      const texts = () => [...ul.querySelectorAll('li .msg')].map(m => m.textContent);
      const btn = ul.querySelector('button');
      const before = { n: texts().length, last: texts().at(-1), button: btn?.textContent, visible: !!btn && btn.offsetHeight > 0 };
      btn?.click();
      const after = { n: texts().length, inOrder: texts().every((t, i) => t.endsWith(i < 39 ? `message ${i}` : 'aborted: stopped')) };
      ul.remove();
      return { before, after };
    });
    check(fold.before.n < 40 && /aborted: stopped$/.test(fold.before.last) && fold.before.visible && /Show all 40 events/.test(fold.before.button) &&
      fold.after.n === 40 && fold.after.inOrder, 'a long event list shows its end and a "Show all 40 events" button that shows them all, in order', fold);
  } finally {
    await page.setViewportSize({ width: 1280, height: 900 });
  }
}

// The runs table's list request that `action` makes the page send: its query.
async function listQuery(page, action) {
  const [req] = await Promise.all([page.waitForRequest(r => /\/api\/experiments\?/.test(r.url()), { timeout: 10000 }), action()]);
  return new URL(req.url()).searchParams;
}

async function boardFilter(page, srv) {
  await page.goto('about:blank');
  await page.goto(`${srv.base}/#/runs`);
  await page.waitForSelector('#runs-table tbody tr');
  const options = await page.$$eval('#flt-board-list option', os => os.map(o => o.value));
  check(await page.getAttribute('#flt-board', 'list') === 'flt-board-list' && options.includes('none') && options.includes('virtual'),
    'the board filter suggests the boards (from /api/boards and the table)', options);
  await page.fill('#flt-board', 'virt');
  await listQuery(page, () => page.click('#filters button[type=submit]'));
  const none = await page.waitForSelector('#runs-none', { timeout: 5000 }).then(e => e.textContent(), () => null);
  check(/matched exactly/.test(none || '') && /did you mean 'virtual'/.test(none || ''), '"virt" matches no run: the page says names are exact and suggests virtual', none);
  await page.fill('#flt-board', '');
  await listQuery(page, () => page.click('#filters button[type=submit]'));
}

async function urlState(page, srv) {
  await page.goto('about:blank');
  await page.goto(`${srv.base}/#/runs`);
  await page.waitForSelector('#runs-table tbody tr');
  await listQuery(page, () => page.selectOption('#flt-status', 'done'));
  await listQuery(page, () => page.click('#runs-table th[data-sort="rms_error"]'));
  await listQuery(page, () => page.selectOption('#page-size', '10'));
  await listQuery(page, () => page.click('#runs-next'));
  const hash = new URL(page.url()).hash;
  const [q] = await Promise.all([page.waitForRequest(r => /\/api\/experiments\?/.test(r.url()), { timeout: 10000 }).then(r => new URL(r.url()).searchParams),
    page.reload()]);
  await page.waitForSelector('#runs-table tbody tr');
  const shown = { status: await page.inputValue('#flt-status'), per: await page.inputValue('#page-size'),
    range: await page.textContent('#runs-range'),
    sorted: await page.$eval('#runs-table th[data-sort="rms_error"]', th => th.getAttribute('aria-sort')) };
  const sent = Object.fromEntries(['status', 'sort', 'order', 'limit', 'offset'].map(k => [k, q.get(k)]));
  check(/^#\/runs\?/.test(hash) && /status=done/.test(hash) && /sort=rms_error/.test(hash) && /page=2/.test(hash),
    'filter, sort and page are in the URL', hash);
  check(sent.status === 'done' && sent.sort === 'rms_error' && sent.order === 'asc' && sent.limit === '10' && sent.offset === '10' &&
    shown.status === 'done' && shown.per === '10' && shown.sorted === 'ascending' && /^11–/.test(shown.range),
  'reloaded: the same filter, sort and page are applied and shown', { hash, sent, shown });
  // The Past runs link (no query) keeps the list as left; Clear goes back to every run.
  await page.click('.top nav a[data-view="start"]');
  await page.waitForSelector('#start');
  const q2 = await listQuery(page, () => page.click('.top nav a[data-view="runs"]'));
  check(q2.get('status') === 'done' && /status=done/.test(new URL(page.url()).hash), 'back by the Past runs link: the list as it was left', q2.toString());
  await page.waitForSelector('#runs-table tbody tr');
  const q3 = await listQuery(page, () => page.click('#filters button[type=reset]'));
  check(!q3.get('status') && !/status=/.test(new URL(page.url()).hash), 'Clear: the status filter leaves the URL too', new URL(page.url()).hash);
}

const same = (a, b) => a.length === b.length && a.every((x, i) => x === b[i]);

export async function reviewChecks(ctx, browser) {
  // REVIEW_WEB=DIR: the checks against another copy of the page (the one before the
  // fixes, to see each check fail there).
  const web = process.env.REVIEW_WEB ? ['--web', process.env.REVIEW_WEB] : [];
  const srv = await startServer({ args: ['--board', 'virtual', ...web] });
  const page = await browser.newPage();
  const problems = [];
  page.on('pageerror', e => problems.push(e.stack || String(e)));
  page.on('console', m => { if (m.type() === 'error') problems.push(m.text()); });
  try {
    const virt = await post(srv, { scenario: 'step-roll', board: 'virtual', duration_s: 2 });
    const roll = await post(srv, { scenario: 'step-roll', board: 'none', duration_s: 3 });
    const motor = await post(srv, { scenario: 'motor-step', board: 'none', duration_s: 2 });
    for (let i = 0; i < 10; i++) await post(srv, { scenario: 'paper-fig4', board: 'none', duration_s: 0.2 + 0.05 * i });
    await waitFinal(srv.base, motor.json.id, 30000);
    await waitFinal(srv.base, roll.json.id, 30000);
    // Each part on its own: one that throws is counted failed and the next still runs.
    const part = (fn, ...a) => fn(page, srv, ...a).catch(err => check(false, `${fn.name}: no exception`, err.stack));
    await part(darkMode, roll.json.id);
    await part(flatPlots, motor.json.id);
    await part(badNumbers);
    check((await waitFinal(srv.base, virt.json.id, 90000)).status === 'done', 'the virtual-board run is done');
    await part(events, virt.json.id);
    await part(boardFilter);
    await part(urlState);
    check(problems.length === 0, 'review checks: no console or script errors', problems);
  } finally {
    await page.close().catch(() => {});
    await srv.stop();
    fs.rmSync(srv.dir, { recursive: true, force: true });
  }
}
