// browser_test.mjs — the page in a real browser: Debian's chromium driven by
// playwright-core (never a downloaded browser), against a server this test starts.
// Load the page, start a run, watch the progress reach 100 %, see the plots drawn,
// find the run in the table, open it, download its CSV and check the header, compare
// two runs. Every view (start, live while a run goes on, past runs, a run, compare) on
// a laptop (1366x768) and a phone (390x844): nothing wider than the screen, every plot
// inside its card and filling it; a screenshot of each (VIEW-laptop.png, VIEW-phone.png).
// Past runs: Clear, the status, board, date-range (the student's days, in a time zone
// off UTC's date) and metric-threshold filters, a sort both ways, ten per page with
// Next and Previous; each time the rows shown are those the API answers for the page's
// query and those expected from all stored runs. Delete, from the table and from a
// run's page, opens a modal dialog naming the run: Cancel keeps it (table and API), OK
// removes it from the table and the API answers 404. Live, on the virtual board and on
// board none: the plots of attitude against setpoint, altitude, motor PWM and speed,
// link rate (and latency, with a link) each hold points in every series (read from the
// uPlot instances) while the run goes on, and more a moment later; Stop ends the run
// as aborted with its reason shown. A tcp: board (build/tests/hil_peer, the
// test's MAVLink board) asks for the propellers-off confirmation: unticked, the page
// shows the server's refusal; ticked, the stored run has props_off. A run's page lists
// its stored events. The server killed under a live view: the page says it is
// reconnecting, and recovers with the run's final state once the server is back; on a
// phone the header says the server is unreachable. review_checks.mjs: the reviewer's
// findings of issue 6 (dark-mode axes, unreadable numbers, flat plots, events, board
// filter, the list's state in the URL). defect_checks.mjs: the page's known defects of
// issue 6 (Compare… preselects, the selection's count, Back / Forward through Past
// runs, a stale unreachable note, the Start form's labels, duplicate compare ids, small
// numbers, motors across airframes) and the live stream's min/max thinning.
// webfix_checks.mjs: the third review's (a live view across a server restart, Past runs
// when a list fails or goes stale, yaw across ±180°, the Start form's error fields and
// hints, noise and mode shown, axis widths, #/run/, the rate warning). No console error (a CSP violation
// shows up as one) may occur. Screenshots of each view go to tests/artifacts/.
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { spawn } from 'node:child_process';
import { chromium } from 'playwright-core';
import { ROOT, BIN, check, summary, request, sleep, startServer, waitFinal } from '../api/lib.mjs';
import { reviewChecks } from './review_checks.mjs';
import { defectChecks } from './defect_checks.mjs';
import { webfixChecks } from './webfix_checks.mjs';
import { hookCharts } from './charts.mjs';

const ART = path.join(ROOT, 'tests/artifacts');
fs.mkdirSync(ART, { recursive: true });
const shot = (page, name) => page.screenshot({ path: path.join(ART, name), fullPage: true });

// How many pixels of each plot canvas are drawn on (not transparent).
async function plotInk(page, scope) {
  return page.$$eval(`${scope} .plot canvas`, canvases => canvases.map(c => {
    const ctx = c.getContext('2d');
    const d = ctx.getImageData(0, 0, c.width, c.height).data;
    let n = 0;
    for (let i = 3; i < d.length; i += 16) if (d[i] > 0) n++;
    return n;
  }));
}

// The plots' palette (web/plots.js), for telling runs apart by colour.
const palette = ['#1f5fae', '#d1495b', '#2a9d5c', '#e09f1f', '#7b4bb7', '#00798c', '#8d6e63', '#c2185b'];

// Pixels of each plot canvas within a few levels of colour hex (a line's core; its
// antialiased edges blend with the background).
async function colourInk(page, scope, hex) {
  const rgb = [1, 3, 5].map(i => parseInt(hex.slice(i, i + 2), 16));
  return page.$$eval(`${scope} .plot canvas`, (canvases, rgb) => canvases.map(c => {
    const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
    let n = 0;
    for (let i = 0; i < d.length; i += 4)
      if (d[i + 3] > 200 && Math.abs(d[i] - rgb[0]) < 24 && Math.abs(d[i + 1] - rgb[1]) < 24 && Math.abs(d[i + 2] - rgb[2]) < 24) n++;
    return n;
  }), rgb);
}

// The test's MAVLink board behind tcp:127.0.0.1:PORT (it serves one connection).
async function startPeer() {
  const bin = path.join(ROOT, 'build/tests/hil_peer');
  if (!fs.existsSync(bin)) throw new Error(`${bin} is missing: make build/tests/hil_peer`);
  const proc = spawn(bin, [], { stdio: ['ignore', 'pipe', 'ignore'] });
  let out = '';
  proc.stdout.on('data', d => { out += d; });
  for (let i = 0; i < 100 && !/\n/.test(out) && proc.exitCode === null; i++) await sleep(20);
  const port = parseInt(out, 10);
  if (!(port > 0)) { proc.kill('SIGKILL'); throw new Error(`hil_peer gave no port (${out})`); }
  return { port, stop: () => { if (proc.exitCode === null && proc.signalCode === null) proc.kill('SIGKILL'); } };
}

// The same server again (port, store, boards) after it died, as an operator restarts it.
async function restartServer(old, args) {
  for (let attempt = 0; attempt < 40; attempt++) {
    const proc = spawn(BIN, ['serve', '--listen', `127.0.0.1:${old.port}`, '--db', path.join(old.dir, 'hilbench.db'), ...args],
      { cwd: ROOT, stdio: ['ignore', 'pipe', 'pipe'] });
    let log = '';
    proc.stdout.on('data', d => { log += d; });
    proc.stderr.on('data', d => { log += d; });
    const exited = new Promise(r => proc.on('exit', (code, sig) => r({ code, sig })));
    for (let i = 0; i < 100 && proc.exitCode === null; i++) {
      try {
        if ((await request(old.base, { path: '/api/health' })).status === 200) {
          return { ...old, proc, exited, log: () => log,
            async stop(signal = 'SIGTERM') {
              if (proc.exitCode !== null || proc.signalCode !== null) return { code: proc.exitCode };
              proc.kill(signal);
              const t = setTimeout(() => proc.kill('SIGKILL'), 10000);
              const r = await exited;
              clearTimeout(t);
              return r;
            } };
        }
      } catch { /* not yet */ }
      await sleep(50);
    }
    proc.kill('SIGKILL');
    await exited;
    if (!/cannot listen/.test(log)) throw new Error(`server did not restart:\n${log}`);
    await sleep(250); // the old socket may linger a moment
  }
  throw new Error(`port ${old.port} stayed taken`);
}

// How a view sits in the viewport: how far the document is wider than the window, and
// for each plot card whether it, its uPlot and its canvas fit inside (and the chart
// fills most of its card, so it is not drawn at a fixed size that merely happens to fit).
async function layoutOf(page) {
  return page.evaluate(() => {
    const vw = window.innerWidth;
    const plots = [...document.querySelectorAll('#view .plot')].map(card => {
      const c = card.getBoundingClientRect();
      const body = card.querySelector('.plot-body');
      const u = card.querySelector('.uplot')?.getBoundingClientRect();
      const cv = card.querySelector('canvas')?.getBoundingClientRect();
      const bodyW = body ? body.clientWidth : 0;
      const cardFits = c.left >= -0.5 && c.right <= vw + 0.5 && card.scrollWidth <= card.clientWidth + 1;
      return { title: card.dataset.plot, card: [Math.round(c.left), Math.round(c.right)], drawn: !!u,
        fits: cardFits && (!u || (!!cv && u.left >= c.left - 0.5 && u.right <= c.right + 0.5 && cv.right <= c.right + 0.5)),
        fills: !u || (bodyW > 0 && u.width >= 0.8 * bodyW), uplot: u && Math.round(u.width), body: bodyW };
    });
    return { overflow: document.documentElement.scrollWidth - vw, plots };
  });
}

// Each view (start, live, past runs, a run, compare) at one viewport: nothing wider
// than the screen, every plot inside it; a screenshot of each as VIEW-SUFFIX.png.
async function checkViews(page, base, size, suffix, views) {
  await page.setViewportSize(size);
  for (const v of views) {
    await page.goto(`${base}/${v.hash}`);
    await page.waitForFunction(([sel, n]) => document.querySelectorAll(sel).length >= n, [v.ready, v.count || 1], { timeout: 15000 });
    await page.waitForTimeout(400); // the charts' ResizeObserver settles
    const lay = await layoutOf(page);
    check(lay.overflow <= 1, `${v.name} at ${size.width}x${size.height}: nothing wider than the screen`, lay.overflow);
    if (v.plots) {
      const bad = lay.plots.filter(p => !p.fits || !p.fills);
      const drawn = lay.plots.filter(p => p.drawn).length;
      check(drawn >= v.plots && bad.length === 0,
        `${v.name} at ${size.width}x${size.height}: its ${drawn} plots fit the width`, bad.length ? bad : lay.plots);
    }
    if (v.name === 'runs') {
      // A table wider than its card says that it scrolls sideways, until scrolled to its end.
      const cue = () => page.evaluate(() => {
        const w = document.querySelector('#view .table-wrap'), hint = document.querySelector('#runs-scroll-hint');
        return { wider: w.scrollWidth > w.clientWidth + 2, shown: !!hint && !hint.hidden && hint.offsetHeight > 0 };
      });
      const c0 = await cue();
      await page.$eval('#view .table-wrap', w => { w.scrollLeft = w.scrollWidth; });
      await page.waitForTimeout(100);
      const c1 = await cue();
      check(c0.shown === c0.wider && !c1.shown, `runs at ${size.width}x${size.height}: the table ${c0.wider ? 'scrolls sideways and says so (not once scrolled to its end)' : 'fits: no scroll cue'}`, { c0, c1 });
      if (size.width < 500) check(c0.wider, 'on a phone the runs table is wider than the screen (the cue is exercised)', c0);
    }
    await shot(page, `${v.name}-${suffix}.png`);
  }
}

// The runs table's rows (their ids, in order) once it is drawn from the list request
// `action` makes the page send; with that request's query string.
async function listAfter(page, action) {
  const [resp] = await Promise.all([
    page.waitForResponse(r => /\/api\/experiments\?/.test(r.url()) && r.request().method() === 'GET', { timeout: 10000 }),
    action()]);
  const ids = (await resp.json()).experiments.map(e => e.id);
  await page.waitForFunction(want => JSON.stringify([...document.querySelectorAll('#runs-table tbody tr')]
    .map(tr => Number(tr.dataset.id))) === want, JSON.stringify(ids), { timeout: 3000 }).catch(() => {});
  const rows = await page.$$eval('#runs-table tbody tr', trs => trs.map(tr => Number(tr.dataset.id)));
  const u = new URL(resp.url());
  return { rows, query: u.searchParams, search: u.search };
}

// The server's order for a list: by the column (or metric), runs without it last,
// ties by id in the same direction.
function sortRuns(runs, key, order) {
  const dir = order === 'asc' ? 1 : -1;
  const val = e => (key in e ? e[key] : e.metrics?.[key]) ?? null;
  return [...runs].sort((a, b) => {
    const va = val(a), vb = val(b);
    if ((va === null) !== (vb === null)) return va === null ? 1 : -1;
    if (va !== null && va !== vb) return (va < vb ? -1 : 1) * dir;
    return (a.id - b.id) * dir;
  });
}

// A filter, sort or page used on the past-runs page: the rows shown are the ones the
// API answers for the query the page sent, and the ones expected from every stored run
// (`want` picks them; sorted as `sort`, or as the page's query says).
async function checkList(page, base, what, action, { want, sort, offset = 0, limit, params = {} }) {
  const got = await listAfter(page, action);
  const api = (await request(base, { path: `/api/experiments${got.search}` })).json.experiments.map(e => e.id);
  const all = (await request(base, { path: '/api/experiments?limit=1000' })).json.experiments;
  const [key, order] = sort || [got.query.get('sort'), got.query.get('order')];
  const lim = limit || Number(got.query.get('limit'));
  const expected = sortRuns(all.filter(want), key, order).slice(offset, offset + lim).map(e => e.id);
  const sent = Object.entries(params).every(([k, v]) => got.query.get(k) === String(v));
  check(sent && same(got.rows, api) && same(got.rows, expected), what,
    { sent: got.search, shown: got.rows, api, expected });
  return got.rows;
}
const same = (a, b) => a.length === b.length && a.every((x, i) => x === b[i]);

// The charts as drawn, read from their uPlot instances (noted by hookCharts).
const chartData = page => page.evaluate(() => [...(window.hilCharts || [])].filter(c => c.card.isConnected).map(c => ({
  title: c.card.dataset.plot, x: c.u ? c.u.data[0].length : 0,
  series: c.u ? c.u.series.slice(1).map((s, i) => ({ label: s.label,
    points: c.u.data[i + 1].filter(v => v !== null && v !== undefined && Number.isFinite(v)).length })) : [] })));

// The live plots the issue names, each with its series (link latency only on a board
// with a link).
const livePlots = latency => [
  { title: /^Attitude vs setpoint/, series: ['roll', 'roll setpoint', 'pitch', 'pitch setpoint', 'yaw', 'yaw setpoint'] },
  { title: /^Altitude$/, series: ['altitude', 'setpoint'] },
  { title: /^Motor PWM$/, series: [/^M1 /, /^M2 /, /^M3 /, /^M4 /] },
  { title: /^Motor speed$/, series: [/^M1 /, /^M2 /, /^M3 /, /^M4 /] },
  { title: /^Link latency and step rate$/, series: [...(latency ? ['latency (ms)'] : []), 'steps/s (wall clock)'] },
];
// What is missing from the drawn charts: a plot, a series, or points (at least min).
function missingPlots(charts, spec, min) {
  const bad = [];
  for (const p of spec) {
    const c = charts.find(ch => p.title.test(ch.title));
    if (!c) { bad.push(`no plot ${p.title}`); continue; }
    for (const want of p.series) {
      const s = c.series.find(x => (typeof want === 'string' ? x.label === want : want.test(x.label)));
      if (!s || s.points < min) bad.push(`${c.title}: ${want} ${s ? `${s.points} points` : 'missing'}`);
    }
  }
  return bad;
}

// While a run goes on: every named plot drawn with data, and more of it a moment later.
async function checkLivePlots(page, base, rid, latency, what) {
  const spec = livePlots(latency);
  const until = Date.now() + 30000;
  let a = [];
  while (Date.now() < until && missingPlots(a = await chartData(page), spec, 5).length) await page.waitForTimeout(100);
  const runningA = (await request(base, { path: `/api/experiments/${rid}` })).json.status;
  await page.waitForTimeout(700);
  const b = await chartData(page);
  const runningB = (await request(base, { path: `/api/experiments/${rid}` })).json.status;
  const bad = missingPlots(a, spec, 5);
  check(bad.length === 0 && runningA === 'running', `${what}: every plot drawn with data while the run goes on`,
    { bad, status: runningA, plots: a.map(c => `${c.title}: ${c.series.map(s => `${s.label}=${s.points}`).join(', ')}`) });
  const grew = spec.every(p => (b.find(c => p.title.test(c.title))?.x || 0) > (a.find(c => p.title.test(c.title))?.x || 0));
  check(grew && runningB === 'running', `${what}: the plots grow as samples come`,
    { before: a.map(c => c.x), after: b.map(c => c.x), status: runningB });
  // Redrawn about 5 times a second, not at every samples event (about 20 a second).
  const draws = () => page.evaluate(() => Math.max(0, ...[...(window.hilDraws || new Map())]
    .filter(([c]) => c.card.isConnected).map(([, n]) => n)));
  const d0 = await draws();
  await page.waitForTimeout(2000);
  const d1 = await draws();
  const runningC = (await request(base, { path: `/api/experiments/${rid}` })).json.status;
  check(runningC !== 'running' || (d1 - d0 >= 3 && d1 - d0 <= 12), `${what}: each plot redrawn at most about 5 times a second`,
    { draws: d1 - d0, in_ms: 2000, status: runningC });
}

const eventsOf = (page, sel) => page.$$eval(`${sel} li`, lis => lis.map(li => ({
  kind: li.dataset.kind, when: li.querySelector('.when')?.textContent, message: li.querySelector('.msg')?.textContent })));

async function run(ctx, browser) {
  const srv = ctx.srv;
  const page = await browser.newPage();
  const problems = [];
  page.on('console', m => {
    // The runs the test has the server refuse on purpose answer 400.
    if (m.type() !== 'error') return;
    if (/status of 400/.test(m.text()) && m.location().url === `${srv.base}/api/experiments`) return;
    problems.push(`${m.text()} (${m.location().url})`);
  });
  page.on('pageerror', e => problems.push(e.stack || String(e)));

  // A run on the virtual board boots meanwhile; its page is looked at near the end.
  const virt = await request(srv.base, { method: 'POST', path: '/api/experiments',
    body: { scenario: 'step-pitch', board: 'virtual', duration_s: 8 } });
  await page.goto(`${srv.base}/#/live/${virt.json.id}`);
  await hookCharts(page);
  const setUp = await page.waitForFunction(() => /setting up the board/.test(document.querySelector('#live-place')?.textContent || ''),
    null, { timeout: 5000 }).then(() => true, () => false);
  check(setUp, 'while a board sets up, the live view says so', await page.textContent('#live-place').catch(() => null));
  // ... and which step of it (the server's set-up stage), not only "setting up"
  const stageShown = await page.waitForFunction(() => {
    const t = document.querySelector('#live-place')?.textContent || '';
    return /setting up the board: (starting the virtual board|waiting for its heartbeat|reading and setting its gains|priming its estimator|calibrating its level|arming)/.test(t) && t;
  }, null, { timeout: 30000 }).then(x => x.jsonValue(), () => null);
  check(!!stageShown, 'the live view names the board\'s set-up stage', stageShown ?? await page.textContent('#live-place').catch(() => null));
  const said = await page.waitForFunction(() => /hilbench-fw/.test(document.querySelector('#live-messages')?.textContent || ''),
    null, { timeout: 30000 }).then(() => true, () => false);
  check(said, 'the board\'s messages (its build id) appear in the live view as they come',
    await page.textContent('#live-messages').catch(() => null));
  // a run may say up to 200 messages: the live list scrolls in its own box, under the plots' way
  const liveBox = await page.$eval('#live-messages', el => { const c = getComputedStyle(el); return [c.overflowY, parseFloat(c.maxHeight)]; });
  check(liveBox[0] === 'auto' && liveBox[1] > 0 && liveBox[1] < 400, 'the live messages scroll in a bounded box', liveBox);
  await shot(page, 'live-virtual-setup.png');
  // a box too small for what comes next (level, armed, disarmed): it must follow the newest
  // (at its end, as a box that grew from empty is: the page keeps it there)
  await page.$eval('#live-messages', el => { el.style.maxHeight = '2.6em'; el.scrollTop = el.scrollHeight; });
  await checkLivePlots(page, srv.base, virt.json.id, true, 'live, virtual board');
  const follows = await page.waitForFunction(() => {
    const el = document.querySelector('#live-messages');
    return el && el.scrollHeight > el.clientHeight + 8 && /disarmed/.test(el.textContent || '') &&
      el.scrollHeight - el.scrollTop - el.clientHeight < 8 && [el.scrollHeight, el.clientHeight, el.scrollTop];
  }, null, { timeout: 10000 }).then(x => x.jsonValue(), () => null);
  check(!!follows, 'the live messages follow the newest (the end of the list in view, "disarmed" said)', follows ??
    await page.$eval('#live-messages', el => [el.scrollHeight, el.clientHeight, el.scrollTop, el.lastElementChild?.textContent]).catch(() => null));
  await shot(page, 'live-virtual.png');

  // A run to compare with, made through the API.
  const other = await request(srv.base, { method: 'POST', path: '/api/experiments',
    body: { scenario: 'step-roll', board: 'none', duration_s: 4, params: { step_deg: 5 } } });
  await waitFinal(srv.base, other.json.id, 60000);
  // Short runs on board none, enough for two pages of the past-runs table.
  const shorts = [];
  for (let i = 0; i < 8; i++) {
    shorts.push((await request(srv.base, { method: 'POST', path: '/api/experiments',
      body: { scenario: 'paper-fig4', board: 'none', duration_s: 0.2 + 0.1 * i, params: { rpm1: 2000 + 5 * i } } })).json.id);
  }

  // A tcp: board (the test's peer): the server requires props_off for it.
  const boards = (await request(srv.base, { path: '/api/boards' })).json.boards;
  const tcp = boards.find(b => b.kind === 'tcp');
  check(tcp && tcp.props_off_required === true, 'the server lists the tcp board as needing props_off', boards);
  await page.goto(`${srv.base}/#/start`);
  await page.waitForSelector(`#board option[value="${tcp.spec}"]`, { state: 'attached' });
  await page.selectOption('#scenario', 'hover');
  await page.selectOption('#board', tcp.spec);
  check(await page.isVisible('#props-off'), 'a tcp board asks for the propellers-off confirmation');
  await page.fill('#duration', '2');
  let tcpId = 0;
  {
    const before = (await request(srv.base, { path: '/api/experiments?limit=1' })).json.total;
    await page.click('#start');
    await page.waitForSelector('#start-form .alert.error');
    const text = await page.textContent('#start-form .alert.error');
    const after = (await request(srv.base, { path: '/api/experiments?limit=1' })).json.total;
    check(after === before && /real board/.test(text) && /propellers are off/.test(text) && text.includes(tcp.spec),
      'unticked, the run is refused and the server\'s message is shown', text);
    await shot(page, 'start-tcp-refused.png');
    await page.check('#props-off');
    await page.selectOption('#board', 'none');
    await page.selectOption('#board', tcp.spec);
    check(!(await page.isChecked('#props-off')), 'a confirmation given and the board changed: it is asked again');
    await page.check('#props-off');
    await page.click('#start');
    await page.waitForURL(/#\/live\/\d+/, { timeout: 10000 });
    tcpId = Number(page.url().match(/#\/live\/(\d+)/)[1]);
    const e = (await request(srv.base, { path: `/api/experiments/${tcpId}` })).json;
    check(e.board === tcp.spec && e.props_off === true, 'ticked, the run on the tcp board starts and records props_off: true',
      { board: e.board, props_off: e.props_off });
  }
  // A typed spec: the box follows the spec; a tcp: board the bench was not started
  // with is refused with the server's words.
  await page.goto(`${srv.base}/#/start`);
  await page.waitForSelector('#board option[value="__other__"]', { state: 'attached' });
  check(!(await page.isVisible('#board-spec')), 'the spec field is hidden until "other board" is picked');
  await page.selectOption('#board', '__other__');
  check(await page.isVisible('#board-spec'), '"other board" shows a spec field');
  await page.fill('#board-spec', 'virtual');
  check(!(await page.isVisible('#props-off')), 'a typed "virtual" needs no confirmation');
  await page.fill('#board-spec', 'tcp:127.0.0.1:1');
  check(await page.isVisible('#props-off'), 'a typed tcp: spec asks for the confirmation');
  {
    const before = (await request(srv.base, { path: '/api/experiments?limit=1' })).json.total;
    await page.check('#props-off');
    await page.click('#start');
    await page.waitForSelector('#start-form .alert.error');
    const text = await page.textContent('#start-form .alert.error');
    const after = (await request(srv.base, { path: '/api/experiments?limit=1' })).json.total;
    check(after === before && /unknown board 'tcp:127.0.0.1:1'/.test(text), 'a tcp: spec the bench does not drive is refused, with why', text);
  }

  // Flight gains and sensor noise from the Start form: a closed-loop scenario shows
  // the gains (from /api/gains, with their defaults and ranges); one set and noise off
  // reach the stored run (its params and the gains it flew with). A motor test has none.
  {
    await page.goto('about:blank');
    await page.goto(`${srv.base}/#/start`);
    await page.waitForSelector('#scenario option[value="hover"]', { state: 'attached' });
    await page.selectOption('#scenario', 'motor-step');
    check(!(await page.isVisible('#gains')), 'a motor test shows no flight gains');
    await page.selectOption('#scenario', 'hover');
    await page.selectOption('#board', 'none');
    const listed = (await request(srv.base, { path: '/api/gains' })).json.gains;
    check(await page.isVisible('#gains') && !(await page.isVisible('input[data-gain="ATC_RAT_RLL_P"]')),
      'a closed-loop scenario offers the flight gains, folded away');
    await page.click('#gains summary');
    const shown = await page.$$eval('input[data-gain]', els => els.map(e => ({ key: e.dataset.gain, value: e.value, min: e.min, max: e.max })));
    const rll = shown.find(g => g.key === 'ATC_RAT_RLL_P');
    check(shown.length === listed.length && rll && Number(rll.value) === 0.05 && rll.min === '0' && rll.max === '1',
      'opened: every gain with its default and range', { shown: shown.length, listed: listed.length, rll });
    await shot(page, 'start-gains.png');
    await page.fill('input[data-gain="ATC_RAT_RLL_P"]', '0.06');
    check(await page.isChecked('#noise'), 'sensor noise is on by default');
    await page.uncheck('#noise');
    await page.fill('#duration', '1');
    await page.click('#start');
    await page.waitForURL(/#\/live\/\d+/, { timeout: 10000 });
    const gid = Number(page.url().match(/#\/live\/(\d+)/)[1]);
    const e = await waitFinal(srv.base, gid, 30000);
    check(e.status === 'done' && JSON.stringify(e.params) === '{"ATC_RAT_RLL_P":0.06}' && e.provenance?.gains?.ATC_RAT_RLL_P === 0.06 &&
      e.provenance?.gains?.ATC_RAT_PIT_P === 0.05 && e.provenance?.sensor_noise === false,
      'the gain set on the page and noise off are what the run stored and flew with',
      { status: e.status, params: e.params, rll: e.provenance?.gains?.ATC_RAT_RLL_P, noise: e.provenance?.sensor_noise });
    // (deleted again, once its live view has read it: the past-runs checks below count
    // the runs on none)
    await page.waitForSelector('#open-run', { timeout: 20000 });
    await page.waitForLoadState('networkidle');
    await page.goto('about:blank');
    await request(srv.base, { method: 'DELETE', path: `/api/experiments/${gid}`, headers: { 'Content-Type': 'application/json' } });
  }
  // The Live list reads the runs again while it is shown: one started meanwhile appears,
  // and goes once it has ended, without a reload.
  {
    await page.goto(`${srv.base}/#/live`);
    await page.waitForSelector('#live-list');
    const r = await request(srv.base, { method: 'POST', path: '/api/experiments',
      body: { scenario: 'hover', board: 'none', duration_s: 86400, mode: 'realtime' } });
    const appeared = await page.waitForSelector(`#live-list tr[data-id="${r.json.id}"]`, { timeout: 8000 }).then(() => true, () => false);
    check(appeared, 'the Live list shows a run started after it was opened (it polls)');
    await request(srv.base, { method: 'POST', path: `/api/experiments/${r.json.id}/stop`, headers: { 'Content-Type': 'application/json' } });
    await waitFinal(srv.base, r.json.id, 20000);
    const went = await page.waitForSelector(`#live-list tr[data-id="${r.json.id}"]`, { state: 'detached', timeout: 8000 }).then(() => true, () => false);
    check(went, 'and drops it once it has ended');
    await request(srv.base, { method: 'DELETE', path: `/api/experiments/${r.json.id}`, headers: { 'Content-Type': 'application/json' } });
  }

  // The airframe picker offers every airframe, and the run flies the one picked.
  await page.goto('about:blank');
  await page.goto(`${srv.base}/#/start`);
  await page.waitForSelector('#scenario option[value="paper-fig4"]', { state: 'attached' });
  await page.selectOption('#scenario', 'paper-fig4');
  const airframeOpts = await page.$$eval('#airframe option', os => os.map(o => o.value));
  check(airframeOpts.includes('x525') && airframeOpts.includes('paper') && airframeOpts[0] === '' &&
    !(await page.textContent('#airframe')).includes('[object'),
    'the airframe picker lists the default and every airframe', airframeOpts);
  await page.selectOption('#board', 'none');
  await page.selectOption('#airframe', 'x525').catch(() => null);
  await page.fill('#duration', '0.2');
  await page.click('#start');
  const picked = await page.waitForURL(/#\/live\/\d+/, { timeout: 10000 }).then(() => Number(page.url().match(/#\/live\/(\d+)/)[1]), () => 0);
  const pickedRun = picked ? await waitFinal(srv.base, picked, 30000) : null;
  check(pickedRun?.airframe === 'x525', 'a run started with airframe x525 picked flies x525', pickedRun?.airframe);
  if (picked) // out of the way of the table's paging checks below
    await request(srv.base, { method: 'DELETE', path: `/api/experiments/${picked}`, headers: { 'Content-Type': 'application/json' } });

  await page.goto('about:blank'); // the same hash again would not draw the view anew
  await page.goto(`${srv.base}/#/start`);
  await page.waitForSelector('#scenario option[value="step-roll"]', { state: 'attached' });
  check(await page.title() === 'hilbench', 'page loads');
  await page.selectOption('#scenario', 'step-roll');
  const paramCount = await page.$$eval('input[data-param]', els => els.length);
  check(paramCount >= 2, 'scenario parameters shown with defaults', paramCount);
  // (the kernel's console is listed but disabled: never a board to pick)
  const serialSpec = await page.$eval('#board', sel => [...sel.options].find(o => o.dataset.kind === 'serial' && !o.disabled)?.value);
  check(await page.$eval('#board', sel => [...sel.options].filter(o => / the kernel's console/.test(o.textContent)).every(o => o.disabled)),
    'a kernel console port is listed disabled');
  if (serialSpec) {
    const before = (await request(srv.base, { path: '/api/experiments?limit=1' })).json.total;
    await page.selectOption('#board', serialSpec);
    check(await page.isVisible('#props-off'), 'a real board asks for the propellers-off confirmation');
    await page.click('#start');
    await page.waitForSelector('#start-form .alert.error');
    const after = (await request(srv.base, { path: '/api/experiments?limit=1' })).json.total;
    check(after === before, 'without the confirmation nothing starts');
    await shot(page, 'start-serial.png');
  } else {
    console.log('note: no serial port listed; the propellers-off dialog is not exercised');
  }
  await page.selectOption('#board', 'none');
  check(!(await page.isVisible('#props-off')), 'board none needs no confirmation');
  {
    const before = (await request(srv.base, { path: '/api/experiments?limit=1' })).json.total;
    await page.fill('#seed', '9007199254740993'); // 2^53 + 1: a double would round it
    await page.click('#start');
    await page.waitForSelector('#start-form .alert.error');
    const text = await page.textContent('#start-form .alert.error');
    const after = (await request(srv.base, { path: '/api/experiments?limit=1' })).json.total;
    check(after === before && /seed/i.test(text), 'a seed the page cannot send exactly is refused with a message', text);
    await page.fill('#seed', '1');
  }
  // A run that lasts 4 s of wall clock (real time on none), so the bar is watched moving
  // while it goes, not only set to 100 % at its end.
  await page.fill('#duration', '4');
  await page.selectOption('#mode', 'realtime');
  await shot(page, 'start.png');
  await page.click('#start');
  await page.waitForURL(/#\/live\/\d+/, { timeout: 10000 });
  const id = Number(page.url().match(/#\/live\/(\d+)/)[1]);
  check(id > 0, 'Start leads to the live view', page.url());
  await hookCharts(page);

  const seen = [], ariaOff = [];
  const until = Date.now() + 30000;
  while (Date.now() < until) {
    const [pct, now] = await page.evaluate(() => [document.querySelector('#live-pct')?.textContent ?? null,
      document.querySelector('#live-progress')?.getAttribute('aria-valuenow') ?? null]).catch(() => [null, null]);
    const v = pct === null ? NaN : parseInt(pct, 10);
    if (Number.isFinite(v) && String(v) !== now) ariaOff.push([v, now]);
    if (Number.isFinite(v) && seen[seen.length - 1] !== v) seen.push(v);
    if (v === 100) break;
    await page.waitForTimeout(40);
  }
  check(ariaOff.length === 0 && await page.getAttribute('#live-progress', 'aria-valuemax') === '100',
    'the progress bar\'s aria-valuenow says the percentage shown (0 to 100)', ariaOff.slice(0, 5));
  const mid = seen.filter(v => v > 0 && v < 100);
  check(mid.length >= 3 && seen.every((v, i) => i === 0 || v >= seen[i - 1]) && seen[seen.length - 1] === 100,
    'the progress bar moves through the run (values strictly between 0 and 100 %, never back) and reaches 100 %', seen);
  await page.waitForSelector('#open-run', { timeout: 20000 });
  check((await page.textContent('#live-status')).includes('done'), 'status shows done');
  await page.waitForTimeout(400);
  // At the end the full run is drawn and stays: no redraw still pending from the last
  // samples event draws the live columns over it (every chart holds the fetched points).
  const full = (await request(srv.base, { path: `/api/experiments/${id}/samples?fields=t_s&max_points=2000` })).json;
  const drawnAs = await page.evaluate(() => { const p = document.querySelector('#view .grid.plots');
    return p ? { drawn: p.dataset.drawn, points: Number(p.dataset.fullPoints) } : null; });
  const endCharts = (await chartData(page)).filter(c => c.title);
  check(drawnAs?.drawn === 'full' && drawnAs.points === full.columns.t_s.length && endCharts.length >= 4 &&
    endCharts.every(c => c.x === full.columns.t_s.length),
  'after the end the plots hold the full run as fetched (drawn last, every chart its points)',
  { drawnAs, full: full.columns.t_s.length, charts: endCharts.map(c => `${c.title}: ${c.x}`) });
  const inkLive = await plotInk(page, '#view');
  check(inkLive.length >= 4 && inkLive.filter(n => n > 200).length >= 4, 'live plots drawn (canvas present and non-empty)', inkLive);
  await shot(page, 'live.png');

  await page.goto(`${srv.base}/#/runs`);
  check(await page.waitForSelector(`#runs-table tr[data-id="${id}"]`, { timeout: 10000 }).then(() => true, () => false),
    'the run is in the table');
  await page.click('#runs-table th[data-sort="id"]');
  await page.waitForTimeout(300);
  const firstAsc = await page.$eval('#runs-table tbody tr', tr => Number(tr.dataset.id));
  check(firstAsc === Math.min(id, other.json.id, virt.json.id), 'sorting by id (ascending after a click)', firstAsc);
  await page.selectOption('#flt-scenario', 'step-roll');
  await page.waitForTimeout(300);
  const scen = await page.$$eval('#runs-table tbody tr td:nth-child(3)', tds => tds.map(t => t.textContent));
  check(scen.length >= 2 && scen.every(s => s === 'step-roll'), 'filter by scenario', scen);
  await shot(page, 'runs.png');

  await page.click(`#runs-table tr[data-id="${id}"] a`);
  await page.waitForSelector('#metrics');
  await page.waitForFunction(() => document.querySelectorAll('.plot canvas').length >= 4);
  await page.waitForTimeout(300);
  const inkRun = await plotInk(page, '#view');
  check(inkRun.filter(n => n > 200).length >= 4, 'run page plots drawn', inkRun);
  const metricsText = await page.textContent('#metrics');
  check(/overshoot|rise/i.test(metricsText), 'run page shows metrics', metricsText.slice(0, 120));
  const labels = await page.$$eval('.plot .u-legend .u-label', els => els.map(e => e.textContent));
  check(labels.some(l => /M1 front-right/.test(l)), 'motors labelled by position', labels.filter(l => /^M/.test(l)));
  await shot(page, 'run.png');

  const [download] = await Promise.all([page.waitForEvent('download'), page.click('#download-csv')]);
  const file = await download.path();
  const head = fs.readFileSync(file, 'utf8').split('\n')[0];
  check(head.startsWith('t_s,x_m,y_m,z_m,alt_m,'), 'downloaded CSV has the vocabulary header', head.slice(0, 50));
  {
    const [dl] = await Promise.all([page.waitForEvent('download'), page.click('#download-json')]);
    let doc = null;
    try { doc = JSON.parse(fs.readFileSync(await dl.path(), 'utf8')); } catch (err) { doc = { parseError: String(err) }; }
    const stored = (await request(srv.base, { path: `/api/experiments/${id}` })).json;
    const fields = doc?.fields || [];
    check(dl.suggestedFilename() === `hilbench-${id}.json` && doc?.experiment?.id === id && doc.experiment.scenario === stored.scenario &&
      fields.join(',') === head.trim() && Array.isArray(doc.rows) && doc.rows.length === stored.samples && doc.rows.length > 0 &&
      doc.rows.every(r => Array.isArray(r) && r.length === fields.length) && doc.rows.every((r, i) => i === 0 || r[0] > doc.rows[i - 1][0]),
    'downloaded JSON: {experiment, fields (the CSV\'s columns), rows (every stored row, in time order)}',
    { name: dl.suggestedFilename(), keys: doc && Object.keys(doc), id: doc?.experiment?.id, fields: fields.length, rows: doc?.rows?.length, samples: stored.samples });
  }

  await page.goto(`${srv.base}/#/runs`);
  await page.waitForSelector(`#runs-table tr[data-id="${id}"]`);
  await page.check(`#runs-table tr[data-id="${id}"] input[type=checkbox]`);
  await page.check(`#runs-table tr[data-id="${other.json.id}"] input[type=checkbox]`);
  await hookCharts(page);
  await page.click('#compare-selected');
  await page.waitForURL(/#\/compare\//);
  await page.waitForFunction(() => document.querySelectorAll('#compare-plots .plot canvas').length >= 4);
  await page.waitForTimeout(300);
  const inkCmp = await plotInk(page, '#compare-plots');
  check(inkCmp.filter(n => n > 200).length >= 4, 'compare plots drawn', inkCmp);
  const series = await page.$eval('#compare-plots .plot', p => p.querySelectorAll('.u-legend .u-series').length);
  check(series === 3, 'two runs overlaid (x + 2 series)', series);
  {
    // Each run is in each plot: its series (shown) holds every point the API answers
    // for it, and the second run's colour is drawn on every canvas (it is drawn last,
    // so nothing covers it).
    const cmpIds = page.url().match(/#\/compare\/([\d,]+)/)[1].split(',').map(Number);
    const vars = { Roll: 'roll_rad', Pitch: 'pitch_rad', Yaw: 'yaw_rad', Altitude: 'alt_m', 'Motor 1 PWM': 'pwm1_us', 'Motor 1 speed': 'rpm1' };
    const want = {};
    for (const rid of cmpIds) {
      const sm = (await request(srv.base, { path: `/api/experiments/${rid}/samples?fields=${Object.values(vars).join(',')}&max_points=2000` })).json;
      want[rid] = Object.fromEntries(Object.values(vars).map(f => [f, sm.columns[f].filter(v => v !== null).length]));
    }
    const drawn = await page.evaluate(() => [...(window.hilCharts || [])].filter(c => c.card.isConnected && c.u &&
      c.card.closest('#compare-plots')).map(c => ({ title: c.card.dataset.plot,
      series: c.u.series.slice(1).map((s, i) => ({ label: s.label, show: s.show, stroke: typeof s.stroke === 'function' ? s.stroke(c.u, i + 1) : s.stroke,
        points: c.u.data[i + 1].filter(v => v !== null && v !== undefined && Number.isFinite(v)).length })) })));
    const bad = [];
    for (const [title, field] of Object.entries(vars)) {
      const c = drawn.find(x => x.title === title);
      if (!c) { bad.push(`no ${title} plot`); continue; }
      cmpIds.forEach((rid, k) => {
        const sr = c.series.find(x => x.label.startsWith(`#${rid} `));
        if (!sr || !sr.show || sr.points !== want[rid][field] || !(sr.points > 10) || sr.stroke !== palette[k])
          bad.push(`${title}: run #${rid} ${sr ? `${sr.points} of ${want[rid][field]} points, show ${sr.show}, ${sr.stroke}` : 'missing'}`);
      });
    }
    check(cmpIds.length === 2 && bad.length === 0, 'compare: every plot holds both runs, each with all its points, in its own colour', bad);
    const second = await colourInk(page, '#compare-plots', palette[1]);
    const titles = await page.$$eval('#compare-plots .plot', cards => cards.map(c => (c.querySelector('canvas') ? c.dataset.plot : null)));
    const thin = titles.map((t, i) => [t, second[i]]).filter(([t, n]) => t && t in vars && !(n > 30));
    check(second.length >= 6 && thin.length === 0, 'compare: the second run\'s colour is drawn on every plot', titles.map((t, i) => `${t}: ${second[i]}`));
  }
  await shot(page, 'compare.png');

  // The steps/s (wall clock) plot says something only where the wall clock paces the
  // run: a lockstep run on none has none of it; a real-time one on none keeps it.
  {
    const titles = async rid => {
      await page.goto(`${srv.base}/#/run/${rid}`);
      await page.waitForFunction(() => document.querySelectorAll('.plot canvas').length >= 4, null, { timeout: 15000 });
      return page.$$eval('#view .plot', cards => cards.map(c => c.dataset.plot));
    };
    const lock = await titles(other.json.id), rt = await titles(id);
    check(!lock.some(t => /step rate/.test(t)) && lock.length === 4, 'a lockstep run on none: no step-rate plot', lock);
    check(rt.some(t => /step rate/.test(t)), 'a real-time run on none: the step-rate plot', rt);
    // an error metric of a step-roll run says its unit, and the angle in degrees as the plots
    await titles(other.json.id);
    const metricsText = await page.textContent('#view').catch(() => '');
    check(/rms error\s*[-\d.e]+ rad \([-\d.e]+°\)/.test(metricsText), 'a step-roll run\'s rms error shows rad and degrees',
      (metricsText.match(/rms error[^a-z]{0,40}[a-z°()\d. ]{0,20}/) || [metricsText.slice(0, 200)])[0]);
  }

  // A long run watched live, a second one queued behind it: its place shows, Cancel
  // cancels it, Stop stops the first.
  const long = await request(srv.base, { method: 'POST', path: '/api/experiments',
    body: { scenario: 'step-roll', board: 'none', duration_s: 86400, mode: 'realtime' } });
  const queued = await request(srv.base, { method: 'POST', path: '/api/experiments',
    body: { scenario: 'hover', board: 'none', duration_s: 2 } });
  await page.goto(`${srv.base}/#/live/${queued.json.id}`);
  await page.waitForFunction(() => /in line/.test(document.querySelector('#live-place')?.textContent || ''));
  check((await page.textContent('#live-place')).includes('1st in line'), 'a queued run shows its place',
    await page.textContent('#live-place'));
  check((await page.textContent('#stop')) === 'Cancel', 'a queued run offers Cancel');
  await shot(page, 'queued.png');
  await page.click('#stop');
  const cancelled = await page.waitForFunction(() => /aborted/.test(document.querySelector('#live-status')?.textContent || ''),
    null, { timeout: 10000 }).then(() => true, () => false);
  check(cancelled && (await request(srv.base, { path: `/api/experiments/${queued.json.id}` })).json.status === 'aborted',
    'Cancel ends the queued run (aborted, shown and stored)');
  await page.goto(`${srv.base}/#/live/${long.json.id}`);
  await page.waitForFunction(() => parseInt(document.querySelector('#live-pct')?.textContent || '0', 10) >= 0 &&
    document.querySelectorAll('.plot canvas').length >= 4, null, { timeout: 15000 });
  await hookCharts(page); // this page may be a new document (charts drawn already note themselves at their next draw)
  await checkLivePlots(page, srv.base, long.json.id, false, 'live, board none');
  const inkRunning = await plotInk(page, '#view');
  check(inkRunning.filter(n => n > 200).length >= 3, 'plots grow while the run goes on', inkRunning);
  check((await page.textContent('#live-status')).includes('running'), 'status shows running');
  await shot(page, 'live-running.png');

  // Every view on a laptop and on a phone, the live one while this run goes on.
  await waitFinal(srv.base, virt.json.id, 120000); // compared too, for its link latency
  const views = [
    { name: 'start', hash: '#/start', ready: '#start' },
    { name: 'live', hash: `#/live/${long.json.id}`, ready: '#view .plot canvas', count: 5, plots: 5 },
    { name: 'runs', hash: '#/runs', ready: '#runs-table tbody tr' },
    { name: 'run', hash: `#/run/${id}`, ready: '#view .plot canvas', count: 5, plots: 5 },
    { name: 'compare', hash: `#/compare/${id},${other.json.id},${virt.json.id}`, ready: '#compare-plots .plot canvas', count: 7, plots: 7 },
  ];
  await checkViews(page, srv.base, { width: 1366, height: 768 }, 'laptop', views);
  await checkViews(page, srv.base, { width: 390, height: 844 }, 'phone', views);
  await page.setViewportSize({ width: 1280, height: 900 });
  check((await request(srv.base, { path: `/api/experiments/${long.json.id}` })).json.status === 'running',
    'the live run was still running while its view was looked at');
  await page.goto(`${srv.base}/#/live/${long.json.id}`);
  await page.waitForFunction(() => document.querySelectorAll('.plot canvas').length >= 4, null, { timeout: 15000 });
  await page.click('#stop');
  await page.waitForSelector('#open-run', { timeout: 20000 });
  {
    const stored = (await request(srv.base, { path: `/api/experiments/${long.json.id}` })).json;
    const notes = await page.textContent('#view .card');
    check(stored.status === 'aborted' && (await page.textContent('#live-status')).includes('aborted'),
      'Stop ends the run as aborted (stored and shown)', stored.status);
    check(!!stored.reason && notes.includes(`Ended: ${stored.reason}.`) && !(await page.isVisible('#stop')),
      'the live view shows why it ended, and no Stop button', { reason: stored.reason, notes });
  }
  {
    await page.goto(`${srv.base}/#/run/${long.json.id}`);
    await page.waitForSelector('#events');
    const shown = await eventsOf(page, '#run-events');
    const stored = (await request(srv.base, { path: `/api/experiments/${long.json.id}` })).json;
    check(stored.events.length > 0 && shown.length === stored.events.length,
      'the aborted run\'s page lists every stored event', { shown: shown.length, stored: stored.events.length });
    check(shown.some(e => e.kind === 'status' && /^aborted: /.test(e.message) && e.message.includes(stored.reason)),
      'its reason is there as a status event', shown);
    check(shown.every(e => e.when && e.kind), 'each event has its time and kind', shown);
  }

  // The tcp board's run: its page shows what the board said and how the run went.
  const te = await waitFinal(srv.base, tcpId, 60000);
  check(te.status === 'done', 'the run on the tcp board finishes', `${te.status} ${te.reason}`);
  await page.goto(`${srv.base}/#/run/${tcpId}`);
  await page.waitForSelector('#run-events');
  {
    const shown = await eventsOf(page, '#run-events');
    check(shown.some(e => e.kind === 'board' && /hilbench-peer/.test(e.message)), 'the tcp run\'s page shows the board\'s messages', shown);
    check(shown.some(e => e.kind === 'status' && e.message === 'running') && shown.some(e => e.kind === 'status' && e.message === 'done'),
      'and its status changes', shown);
    check((await page.textContent('#view')).includes('confirmed'), 'the run page says the propellers-off confirmation was given');
    const box = await page.$eval('#run-events', el => ({ scrolls: el.scrollHeight > el.clientHeight + 1, items: el.children.length }));
    check(!box.scrolls && box.items === shown.length, 'the event list shows every event, with no inner scroll', box);
    await shot(page, 'run-events.png');
  }

  // The virtual board's run: link latency is drawn too, and the board's messages listed.
  const ve = await waitFinal(srv.base, virt.json.id, 120000);
  check(ve.status === 'done', 'the run on the virtual board completes', `${ve.status} ${ve.reason}`);
  {
    await page.goto(`${srv.base}/#/run/${virt.json.id}`);
    await page.waitForFunction(() => document.querySelectorAll('.plot canvas').length >= 5, null, { timeout: 15000 }).catch(() => {});
    await page.waitForTimeout(300);
    check(await page.$eval('#view .titlebar .badge', b => b.dataset.status).catch(() => null) === 'done',
      'virtual board run: its page says done');
    const inkV = await plotInk(page, '#view');
    check(inkV.length >= 5 && inkV.every(n => n > 200), 'virtual board run: every plot drawn, link latency included', inkV);
    const shown = await eventsOf(page, '#run-events');
    check(shown.some(e => e.kind === 'board' && /hilbench-fw/.test(e.message)), 'virtual board run: the board\'s messages listed', shown);
    await shot(page, 'run-virtual.png');
  }

  // Past runs: each filter, a sort both ways and the pager, against what is stored.
  for (const sid of shorts) await waitFinal(srv.base, sid, 30000);
  {
    await page.goto(`${srv.base}/#/runs`);
    await page.waitForSelector('#runs-table tbody tr');
    const L = (what, action, opts) => checkList(page, srv.base, what, action, opts);
    await L('Clear shows every run', () => page.click('#filters button[type=reset]'), { want: () => true });
    const aborted = await L('filter by status (aborted)', () => page.selectOption('#flt-status', 'aborted'),
      { want: e => e.status === 'aborted', params: { status: 'aborted' } });
    check(aborted.includes(long.json.id) && aborted.includes(queued.json.id), 'the stopped and the cancelled run are the aborted ones', aborted);
    await L('status any again', () => page.selectOption('#flt-status', ''), { want: () => true });
    const byBoard = async spec => {
      await page.fill('#flt-board', spec);
      return L(`filter by board (${spec})`, () => page.click('#filters button[type=submit]'),
        { want: e => e.board === spec, params: { board: spec } });
    };
    check(same(await byBoard('virtual'), [virt.json.id]), 'board virtual: its one run');
    check(same(await byBoard(tcp.spec), [tcpId]), 'board tcp: its one run');
    await page.fill('#flt-board', '');

    // Dates are the student's days (the browser runs in a zone whose date is not UTC's).
    const localDate = (iso, addDays = 0) => page.evaluate(([t, n]) => {
      const d = new Date(t); d.setDate(d.getDate() + n);
      return `${d.getFullYear()}-${String(d.getMonth() + 1).padStart(2, '0')}-${String(d.getDate()).padStart(2, '0')}`;
    }, [iso, addDays]);
    const all = (await request(srv.base, { path: '/api/experiments?limit=1000' })).json.experiments;
    const dayOf = new Map();
    for (const e of all) dayOf.set(e.id, await localDate(e.created_at));
    const today = await localDate(all[0].created_at);
    const utcToday = all[0].created_at.slice(0, 10);
    check(today !== utcToday, 'the browser\'s date is not UTC\'s (so a UTC-day filter would be caught)', { today, utcToday });
    const byDates = async (since, until, want, what) => {
      await page.fill('#flt-since', since);
      await page.fill('#flt-until', until);
      return L(what, () => page.click('#filters button[type=submit]'), { want });
    };
    const onDay = await byDates(today, today, e => dayOf.get(e.id) === today, `date range ${today} to ${today} (local; UTC says ${utcToday})`);
    check(onDay.length >= 10, 'the runs made today are in that range', onDay.length);
    check((await byDates(await localDate(all[0].created_at, 1), '', e => dayOf.get(e.id) > today, 'from tomorrow: none')).length === 0,
      'nothing is from tomorrow');
    await byDates('', await localDate(all[0].created_at, -1), e => dayOf.get(e.id) < today, 'until yesterday: none of today\'s');
    await page.fill('#flt-until', '');

    // A metric threshold between the stored values, at least then at most.
    const rms = [...new Set(all.map(e => e.metrics?.rms_error).filter(v => typeof v === 'number'))].sort((a, b) => a - b);
    check(rms.length >= 3, 'runs with an rms error to filter on', rms);
    const th = (rms[Math.floor(rms.length / 2) - 1] + rms[Math.floor(rms.length / 2)]) / 2;
    await L('metric picked, no bound yet: every run', () => page.selectOption('#flt-metric', 'rms_error'), { want: () => true });
    await page.fill('#flt-min', String(th));
    const atLeast = await L(`rms error at least ${th}`, () => page.click('#filters button[type=submit]'),
      { want: e => e.metrics?.rms_error >= th, params: { min_rms_error: th } });
    await page.fill('#flt-min', '');
    await page.fill('#flt-max', String(th));
    const atMost = await L(`rms error at most ${th}`, () => page.click('#filters button[type=submit]'),
      { want: e => e.metrics?.rms_error <= th, params: { max_rms_error: th } });
    check(atLeast.length > 0 && atMost.length > 0, 'the threshold splits the runs', { atLeast, atMost });
    await page.fill('#flt-max', '');
    await listAfter(page, () => page.selectOption('#flt-metric', '')); // its own request, before the next

    // Board none: sorted by duration both ways, then paged by ten.
    await page.fill('#flt-board', 'none');
    const none = e => e.board === 'none';
    await L('filter by board (none)', () => page.click('#filters button[type=submit]'), { want: none, params: { board: 'none' } });
    await L('sort by duration, ascending', () => page.click('#runs-table th[data-sort="duration_s"]'),
      { want: none, sort: ['duration_s', 'asc'], params: { sort: 'duration_s', order: 'asc' } });
    await L('sort by duration again: descending', () => page.click('#runs-table th[data-sort="duration_s"]'),
      { want: none, sort: ['duration_s', 'desc'], params: { sort: 'duration_s', order: 'desc' } });
    const nNone = all.filter(none).length;
    check(nNone > 10, 'more runs on board none than one page of ten', nNone);
    const first = await L('ten per page: the first ten', () => page.selectOption('#page-size', '10'),
      { want: none, sort: ['duration_s', 'desc'], limit: 10, params: { limit: 10, offset: 0 } });
    check(await page.isDisabled('#runs-prev') && !(await page.isDisabled('#runs-next')), 'on the first page: Next, no Previous');
    await L('Next: the rest', () => page.click('#runs-next'),
      { want: none, sort: ['duration_s', 'desc'], offset: 10, limit: 10, params: { limit: 10, offset: 10 } });
    check((await page.textContent('#runs-range')) === `11–${nNone} of ${nNone}` && await page.isDisabled('#runs-next') &&
      !(await page.isDisabled('#runs-prev')), 'the last page says where it is; no Next', await page.textContent('#runs-range'));
    await shot(page, 'runs-page2.png');
    const back = await L('Previous: the first ten again', () => page.click('#runs-prev'),
      { want: none, sort: ['duration_s', 'desc'], limit: 10, params: { limit: 10, offset: 0 } });
    check(same(back, first), 'the same first page', { first, back });
    // An answer that comes late (a slow network, a busy server) is dropped once a newer
    // request was made: Next's answer held back, a sort clicked meanwhile; the table and
    // the pager show the sort's answer only, also after the older one has come.
    {
      const held = u => /\/api\/experiments\?/.test(u.href) && u.searchParams.get('offset') === '10';
      let heldBack = 0;
      await page.route(held, async r => { heldBack++; await sleep(1500); await r.continue().catch(() => {}); });
      await page.click('#runs-next');
      await sleep(100);
      const sorted = await L('a sort clicked while Next\'s answer is held back: the sort\'s rows',
        () => page.click('#runs-table th[data-sort="id"]'),
        { want: none, sort: ['id', 'desc'], limit: 10, params: { sort: 'id', order: 'desc', offset: 0 } });
      await sleep(2000); // the held-back answer has come by now
      const rows = await page.$$eval('#runs-table tbody tr', trs => trs.map(tr => Number(tr.dataset.id)));
      const range = await page.textContent('#runs-range');
      check(heldBack === 1 && same(rows, sorted) && range === `1–10 of ${nNone}`,
        'and the older answer, come later, is not drawn over it (rows and range)', { rows, sorted, range, heldBack });
      await page.unroute(held);
    }
    await listAfter(page, () => page.selectOption('#page-size', '25'));
    await page.fill('#flt-board', '');
    await listAfter(page, () => page.click('#filters button[type=submit]'));
  }

  // Delete asks first, in a modal dialog naming the run: Cancel keeps the run (in the
  // table and the API), OK removes it from both. From the table, then from a run's page.
  const dialogState = () => page.$eval('#confirm', d => ({ open: d.open, modal: d.matches(':modal'),
    text: d.querySelector('#confirm-text').textContent }));
  const status = async rid => (await request(srv.base, { path: `/api/experiments/${rid}` })).status;
  const answer = async button => { if ((await dialogState()).open) await page.click(button); };
  const inList = async rid => (await request(srv.base, { path: '/api/experiments?limit=1000' })).json.experiments.some(e => e.id === rid);
  {
    const rid = shorts[0];
    await page.goto(`${srv.base}/#/runs`);
    await page.waitForSelector(`#runs-table tr[data-id="${rid}"]`);
    await page.click(`#runs-table tr[data-id="${rid}"] button.danger`);
    const asked = await dialogState();
    check(asked.open && asked.modal && asked.text.includes(`#${rid}`) && /cannot be undone/.test(asked.text),
      'Delete in the table asks first, in a modal dialog naming the run', asked);
    await shot(page, 'delete-confirm.png');
    await answer('#confirm button[value=cancel]');
    await page.waitForTimeout(300);
    check(!(await dialogState()).open && await page.$(`#runs-table tr[data-id="${rid}"]`) !== null &&
      await status(rid) === 200 && await inList(rid), 'Cancel: the dialog closes, the run stays in the table and the API');
    if (await page.$(`#runs-table tr[data-id="${rid}"]`)) await page.click(`#runs-table tr[data-id="${rid}"] button.danger`);
    check((await dialogState()).open, 'Delete again asks again');
    await answer('#confirm-ok');
    const gone = await page.waitForSelector(`#runs-table tr[data-id="${rid}"]`, { state: 'detached', timeout: 5000 }).then(() => true, () => false);
    check(gone && await page.$('#runs-table tbody tr') !== null, 'OK: the run leaves the table (the others stay)');
    check(await status(rid) === 404 && !(await inList(rid)), 'and the API answers 404 for it', await status(rid));
  }
  {
    // The last row of the last page deleted: the page before is shown, not an empty one.
    await page.fill('#flt-board', 'none');
    await listAfter(page, () => page.click('#filters button[type=submit]'));
    await listAfter(page, () => page.selectOption('#page-size', '10'));
    const all = (await request(srv.base, { path: '/api/experiments?board=none&limit=1000&sort=id&order=desc' })).json.experiments;
    const idAsc = () => page.$eval('#runs-table th[data-sort="id"]', th => th.classList.contains('sorted') && th.classList.contains('asc'));
    for (let i = 0; i < 2 && !(await idAsc()); i++) await listAfter(page, () => page.click('#runs-table th[data-sort="id"]'));
    const rows = (await listAfter(page, () => page.click('#runs-next'))).rows;
    const rid = rows[rows.length - 1];
    check(all.length === 11 && rows.length === 1 && rid === all[0].id, 'ten per page, by id: the last page holds one run', { rows, total: all.length });
    await page.click(`#runs-table tr[data-id="${rid}"] button.danger`);
    const after = await listAfter(page, () => answer('#confirm-ok'));
    await page.waitForFunction(() => document.querySelectorAll('#runs-table tbody tr').length > 0, null, { timeout: 3000 }).catch(() => {});
    const shown = await page.$$eval('#runs-table tbody tr', trs => trs.map(tr => Number(tr.dataset.id)));
    check(await status(rid) === 404 && same(shown, all.slice(1).map(e => e.id).reverse()) &&
      (await page.textContent('#runs-range')) === '1–10 of 10',
      'its one run deleted: the first page is shown again', { shown, range: await page.textContent('#runs-range'), first: after.rows });
  }
  {
    const rid = other.json.id;
    // ended first: a page opened on an active run reads it again as it ends, and a
    // read in flight as the run is deleted is a 404 the console shows
    await waitFinal(srv.base, rid, 30000);
    await page.goto(`${srv.base}/#/run/${rid}`);
    await page.waitForSelector('#delete-run');
    await page.click('#delete-run');
    const asked = await dialogState();
    check(asked.open && asked.modal && asked.text.includes(`#${rid}`), 'Delete on a run\'s page asks first', asked);
    await answer('#confirm button[value=cancel]');
    await page.waitForTimeout(300);
    check(await status(rid) === 200 && /#\/run\//.test(page.url()), 'cancelled: the run is kept, its page stays');
    if (await page.$('#delete-run')) await page.click('#delete-run');
    await answer('#confirm-ok');
    await page.waitForURL(/#\/runs/);
    await page.waitForSelector('#runs-table tbody tr');
    check(await page.$(`#runs-table tr[data-id="${rid}"]`) === null && await status(rid) === 404,
      'confirmed: back at the table, which no longer lists it; the API answers 404', await status(rid));
  }

  // The sortable headers from the keyboard: a tab stop each, Enter or Space sorts,
  // aria-sort says how, and the focus stays on the header.
  {
    await page.goto(`${srv.base}/#/runs`);
    await page.waitForSelector('#runs-table th[data-sort="id"]');
    const tabbable = await page.$$eval('#runs-table th.sortable', ths => ths.every(th => th.tabIndex === 0));
    check(tabbable, 'every sortable header is a tab stop');
    const ariaOf = () => page.$$eval('#runs-table th.sortable', ths => Object.fromEntries(ths.map(th => [th.dataset.sort, th.getAttribute('aria-sort')])));
    for (const [key, press] of [['id', 'Enter'], ['id', 'Enter'], ['scenario', ' ']]) {
      await page.focus(`#runs-table th[data-sort="${key}"]`);
      const got = await listAfter(page, () => page.keyboard.press(press));
      const aria = await ariaOf();
      const focused = await page.evaluate(() => document.activeElement?.dataset?.sort);
      const want = got.query.get('order') === 'asc' ? 'ascending' : 'descending';
      check(got.query.get('sort') === key && aria[key] === want && Object.entries(aria).every(([k, v]) => k === key || v === 'none') &&
        focused === key, `${press === ' ' ? 'Space' : press} on the ${key} header sorts by it (aria-sort ${want}), focus kept`,
        { sort: got.query.get('sort'), order: got.query.get('order'), aria, focused });
    }
  }

  // A phone.
  await page.setViewportSize({ width: 390, height: 844 });
  await page.goto(`${srv.base}/#/runs`);
  await page.waitForSelector('#runs-table');
  // Series a hair off a constant (a run's first rows: altitude 1 m against its 1 m
  // setpoint) still plot: uPlot's tick loop threw on so narrow a range around 1.
  const narrow = await page.evaluate(async () => {
    const { Chart } = await import('/plots.js');
    const bad = [];
    for (const [a, b] of [[1, 1], [1, 1 + 7e-9], [1, 1 + 3e-7], [1500, 1500], [0, 0], [0, 1e-9], [4690.841004, 4690.841004]]) {
      let err = null;
      const onErr = e => { err = String(e.message || e); };
      window.addEventListener('error', onErr);
      const div = document.createElement('div');
      div.style.width = '360px';
      document.body.append(div);
      const c = new Chart(div, 'probe', [{ label: 'alt', color: '#000' }, { label: 'sp', color: '#888' }], ['m']);
      try { c.draw([0, 0.004], [[a, b], [a, a]]); } catch (e) { err = String(e); }
      await new Promise(r => setTimeout(r, 50));
      window.removeEventListener('error', onErr);
      if (err || div.querySelectorAll('canvas').length !== 1) bad.push({ a, b, err });
      c.destroy();
      div.remove();
    }
    return bad;
  });
  check(narrow.length === 0, 'nearly constant series plot without an error', narrow);
  check(await page.isVisible('#health .dot') && !(await page.isVisible('#health .label')),
    'on a phone the server indicator is a dot while the server answers');
  check(problems.length === 0, 'no console errors (CSP included)', problems);

  // From here the server goes away on purpose: failed requests are logged as errors.
  problems.length = 0;
  const pageErrors = [];
  page.on('pageerror', e => pageErrors.push(e.stack || String(e)));

  // The server dies under a live view: reconnecting; back again: the final state.
  await page.setViewportSize({ width: 1280, height: 900 });
  const doomed = await request(srv.base, { method: 'POST', path: '/api/experiments',
    body: { scenario: 'hover', board: 'none', duration_s: 86400, mode: 'realtime' } });
  await page.goto(`${srv.base}/#/live/${doomed.json.id}`);
  const flowing = await page.waitForFunction(() => /running/.test(document.querySelector('#live-status')?.textContent || '') &&
    document.querySelectorAll('.plot canvas').length >= 4, null, { timeout: 15000 }).then(() => true, () => false);
  check(flowing, 'a long run watched live', await page.evaluate(() => ({ status: document.querySelector('#live-status')?.textContent,
    canvases: document.querySelectorAll('.plot canvas').length, view: document.querySelector('#view')?.textContent.slice(0, 300) })));
  await page.waitForTimeout(800);
  check(!(await page.isVisible('#live-conn')), 'no connection note while the stream flows');
  await ctx.srv.stop('SIGKILL');
  const reconnecting = await page.waitForFunction(() => {
    const el = document.querySelector('#live-conn');
    return el && !el.hidden && /reconnecting/i.test(el.textContent);
  }, null, { timeout: 10000 }).then(() => true, () => false);
  check(reconnecting, 'the server killed: the live view says it is reconnecting',
    await page.textContent('#live-conn', { timeout: 1000 }).catch(() => null));
  const downSeen = await page.waitForSelector('#health.down', { timeout: 8000 }).then(() => true, () => false);
  check(downSeen && /unreachable/.test(await page.textContent('#health')), 'and the header says the server is unreachable');
  check(!(await page.isVisible('#open-run')), 'the run is not shown as ended while the server is away');
  await shot(page, 'live-reconnecting.png');
  ctx.srv = await restartServer(ctx.srv, ctx.args);
  const recovered = await page.waitForFunction(() => {
    const el = document.querySelector('#live-conn');
    return el && el.hidden && document.querySelector('#open-run') &&
      /interrupted/.test(document.querySelector('#live-status')?.textContent || '');
  }, null, { timeout: 30000 }).then(() => true, () => false);
  const after = (await request(ctx.srv.base, { path: `/api/experiments/${doomed.json.id}` })).json;
  check(recovered && after.status === 'interrupted', 'the server back: the page drops the note and shows the run\'s final state',
    { status: await page.textContent('#live-status'), stored: after.status,
      note: await page.textContent('#live-conn', { timeout: 1000 }).catch(() => null) });
  check(/Ended: /.test(await page.textContent('#view')) && !(await page.isVisible('#stop')), 'with its reason and no Stop button');
  const upAgain = await page.waitForSelector('#health:not(.down)', { timeout: 15000 }).then(() => true, () => false);
  check(upAgain, 'the header says the server answers again');
  await shot(page, 'live-recovered.png');

  // A phone, the server stopped: the header says so, compactly, within the viewport.
  await page.setViewportSize({ width: 390, height: 844 });
  await page.goto(`${ctx.srv.base}/#/runs`);
  await page.waitForSelector('#runs-table');
  await page.waitForSelector('#health:not(.down) .dot');
  await ctx.srv.stop();
  const t0 = Date.now();
  const phoneDown = await page.waitForSelector('#health.down', { timeout: 15000 }).then(() => true, () => false);
  const took = Date.now() - t0;
  const box = await page.$eval('#health', el => { const r = el.getBoundingClientRect(); return { x: r.x, y: r.y, w: r.width, h: r.height }; });
  check(phoneDown && await page.isVisible('#health .label') && /server unreachable/.test(await page.textContent('#health')),
    `phone, server stopped: "server unreachable" shows without any tap (after ${took} ms)`);
  check(box.w > 0 && box.x >= 0 && box.x + box.w <= 390 && box.y >= 0 && box.y + box.h <= 844, 'inside the phone\'s screen', box);
  const overflow = await page.evaluate(() => document.documentElement.scrollWidth - window.innerWidth);
  check(overflow <= 1, 'phone, server down: nothing wider than the phone', overflow);
  await shot(page, 'phone-server-down.png');
  check(pageErrors.length === 0, 'no script errors while the server was away', pageErrors);
  await page.close();
}

// A bench shared beyond loopback needs its token: the page asks for it on the first
// change the server refuses with 401, keeps it for the tab, and the run starts.
// Views switched quickly: a view that finished loading after the user left it is
// cleaned up, not drawn. Its data is held back (page.route) so that each #/live and
// #/live/ID is left while it loads; then on Past runs nothing of them goes on: no poll
// of the live list over 6 s, no EventSource open, no live view's parts in the page.
// The end of a watched run, with the page's clock paused (page.clock) so that a redraw
// the last samples events scheduled is still pending when the end's full fetch is drawn:
// once the clock runs again, that redraw must not draw the live columns over the run.
// The clock is the browser context's, so this step runs last (and lets it run again).
async function endRace(ctx, browser) {
  const srv = await startServer({});
  const r = await request(srv.base, { method: 'POST', path: '/api/experiments',
    body: { scenario: 'hover', board: 'none', mode: 'realtime', duration_s: 3, rate_hz: 250 } });
  const page = await browser.newPage();
  try {
    await page.clock.install();
    await page.goto(`${srv.base}/#/live/${r.json.id}`);
    const state = () => page.evaluate(() => ({ drawn: document.querySelector('#view .grid.plots')?.dataset.drawn || null,
      ended: !!document.querySelector('#open-run'), pct: parseInt(document.querySelector('#live-pct')?.textContent || '0', 10) }));
    let st = await state();
    for (let i = 0; i < 100 && !(st.drawn === 'live' && st.pct >= 20) && !st.ended; i++) { await sleep(50); st = await state(); }
    check(st.drawn === 'live' && !st.ended, 'the live view draws the run as it goes (before the clock is paused)', st);
    await page.clock.pauseAt(await page.evaluate(() => Date.now() + 1000));
    for (let i = 0; i < 200 && st.drawn !== 'full'; i++) { await sleep(50); st = await state(); }
    check(st.ended && st.drawn === 'full', 'the run ends and its full rows are drawn (clock paused)', st);
    await page.clock.runFor(2000);
    await sleep(200);
    st = await state();
    check(st.drawn === 'full', 'a redraw pending from the last samples events does not draw over the full run', st);
  } finally {
    await page.clock.resume().catch(() => {});
    await page.close().catch(() => {});
    await srv.stop();
    fs.rmSync(srv.dir, { recursive: true, force: true });
  }
}

async function routeFlips(ctx, browser) {
  const srv = await startServer({}); // its own: the main one is stopped by now
  const long = await request(srv.base, { method: 'POST', path: '/api/experiments',
    body: { scenario: 'hover', board: 'none', mode: 'realtime', duration_s: 120, rate_hz: 100 } });
  const page = await browser.newPage();
  try {
    await page.addInitScript(() => {
      const Orig = window.EventSource, made = [];
      window.__eventSources = made;
      window.EventSource = class extends Orig { constructor(...a) { super(...a); made.push(this); } };
    });
    const slow = async r => { await sleep(400); await r.continue().catch(() => {}); };
    await page.route(u => /\/api\/experiments\?.*status=queued/.test(u.href), slow);
    await page.route(u => u.pathname === `/api/experiments/${long.json.id}`, slow);
    let listPolls = 0;
    page.on('request', r => { if (/\/api\/experiments\?.*status=queued/.test(r.url())) listPolls++; });
    await page.goto(`${srv.base}/#/runs`);
    await page.waitForSelector('#view h1');
    for (const target of ['#/live', `#/live/${long.json.id}`]) {
      for (let i = 0; i < 5; i++) {
        await page.evaluate(t => { location.hash = t; }, target);
        await sleep(60);
        await page.evaluate(() => { location.hash = '#/runs'; });
        await sleep(60);
      }
    }
    await sleep(1500); // every held-back answer has come by now
    const before = listPolls;
    await sleep(6000);
    const open = await page.evaluate(() => window.__eventSources.filter(e => e.readyState !== 2).length);
    const made = await page.evaluate(() => window.__eventSources.length);
    const stray = await page.evaluate(() => ['#live-status', '#live-list', '#live-bar'].filter(q => document.querySelector(q)));
    const title = await page.textContent('#view h1');
    check(listPolls - before === 0, 'switched away from Live while it loaded: no poll of the live list goes on (6 s on Past runs)',
      { polls: listPolls - before, total: listPolls });
    check(made > 0 && open === 0, 'and no live stream is left open', { made, open });
    check(stray.length === 0 && /Past runs/.test(title) && (await page.$$('#view h1')).length === 1,
      'Past runs shows alone, nothing of the live views drawn in it', { stray, title });
    // The router still works after that: Live draws, and its poll runs while shown.
    await page.evaluate(() => { location.hash = '#/live'; });
    await page.waitForSelector('#live-list', { timeout: 5000 });
    const p0 = listPolls;
    await sleep(3500);
    check(listPolls > p0, 'Live shown: its list is polled', listPolls - p0);
  } finally {
    await page.close();
    await srv.stop();
    fs.rmSync(srv.dir, { recursive: true, force: true });
  }
}

async function tokenPrompt(ctx, browser) {
  const dir = fs.mkdtempSync(path.join(os.tmpdir(), 'hilbench-web-token-'));
  const tokenFile = path.join(dir, 'token');
  const token = 'p3Lw8Zq1Vn5Ck2Rt7Hy4Md9S';
  fs.writeFileSync(tokenFile, token + '\n', { mode: 0o600 });
  const srv = await startServer({ host: '127.0.0.2', dir, args: ['--token-file', tokenFile] });
  const page = await browser.newPage();
  try {
    // A wrong token first: refused, said so, nothing started; the next Start asks again
    // and the right one starts the run.
    const asked = [], answers = [`${token.slice(0, -1)}X`, token];
    page.on('dialog', d => { asked.push(d.message()); d.accept(answers[asked.length - 1] ?? ''); });
    await page.goto(`${srv.base}/#/start`);
    await page.waitForSelector('#scenario option[value="hover"]', { state: 'attached' });
    await page.selectOption('#scenario', 'hover');
    await page.selectOption('#board', 'none');
    await page.fill('#duration', '1');
    await page.click('#start');
    const said = await page.waitForFunction(() => /access token/.test(document.querySelector('#view')?.textContent || ''),
      null, { timeout: 10000 }).then(() => true, () => false);
    const stored = (await request(srv.base, { path: '/api/experiments' })).json.total;
    check(said && asked.length === 1 && /#\/start/.test(page.url()) && stored === 0,
      'a wrong token: the page says it was not accepted, stays on Start, nothing stored', { said, asked, url: page.url(), stored });
    await page.click('#start');
    await page.waitForURL(/#\/live\/\d+/, { timeout: 10000 });
    check(asked.length === 2 && asked.every(m => /token/.test(m)), 'the next Start asks again; the right token starts the run', asked);
    const id = Number(page.url().match(/#\/live\/(\d+)/)[1]);
    const e = await waitFinal(srv.base, id, 30000);
    check(e.status === 'done', 'the run started with the token finishes', e.status);
  } finally {
    await page.close();
    await srv.stop();
    fs.rmSync(dir, { recursive: true, force: true });
  }
}

async function main() {
  const userDataDir = fs.mkdtempSync(path.join(os.tmpdir(), 'hilbench-chromium-'));
  const ctx = { srv: null, args: [] };
  let browser = null, peer = null;
  try {
    peer = await startPeer();
    ctx.args = ['--board', 'virtual', '--board', `tcp:127.0.0.1:${peer.port}`];
    ctx.srv = await startServer({ args: ctx.args });
    // A time zone whose date differs from UTC's now, so that the past-runs date filter
    // is shown to take the student's days (UTC-12 before 11:00 UTC, UTC+14 after).
    const timezoneId = new Date().getUTCHours() < 11 ? 'Etc/GMT+12' : 'Etc/GMT-14';
    browser = await chromium.launchPersistentContext(userDataDir, {
      executablePath: '/usr/bin/chromium', headless: true, acceptDownloads: true, timezoneId,
      viewport: { width: 1280, height: 900 },
      args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-background-networking',
        '--disable-component-update', '--disable-sync', '--no-first-run'],
    });
    // WEB_STEPS=routeFlips runs only that part (while working on it); the default is all.
    const only = process.env.WEB_STEPS ? process.env.WEB_STEPS.split(',') : null;
    for (const step of [run, routeFlips, tokenPrompt, reviewChecks, defectChecks, webfixChecks, endRace])
      if (!only || only.includes(step.name)) await step(ctx, browser);
  } catch (err) {
    check(false, 'no exception', err.stack);
    if (ctx.srv) console.log(ctx.srv.log().slice(-1500));
  } finally {
    if (browser) await browser.close().catch(() => {});
    if (ctx.srv) { await ctx.srv.stop(); fs.rmSync(ctx.srv.dir, { recursive: true, force: true }); }
    if (peer) peer.stop();
    fs.rmSync(userDataDir, { recursive: true, force: true });
  }
  return summary();
}

process.exitCode = await main();
