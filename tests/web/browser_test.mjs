// browser_test.mjs — the page in a real browser: Debian's chromium driven by
// playwright-core (never a downloaded browser), against a server this test starts.
// Load the page, start a run, watch the progress reach 100 %, see the plots drawn,
// find the run in the table, open it, download its CSV and check the header, compare
// two runs; the same on a phone-sized screen. No console error (a CSP violation shows
// up as one) may occur. Screenshots of each view go to tests/artifacts/.
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { chromium } from 'playwright-core';
import { ROOT, check, summary, request, startServer, waitFinal } from '../api/lib.mjs';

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

async function run(srv, browser) {
  const page = await browser.newPage();
  const problems = [];
  page.on('console', m => { if (m.type() === 'error') problems.push(m.text()); });
  page.on('pageerror', e => problems.push(String(e)));

  // A run on the virtual board boots meanwhile; its page is looked at near the end.
  const virt = await request(srv.base, { method: 'POST', path: '/api/experiments',
    body: { scenario: 'step-pitch', board: 'virtual', duration_s: 3 } });
  await page.goto(`${srv.base}/#/live/${virt.json.id}`);
  const setUp = await page.waitForFunction(() => /setting up the board/.test(document.querySelector('#live-place')?.textContent || ''),
    null, { timeout: 5000 }).then(() => true, () => false);
  check(setUp, 'while a board sets up, the live view says so', await page.textContent('#live-place').catch(() => null));
  const said = await page.waitForFunction(() => /hilbench-fw/.test(document.querySelector('#live-messages')?.textContent || ''),
    null, { timeout: 30000 }).then(() => true, () => false);
  check(said, 'the board\'s messages (its build id) appear in the live view as they come',
    await page.textContent('#live-messages').catch(() => null));
  await shot(page, 'live-virtual-setup.png');

  // A run to compare with, made through the API.
  const other = await request(srv.base, { method: 'POST', path: '/api/experiments',
    body: { scenario: 'step-roll', board: 'none', duration_s: 4, params: { step_deg: 5 } } });
  await waitFinal(srv.base, other.json.id, 60000);

  await page.goto(`${srv.base}/#/start`);
  await page.waitForSelector('#scenario option[value="step-roll"]', { state: 'attached' });
  check(await page.title() === 'hilbench', 'page loads');
  await page.selectOption('#scenario', 'step-roll');
  const paramCount = await page.$$eval('input[data-param]', els => els.length);
  check(paramCount >= 2, 'scenario parameters shown with defaults', paramCount);
  const serialSpec = await page.$eval('#board', sel => [...sel.options].find(o => o.dataset.kind === 'serial')?.value);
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
  await page.fill('#duration', '60');
  await shot(page, 'start.png');
  await page.click('#start');
  await page.waitForURL(/#\/live\/\d+/, { timeout: 10000 });
  const id = Number(page.url().match(/#\/live\/(\d+)/)[1]);
  check(id > 0, 'Start leads to the live view', page.url());

  const seen = new Set();
  const until = Date.now() + 60000;
  while (Date.now() < until) {
    const pct = await page.textContent('#live-pct');
    seen.add(pct);
    if (pct === '100 %') break;
    await page.waitForTimeout(40);
  }
  check(seen.has('100 %'), 'progress reaches 100 %', [...seen]);
  await page.waitForSelector('#open-run', { timeout: 20000 });
  check((await page.textContent('#live-status')).includes('done'), 'status shows done');
  await page.waitForTimeout(400);
  const inkLive = await plotInk(page, '#view');
  check(inkLive.length >= 4 && inkLive.filter(n => n > 200).length >= 4, 'live plots drawn (canvas present and non-empty)', inkLive);
  await shot(page, 'live.png');

  await page.goto(`${srv.base}/#/runs`);
  await page.waitForSelector(`#runs-table tr[data-id="${id}"]`);
  check(true, 'the run is in the table');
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

  await page.goto(`${srv.base}/#/runs`);
  await page.waitForSelector(`#runs-table tr[data-id="${id}"]`);
  await page.check(`#runs-table tr[data-id="${id}"] input[type=checkbox]`);
  await page.check(`#runs-table tr[data-id="${other.json.id}"] input[type=checkbox]`);
  await page.click('#compare-selected');
  await page.waitForURL(/#\/compare\//);
  await page.waitForFunction(() => document.querySelectorAll('#compare-plots .plot canvas').length >= 4);
  await page.waitForTimeout(300);
  const inkCmp = await plotInk(page, '#compare-plots');
  check(inkCmp.filter(n => n > 200).length >= 4, 'compare plots drawn', inkCmp);
  const series = await page.$eval('#compare-plots .plot', p => p.querySelectorAll('.u-legend .u-series').length);
  check(series === 3, 'two runs overlaid (x + 2 series)', series);
  await shot(page, 'compare.png');

  // Delete asks first: cancel keeps the run, OK deletes it.
  await page.goto(`${srv.base}/#/run/${other.json.id}`);
  await page.waitForSelector('#delete-run');
  await page.click('#delete-run');
  await page.click('#confirm button[value=cancel]');
  await page.waitForTimeout(200);
  check((await request(srv.base, { path: `/api/experiments/${other.json.id}` })).status === 200, 'cancelled delete keeps the run');
  await page.click('#delete-run');
  await page.click('#confirm-ok');
  await page.waitForURL(/#\/runs/);
  check((await request(srv.base, { path: `/api/experiments/${other.json.id}` })).status === 404, 'confirmed delete removes it');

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
  await page.waitForFunction(() => /aborted/.test(document.querySelector('#live-status')?.textContent || ''));
  check(true, 'Cancel ends the queued run (aborted)');
  await page.goto(`${srv.base}/#/live/${long.json.id}`);
  await page.waitForFunction(() => parseInt(document.querySelector('#live-pct')?.textContent || '0', 10) >= 0 &&
    document.querySelectorAll('.plot canvas').length >= 4, null, { timeout: 15000 });
  await page.waitForTimeout(1500);
  const inkRunning = await plotInk(page, '#view');
  check(inkRunning.filter(n => n > 200).length >= 3, 'plots grow while the run goes on', inkRunning);
  check((await page.textContent('#live-status')).includes('running'), 'status shows running');
  await shot(page, 'live-running.png');
  await page.click('#stop');
  await page.waitForSelector('#open-run', { timeout: 20000 });
  check((await page.textContent('#live-status')).includes('aborted'), 'Stop stops the run (aborted)');

  // The virtual board's run: link latency is drawn too.
  const ve = await waitFinal(srv.base, virt.json.id, 120000);
  if (ve.status === 'done') {
    await page.goto(`${srv.base}/#/run/${virt.json.id}`);
    await page.waitForFunction(() => document.querySelectorAll('.plot canvas').length >= 5, null, { timeout: 15000 });
    await page.waitForTimeout(300);
    const inkV = await plotInk(page, '#view');
    check(inkV.length >= 5 && inkV.every(n => n > 200), 'virtual board run: every plot drawn, link latency included', inkV);
    await shot(page, 'run-virtual.png');
  } else {
    console.log(`note: the virtual board run ended ${ve.status} (${ve.reason}); its page is not checked`);
  }

  // A phone.
  await page.setViewportSize({ width: 390, height: 844 });
  for (const [hash, name] of [['#/start', 'start-phone.png'], [`#/run/${id}`, 'run-phone.png'], ['#/runs', 'runs-phone.png']]) {
    await page.goto(`${srv.base}/${hash}`);
    await page.waitForTimeout(700);
    const overflow = await page.evaluate(() => document.documentElement.scrollWidth - window.innerWidth);
    check(overflow <= 1, `${name}: nothing wider than the phone`, overflow);
    await shot(page, name);
  }
  check(problems.length === 0, 'no console errors (CSP included)', problems);
  await page.close();
}

// A bench shared beyond loopback needs its token: the page asks for it on the first
// change the server refuses with 401, keeps it for the tab, and the run starts.
async function tokenPrompt(browser) {
  const dir = fs.mkdtempSync(path.join(os.tmpdir(), 'hilbench-web-token-'));
  const tokenFile = path.join(dir, 'token');
  const token = 'p3Lw8Zq1Vn5Ck2Rt7Hy4Md9S';
  fs.writeFileSync(tokenFile, token + '\n', { mode: 0o600 });
  const srv = await startServer({ host: '127.0.0.2', dir, args: ['--token-file', tokenFile] });
  const page = await browser.newPage();
  try {
    const asked = [];
    page.on('dialog', d => { asked.push(d.message()); d.accept(token); });
    await page.goto(`${srv.base}/#/start`);
    await page.waitForSelector('#scenario option[value="hover"]', { state: 'attached' });
    await page.selectOption('#scenario', 'hover');
    await page.selectOption('#board', 'none');
    await page.fill('#duration', '1');
    await page.click('#start');
    await page.waitForURL(/#\/live\/\d+/, { timeout: 10000 });
    check(asked.length === 1 && /token/.test(asked[0]), 'the page asks for the token once', asked);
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
  let srv = null, browser = null;
  try {
    srv = await startServer({ args: ['--board', 'virtual'] });
    browser = await chromium.launchPersistentContext(userDataDir, {
      executablePath: '/usr/bin/chromium', headless: true, acceptDownloads: true,
      viewport: { width: 1280, height: 900 },
      args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-background-networking',
        '--disable-component-update', '--disable-sync', '--no-first-run'],
    });
    await run(srv, browser);
    await tokenPrompt(browser);
  } catch (err) {
    check(false, 'no exception', err.stack);
    if (srv) console.log(srv.log().slice(-1500));
  } finally {
    if (browser) await browser.close().catch(() => {});
    if (srv) { await srv.stop(); fs.rmSync(srv.dir, { recursive: true, force: true }); }
    fs.rmSync(userDataDir, { recursive: true, force: true });
  }
  return summary();
}

process.exitCode = await main();
