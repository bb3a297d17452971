// webfix_checks.mjs — the third review's findings, each against a server of its own
// (board none; a tcp: board that is never reached, for the propellers-off check):
//   - a live view of a run another process flies, the server stopped (SIGTERM) and
//     started again: the page says it is reconnecting, never a made-up end, and then
//     shows the run's real end (done);
//   - Past runs: a list that cannot be read (server down, then Next) leaves no other
//     page's rows under the new URL and is read again once the server answers; swapped
//     From / Until are said in the student's days; bad deep links and a metric bound
//     without a metric are said, with the fields marked, and list nothing; a list of
//     statuses from a link is shown in the Status select and kept; a row shown running
//     turns done by itself;
//   - yaw across ±180° is drawn continuously (run page and Compare);
//   - the Start form marks the field the server's message is about (from_us, not
//     Airframe; the propellers box, not Board; nothing for a full queue), the Seed for
//     a bad seed, and a switch of scenario clears the error; parameter hints follow the
//     airframe picked;
//   - the sensor noise (run page, Compare) and the mode (Compare) are shown;
//   - a y axis is as wide as its tick labels;
//   - #/run/ says there is no such run; a run's page opened mid-run follows the run;
//   - the link's rate warning names the Rate field, not --rate.
import fs from 'node:fs';
import path from 'node:path';
import { spawn } from 'node:child_process';
import { BIN, ROOT, check, request, sleep, startServer, waitFinal } from '../api/lib.mjs';
import { hookCharts } from './charts.mjs';

const post = (srv, body) => request(srv.base, { method: 'POST', path: '/api/experiments', body });
const text = (page, sel) => page.$eval(sel, el => el.textContent).catch(() => null);
const until = async (fn, ms = 10000, step = 100) => {
  const end = Date.now() + ms;
  let v;
  while (!(v = await fn()) && Date.now() < end) await sleep(step);
  return v;
};

// The largest jump between neighbouring finite values of each series called label in
// the charts titled title (one entry per chart).
const jumps = (page, title, label) => page.evaluate(([title, label]) => [...(window.hilCharts || [])]
  .filter(c => c.card.isConnected && c.u && title.test(c.card.dataset.plot))
  .flatMap(c => c.u.series.slice(1).map((s, i) => [s.label, c.u.data[i + 1]]).filter(([l]) => label.test(l)))
  .map(([l, d]) => {
    let prev = null, big = 0, n = 0;
    for (const v of d) {
      if (v === null || !Number.isFinite(v)) continue;
      if (prev !== null) big = Math.max(big, Math.abs(v - prev));
      prev = v; n++;
    }
    return { label: l, big, n };
  }), [new RegExp(title), new RegExp(label)]);

// The server of srv again (its port and store) after it stopped.
async function restart(srv) {
  for (let i = 0; i < 40; i++) {
    const proc = spawn(BIN, ['serve', '--listen', `127.0.0.1:${srv.port}`, '--db', path.join(srv.dir, 'hilbench.db')],
      { cwd: ROOT, stdio: ['ignore', 'ignore', 'pipe'] });
    let log = '';
    proc.stderr.on('data', d => { log += d; });
    const exited = new Promise(r => proc.on('exit', code => r({ code })));
    for (let j = 0; j < 100 && proc.exitCode === null; j++) {
      try {
        if ((await request(srv.base, { path: '/api/health' })).status === 200) {
          return { stop: async () => { if (proc.exitCode === null) { proc.kill('SIGTERM'); await exited; } } };
        }
      } catch { /* not yet */ }
      await sleep(50);
    }
    proc.kill('SIGKILL');
    await exited;
    if (!/cannot listen/.test(log)) throw new Error(`server did not restart: ${log}`);
    await sleep(250);
  }
  throw new Error('port stayed taken');
}

// 1. A run another process flies, its live view open while the server stops and starts.
async function liveAcrossRestart(browser) {
  const srv = await startServer({});
  const page = await browser.newPage();
  let cli = null, again = null;
  try {
    cli = spawn(BIN, ['run', '--board', 'none', '--realtime', '--scenario', 'hover', '--duration', '10',
      '--db', path.join(srv.dir, 'hilbench.db')], { cwd: ROOT, stdio: 'ignore' });
    const other = await until(async () => (await request(srv.base, { path: '/api/experiments?status=running' })).json?.experiments?.[0]);
    if (!check(other, 'live across a restart: the other process\'s run is listed running')) return;
    await page.goto(`${srv.base}/#/live/${other.id}`);
    await page.waitForSelector('#live-status');
    await until(() => page.evaluate(() => (document.querySelector('#live-pct')?.textContent || '0 %') !== '0 %'));
    await srv.stop('SIGTERM');
    const reconnecting = await until(() => page.evaluate(() => !document.querySelector('#live-conn').hidden &&
      /Reconnecting/.test(document.querySelector('#live-conn').textContent)), 8000);
    const said = await page.evaluate(() => ({ status: document.querySelector('#live-status')?.textContent,
      notes: document.querySelector('#view .card')?.textContent }));
    check(reconnecting && said.status === 'running' && !/aborted|shut down/.test(said.notes),
      'live across a restart: the page says it reconnects, not that the run was aborted', said);
    again = await restart(srv);
    const ended = await until(() => page.evaluate(() => !!document.querySelector('#open-run')), 30000, 200);
    const end = await page.evaluate(() => ({ status: document.querySelector('#live-status')?.textContent,
      conn: document.querySelector('#live-conn').hidden }));
    const stored = (await request(srv.base, { path: `/api/experiments/${other.id}` })).json;
    check(ended && end.status === 'done' && end.conn && stored.status === 'done',
      'live across a restart: once the server is back the page shows the run\'s real end (done)', { end, stored: stored.status });
  } finally {
    await page.close();
    if (cli && cli.exitCode === null) cli.kill('SIGKILL');
    if (again) await again.stop();
    await srv.stop();
    fs.rmSync(srv.dir, { recursive: true, force: true });
  }
}

const rowIds = page => page.$$eval('#runs-table tbody tr', trs => trs.map(tr => Number(tr.dataset.id)));

// 2, 5, 6. Past runs.
async function pastRuns(browser, srv) {
  const page = await browser.newPage();
  try {
    await page.goto(`${srv.base}/#/runs?per=10`);
    await page.waitForSelector('#runs-table');
    const page1 = await rowIds(page);
    // The server unreachable (every request refused), then Next.
    const abort = r => r.abort('connectionrefused');
    await page.route('**/api/**', abort);
    await page.click('#runs-next');
    await page.waitForSelector('#runs-unlisted', { timeout: 5000 }).catch(() => {});
    const down = { url: page.url(), rows: await rowIds(page), range: await text(page, '#runs-range'),
      note: await text(page, '#runs-unlisted') };
    check(/page=2/.test(down.url) && down.rows.length === 0 && down.range === '—' && /does not answer/.test(down.note || ''),
      'Past runs, server down + Next: the URL says page 2 and no other page\'s rows stand under it', down);
    await page.unroute('**/api/**', abort);
    const want = (await request(srv.base, { path: '/api/experiments?limit=10&offset=10&sort=id&order=desc' })).json.experiments.map(e => e.id);
    const back = await until(async () => JSON.stringify(await rowIds(page)) === JSON.stringify(want), 10000);
    check(back && want.length > 0 && JSON.stringify(want) !== JSON.stringify(page1),
      'Past runs: once the server answers again page 2 is read by itself', { rows: await rowIds(page), want });

    // Swapped dates, in the student's own days.
    await page.fill('#flt-since', '2026-12-15');
    await page.fill('#flt-until', '2026-12-14');
    await page.click('#filters button[type=submit]');
    await page.waitForSelector('#view .alert.error');
    const swapped = { msg: await text(page, '#view .alert.error'), rows: await rowIds(page),
      marked: await page.$$eval('#filters [aria-invalid]', els => els.map(e => e.id)) };
    check(/2026-12-15/.test(swapped.msg) && /2026-12-14/.test(swapped.msg) && !/T\d\d:|Z\b/.test(swapped.msg) &&
      swapped.rows.length === 0 && swapped.marked.includes('flt-since') && swapped.marked.includes('flt-until'),
    'Past runs: swapped From / Until are said in the days typed, both marked, no rows listed', swapped);

    // Bad deep links, and a bound without its metric.
    for (const [link, re, mark] of [['since=2026-13-45', /2026-13-45/, null], ['min=abc&metric=rms_error', /Metric at least/, 'flt-min'],
      ['min=0.5', /pick one/, 'flt-metric']]) {
      await page.goto(`${srv.base}/#/runs?${link}`);
      await page.waitForSelector('#view .alert.error', { timeout: 5000 }).catch(() => {});
      const st = { msg: await text(page, '#view .alert.error'), rows: await rowIds(page),
        unlisted: !!(await page.$('#runs-unlisted')), marked: await page.$$eval('#filters [aria-invalid]', els => els.map(e => e.id)) };
      check(re.test(st.msg || '') && st.rows.length === 0 && st.unlisted && (!mark || st.marked.includes(mark)),
        `Past runs: the link #/runs?${link} is said (${re}), no rows listed${mark ? `, ${mark} marked` : ''}`, st);
      await page.goto('about:blank');
    }
    // A list of statuses: shown in the select and kept when another filter changes.
    await page.goto(`${srv.base}/#/runs?status=done,aborted`);
    await page.waitForSelector('#runs-table, #runs-none');
    const sel = await page.$eval('#flt-status', s => ({ value: s.value, shown: s.selectedOptions[0]?.textContent }));
    await page.selectOption('#flt-scenario', 'hover');
    await sleep(300);
    check(sel.value === 'done,aborted' && /done or aborted/.test(sel.shown) && /status=done%2Caborted|status=done,aborted/.test(page.url()),
      'Past runs: status=done,aborted is shown as "done or aborted" and kept when the scenario changes', { sel, url: page.url() });

    // A row shown running turns done (and its Delete usable) by itself.
    const r = await post(srv, { scenario: 'hover', board: 'none', mode: 'realtime', duration_s: 3, rate_hz: 100 });
    await page.goto(`${srv.base}/#/runs`);
    await page.waitForSelector(`#runs-table tr[data-id="${r.json.id}"]`);
    const rowState = () => page.$eval(`#runs-table tr[data-id="${r.json.id}"]`, tr => ({
      status: tr.querySelector('.badge')?.dataset.status, del: tr.querySelector('button.danger')?.disabled }));
    const before = await rowState();
    const after = await until(async () => (await rowState()).status === 'done' && await rowState(), 15000, 250);
    check(['running', 'queued'].includes(before.status) && before.del && after && !after.del,
      'Past runs: a row shown running turns done, Delete enabled, without a reload', { before, after });

    // The read again while a run is shown active leaves the page's own filter error
    // (and the field's mark) until the student acts again.
    const r2 = await post(srv, { scenario: 'hover', board: 'none', mode: 'realtime', duration_s: 8, rate_hz: 100 });
    await page.goto('about:blank'); // the same #/runs again would not be a new view
    await page.goto(`${srv.base}/#/runs`);
    await page.waitForSelector(`#runs-table tr[data-id="${r2.json.id}"]`);
    await page.fill('#flt-min', '');
    await page.locator('#flt-min').pressSequentially('1e'); // a number input takes no fill of "1e"
    await page.click('#filters button[type=submit]');
    await page.waitForSelector('#view .alert.error');
    await sleep(4000); // past the 3 s read again
    const kept = { msg: await text(page, '#view .alert.error'),
      marked: await page.$$eval('#filters [aria-invalid]', els => els.map(e => e.id)) };
    check(/not a number/.test(kept.msg || '') && kept.marked.includes('flt-min'),
      'Past runs: a filter not applied keeps its error and mark through the read again of active rows', kept);
    await waitFinal(srv.base, r2.json.id, 30000);
  } finally {
    await page.close();
  }
}

// 3, 8, 10, 5 (run page). Yaw across ±180°, noise and mode shown, #/run/, a run's page mid-run.
async function runAndCompare(browser, srv) {
  const page = await browser.newPage();
  try {
    const a = await post(srv, { scenario: 'step-yaw', board: 'none', duration_s: 4, noise: false, params: { step_deg: 179.9 } });
    const b = await post(srv, { scenario: 'step-yaw', board: 'none', duration_s: 4, noise: true, params: { step_deg: 179.9 } });
    await waitFinal(srv.base, a.json.id);
    await waitFinal(srv.base, b.json.id);
    const yaw = (await request(srv.base, { path: `/api/experiments/${a.json.id}/samples?fields=yaw_rad&max_points=0` })).json.columns.yaw_rad;
    const wraps = yaw.some((v, i) => i && Math.abs(v - yaw[i - 1]) > Math.PI);
    await page.goto(`${srv.base}/#/start`);
    await page.waitForSelector('#start');
    await hookCharts(page);
    await page.evaluate(id => { location.hash = `#/run/${id}`; }, a.json.id);
    await page.waitForSelector('#view .plot canvas');
    await sleep(300);
    const j = await jumps(page, '^Attitude', '^yaw');
    // (the setpoint's own step is 179.9°; a wrap would be a jump of about 360°)
    check(wraps && j.length === 2 && j.every(s => s.n > 100 && s.big < 200) && j.find(s => s.label === 'yaw').big < 30,
      'run page: a yaw crossing ±180° is drawn without a jump of a turn (yaw and its setpoint)', { storedWraps: wraps, j });
    const noiseRow = await page.$$eval('#view .kv tr', trs => trs.map(tr => [...tr.cells].map(c => c.textContent))
      .find(([k]) => k === 'sensor noise'));
    check(noiseRow && noiseRow[1] === 'off', 'run page: the summary says the sensor noise (off)', noiseRow);

    await page.evaluate(ids => { location.hash = `#/compare/${ids}`; }, `${a.json.id},${b.json.id}`);
    await page.waitForSelector('#compare-table');
    await sleep(300);
    const cj = await jumps(page, '^Yaw$', '^#');
    const rows = await page.$$eval('#compare-table tbody tr', trs => Object.fromEntries(trs.map(tr => [tr.cells[0].textContent, [...tr.cells].slice(1).map(c => c.textContent)])));
    const labels = await page.evaluate(() => [...(window.hilCharts || [])].filter(c => c.card.isConnected && c.u && c.card.dataset.plot === 'Yaw')
      .flatMap(c => c.u.series.slice(1).map(s => s.label)));
    check(cj.length === 2 && cj.every(s => s.big < 30), 'Compare: yaw across ±180° drawn without a jump of a turn', cj);
    check(JSON.stringify(rows['sensor noise']) === '["off","on"]' && JSON.stringify(rows.mode) === '["lockstep","lockstep"]' &&
      labels.length === 2 && labels[0] !== labels[1].replace(`#${b.json.id}`, `#${a.json.id}`) && /noise off/.test(labels[0]),
    'Compare: sensor noise and mode rows; the legends tell noise on from off', { rows, labels });

    // #/run/ and #/run/abc: no such run.
    for (const hash of ['#/run/', '#/run/abc', '#/run/999999']) {
      await page.evaluate(h => { location.hash = h; }, hash);
      await page.waitForFunction(() => /No such run|Something/.test(document.querySelector('#view h1')?.textContent || ''), null, { timeout: 5000 }).catch(() => {});
      const st = { h1: await text(page, '#view h1'), link: !!(await page.$('#no-such-run a[href="#/runs"]')), body: await text(page, '#view') };
      check(st.h1 === 'No such run' && st.link && !/undefined/.test(st.body), `${hash}: "No such run", with a link to Past runs`, st);
    }

    // A run's page opened mid-run: metrics once it ends, without a reload.
    const r = await post(srv, { scenario: 'hover', board: 'none', mode: 'realtime', duration_s: 3, rate_hz: 100 });
    await page.evaluate(id => { location.hash = `#/run/${id}`; }, r.json.id);
    await page.waitForSelector('#metrics');
    const mid = await page.evaluate(() => ({ metrics: !!document.querySelector('#metrics table'),
      del: document.querySelector('#delete-run').disabled }));
    const done = await until(() => page.evaluate(() => !!document.querySelector('#metrics table') &&
      !document.querySelector('#delete-run').disabled && document.querySelector('#view .titlebar .badge')?.dataset.status === 'done'), 15000, 250);
    check(!mid.metrics && mid.del && done, 'a run\'s page opened mid-run shows its metrics, status done and Delete once it ends', { mid, done });

    // 11. The link's rate warning, on a run's page, names the Rate field.
    await page.route(`**/api/experiments/${a.json.id}`, async route => {
      const res = await route.fetch();
      const j = await res.json();
      j.events = [...(j.events || []), { at: j.created_at, kind: 'warning', message:
        'real time at 250 Hz needs about 17500 B/s … not a deadline miss); use --rate 139 or less' }];
      await route.fulfill({ response: res, json: j });
    });
    await page.evaluate(id => { location.hash = `#/run/${id}`; }, a.json.id);
    await page.waitForSelector('#run-events li[data-kind="warning"]');
    const warn = await text(page, '#run-events li[data-kind="warning"] .msg');
    check(/“Rate \(steps\/s\)” to 139 or less/.test(warn) && !/--rate/.test(warn), 'a run\'s rate warning names the Rate field, not --rate', warn);
  } finally {
    await page.close();
  }
}

// 4, 5 (Start), 7. The Start form.
async function startForm(browser, srv) {
  const page = await browser.newPage();
  try {
    await page.goto(`${srv.base}/#/start`);
    await page.waitForSelector('#start');
    const marked = () => page.$$eval('#start-form [aria-invalid]', els => els.map(e => e.dataset.param || e.id));
    const submit = async () => {
      await page.evaluate(() => document.querySelector('#start-form .alert.error')?.remove());
      await page.click('#start');
      await page.waitForSelector('#start-form .alert.error', { timeout: 5000 }).catch(() => {});
      return { msg: await text(page, '#start-form .alert.error .msg'), marked: await marked(),
        focus: await page.evaluate(() => document.activeElement?.dataset.param || document.activeElement?.id) };
    };
    await page.selectOption('#scenario', 'motor-step');
    await page.selectOption('#board', 'none');
    await page.fill('input[data-param="from_us"]', '1600');
    await page.fill('input[data-param="to_us"]', '1600');
    const m1 = await submit();
    check(JSON.stringify(m1.marked) === '["from_us"]' && m1.focus === 'from_us' && !/“Airframe”/.test(m1.msg || ''),
      'Start: "from_us=1600 to to_us=1600 is no step: … airframe x525 …" marks from_us, not Airframe', m1);
    await page.selectOption('#scenario', 'hover');
    const cleared = { alert: !!(await page.$('#start-form .alert.error')), marked: await marked() };
    check(!cleared.alert && cleared.marked.length === 0, 'Start: another scenario clears the error and its mark', cleared);
    for (const seed of ['-1', '1.5']) {
      await page.fill('#seed', seed);
      const m = await submit();
      check(JSON.stringify(m.marked) === '["seed"]' && m.focus === 'seed' && /Seed/.test(m.msg || ''),
        `Start: seed ${seed} marks and focuses the Seed field`, m);
    }
    await page.fill('#seed', '1');
    // A real board without the propellers box ticked: the box is marked, not Board.
    const tcp = await page.$eval('#board', s => [...s.options].find(o => o.value.startsWith('tcp:'))?.value);
    await page.selectOption('#board', tcp);
    const m2 = await submit();
    check(JSON.stringify(m2.marked) === '["props-off"]' && m2.focus === 'props-off' && !/“Board”/.test(m2.msg || ''),
      'Start: a real board without the propellers box marks the box, not Board', m2);
    // A full queue (429) names no field: the words stay the server's.
    await page.selectOption('#board', 'none');
    const full = 'the queue of board none is full: 20 runs already wait; try again when one has run, or cancel one';
    await page.route('**/api/experiments', r => (r.request().method() === 'POST'
      ? r.fulfill({ status: 429, contentType: 'application/json', body: JSON.stringify({ error: full }) }) : r.continue()));
    const m3 = await submit();
    await page.unroute('**/api/experiments');
    check(m3.msg === full && m3.marked.length === 0, 'Start: a full queue is said in the server\'s words, nothing marked', m3);
    // Parameter hints follow the airframe picked.
    await page.selectOption('#scenario', 'paper-fig4');
    const hint = () => page.$eval('input[data-param="rpm1"]', el => el.parentElement.querySelector('.hint')?.textContent);
    const onPaper = await hint();
    await page.selectOption('#airframe', 'x525');
    const onX525 = await hint();
    check(/rear-left/.test(onPaper) && /paper/.test(onPaper) && /front-right/.test(onX525) && /x525/.test(onX525),
      'Start: the rpm1 hint says where motor 1 is on the airframe picked (paper rear-left, x525 front-right)', { onPaper, onX525 });
  } finally {
    await page.close();
  }
}

// 9. A y axis as wide as its tick labels.
async function axisWidth(browser, srv) {
  const page = await browser.newPage();
  try {
    await page.goto(`${srv.base}/#/start`);
    await page.waitForSelector('#start');
    const r = await page.evaluate(async () => {
      const { Chart } = await import('/plots.js');
      const host = document.createElement('div');
      host.style.width = '600px';
      document.body.append(host);
      const c = new Chart(host, 'axis test', [{ label: 'v', color: '#000' }], ['angle (°)']);
      const x = [0, 1, 2, 3, 4];
      c.draw(x, [[-0.01, -0.0104, -0.0108, -0.0112, -0.0115]]); // ticks like "-0.0105"
      await new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r))); // uPlot lays out in a later task
      const ax = c.u.axes[1];
      const ctx = document.createElement('canvas').getContext('2d');
      ctx.font = ax.font[0];
      const labels = ax._values || [];
      const widest = Math.max(0, ...labels.map(v => ctx.measureText(String(v)).width / devicePixelRatio));
      const out = { size: ax._size, need: widest + ax.ticks.size + ax.gap, labels };
      c.destroy();
      host.remove();
      return out;
    });
    check(r.labels.some(v => v.length >= 7) && r.size >= r.need, 'a y axis is as wide as its widest tick label, ticks and gap', r);
  } finally {
    await page.close();
  }
}

export async function webfixChecks(ctx, browser) {
  await liveAcrossRestart(browser);
  const srv = await startServer({ args: ['--board', 'tcp:127.0.0.1:9'] });
  try {
    for (let i = 0; i < 12; i++) await post(srv, { scenario: 'hover', board: 'none', duration_s: 0.5 });
    await until(async () => (await request(srv.base, { path: '/api/experiments?status=queued,running' })).json.total === 0, 20000);
    await pastRuns(browser, srv);
    await runAndCompare(browser, srv);
    await startForm(browser, srv);
    await axisWidth(browser, srv);
  } finally {
    await srv.stop();
    fs.rmSync(srv.dir, { recursive: true, force: true });
  }
}
