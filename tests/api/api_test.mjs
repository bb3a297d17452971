// api_test.mjs — the HTTP API against a real `hilbench serve` this test starts itself
// (loopback, a free port, a temporary store): every endpoint's status codes and JSON
// shapes, a full run on `none` and one on `virtual`, two runs on one board queued one
// after the other, cancelling, stopping, deleting, the live stream, bad inputs (all 4xx,
// never 5xx, nothing stored), the static files' rules, the token rules, and a clean
// shutdown with a run going.
import fs from 'node:fs';
import path from 'node:path';
import http from 'node:http';
import net from 'node:net';
import { spawn, spawnSync } from 'node:child_process';
import { BIN, ROOT, check, summary, request, startServer, waitFinal, sleep, freePort } from './lib.mjs';

// LONG paces to the wall clock (real time on none): a run that lasts until stopped,
// writing 250 rows/s like a run someone watches.
const LONG = { scenario: 'hover', board: 'none', duration_s: 86400, rate_hz: 250, mode: 'realtime' };
const SHORT = { scenario: 'paper-fig4', board: 'none', duration_s: 1 };

let srv;
// JSON text with keys sorted at every level: equal objects give equal text.
const canonical = v => JSON.stringify(v, (k, x) => x && typeof x === 'object' && !Array.isArray(x)
  ? Object.fromEntries(Object.keys(x).sort().map(key => [key, x[key]])) : x);

// Min/max downsampling: a bucket gives two points, at its first and last row's time,
// holding its minimum and its maximum. So every time shown is a row's, every value shown
// is a value of a row near it, and every row lies within the extremes shown for its
// bucket, so within the points on either side of it.
function checkBucketExtremes(tFull, vFull, tDown, vDown, name) {
  const at = new Map(tFull.map((t, i) => [t, i]));
  check(tDown.every(t => at.has(t)), `every downsampled ${name} time is a row's time`);
  const foreign = tDown.filter((t, j) => {
    const from = at.get(tDown[Math.max(0, j - 1)]), to = at.get(tDown[Math.min(tDown.length - 1, j + 1)]);
    return !vFull.slice(from, to + 1).includes(vDown[j]);
  }).length;
  check(foreign === 0, `every downsampled ${name} value is a row's value within its bucket (${foreign} not)`);
  let outside = 0, j = 0;
  for (let i = 0; i < tFull.length; i++) {
    while (j + 1 < tDown.length && tDown[j + 1] <= tFull[i]) j++;
    const near = vDown.slice(Math.max(0, j - 2), j + 4);
    if (vFull[i] < Math.min(...near) || vFull[i] > Math.max(...near)) outside++;
  }
  check(outside === 0, `every ${name} row lies within its bucket's extremes (${outside} of ${tFull.length} outside)`);
}
const get = p => request(srv.base, { path: p });
const post = (p, body, headers) => request(srv.base, { method: 'POST', path: p, body, headers });
const del = p => request(srv.base, { method: 'DELETE', path: p, headers: { 'Content-Type': 'application/json' } });
const total = async () => (await get('/api/experiments?limit=1')).json.total;

async function catalogue() {
  const h = await get('/api/health');
  check(h.status === 200 && h.json.ok === true && typeof h.json.version === 'string', 'GET /api/health', h.json);
  check(h.headers['x-content-type-options'] === 'nosniff', 'API answers carry nosniff');
  check(!('access-control-allow-origin' in h.headers), 'no CORS header');

  const s = await get('/api/scenarios');
  const names = (s.json?.scenarios || []).map(x => x.name);
  check(s.status === 200, 'GET /api/scenarios 200');
  for (const n of ['paper-fig4', 'paper-fig5', 'paper-fig6', 'hover', 'step-roll', 'step-pitch', 'step-yaw', 'step-alt', 'motor-step'])
    check(names.includes(n), `scenario ${n} listed`);
  const hover = s.json.scenarios.find(x => x.name === 'hover');
  check(Array.isArray(hover.params) && hover.params.every(p => typeof p.key === 'string' && 'default' in p && 'unit' in p),
    'scenario params carry key, default, unit', hover.params);
  check(typeof hover.default_duration_s === 'number' && typeof hover.default_airframe === 'string', 'scenario defaults');

  // The flight gains (the flight code's parameter table), for the page's Start form.
  const g = await get('/api/gains');
  const gains = g.json?.gains || [];
  check(g.status === 200 && gains.length >= 30 && gains.every(x => typeof x.key === 'string' && typeof x.unit === 'string' &&
    typeof x.description === 'string' && typeof x.group === 'string' && [x.default, x.min, x.max].every(Number.isFinite) &&
    x.min <= x.default && x.default <= x.max), 'GET /api/gains: key, default, min, max, unit, description, group', gains.slice(0, 2));
  const rllP = gains.find(x => x.key === 'ATC_RAT_RLL_P');
  check(rllP && rllP.default === 0.05 && rllP.min === 0 && rllP.max === 1 && rllP.unit === 'per rad/s', 'ATC_RAT_RLL_P as the flight table has it', rllP);
  check(gains.find(x => x.key === 'MOT_THST_HOVER')?.default_from === 'airframe', 'MOT_THST_HOVER says its default comes from the airframe');
  check(gains.filter(x => x.unit === '' && !/units|0 to 1/.test(x.description)).length === 0, 'every gain has a unit or says what it is measured in',
    gains.filter(x => x.unit === '').map(x => x.key));
  // Its bounds are the ones a run is checked against: the max is taken, just above it is not.
  const atMax = await post('/api/experiments', { scenario: 'hover', duration_s: 0.2, params: { ATC_RAT_RLL_P: rllP?.max } });
  const aboveMax = await post('/api/experiments', { scenario: 'hover', duration_s: 0.2, params: { ATC_RAT_RLL_P: (rllP?.max ?? 1) * 1.01 } });
  check(atMax.status === 201 && aboveMax.status === 400 && /ATC_RAT_RLL_P/.test(aboveMax.json?.error || ''),
    'a gain at its listed max is taken, just above it refused naming it', [atMax.status, aboveMax.status, aboveMax.json]);
  if (atMax.json?.id) await waitFinal(srv.base, atMax.json.id, 30000);
  check((await post('/api/gains', {})).status === 405, 'POST /api/gains is 405');

  const b = await get('/api/boards');
  const specs = (b.json?.boards || []).map(x => x.spec);
  check(b.status === 200 && specs.includes('none') && specs.includes('virtual'), 'GET /api/boards lists none and virtual', specs);
  check(b.json.boards.every(x => 'running' in x && typeof x.waiting === 'number'), 'boards carry their load');
  // The kernel's console (console=ttyS0 here) is a port but no board: listed as such,
  // refused by POST with nothing stored; checked wherever the machine has one.
  let activeConsoles = [];
  try { activeConsoles = fs.readFileSync('/sys/class/tty/console/active', 'utf8').trim().split(/\s+/); } catch { /* none */ }
  check(b.json.boards.every(x => x.console === (x.kind === 'serial' &&
    activeConsoles.includes(x.spec.replace(/^serial:\/dev\//, '')))),
  'each board says whether it is the kernel console, and only the console ports say so',
  b.json.boards.map(x => [x.spec, x.console]));
  const consolePort = b.json.boards.find(x => x.console);
  if (consolePort) {
    const before = (await get('/api/experiments')).json.total;
    const r = await post('/api/experiments', { scenario: 'hover', board: `${consolePort.spec}@57600`, props_off: true, duration_s: 1 });
    const after = (await get('/api/experiments')).json.total;
    check(r.status === 400 && /kernel's console/.test(r.json?.error || '') && after === before,
      `a run on the console ${consolePort.spec} is refused, saying why, nothing stored`, [r.status, r.json, before, after]);
  } else {
    console.log('note: no kernel console among the serial ports here; the console refusal is not exercised');
  }

  const a = await get('/api/airframes');
  const x525 = a.json?.airframes?.find(x => x.name === 'x525');
  check(a.status === 200 && x525 && x525.motors.length === 4 && x525.motors.every(m => m.position && m.spin),
    'GET /api/airframes: motors with position and spin', x525);
}

async function staticFiles() {
  const r = await get('/');
  check(r.status === 200 && r.headers['content-type'].startsWith('text/html'), 'GET / is the page');
  check(/default-src 'none'/.test(r.headers['content-security-policy'] || '') &&
    /script-src 'self'/.test(r.headers['content-security-policy']), 'page has a Content-Security-Policy');
  check(r.headers['x-content-type-options'] === 'nosniff', 'page has nosniff');
  const types = { '/app.js': 'text/javascript', '/style.css': 'text/css', '/vendor/uPlot.esm.js': 'text/javascript',
    '/vendor/uPlot.min.css': 'text/css', '/favicon.svg': 'image/svg+xml' };
  for (const [p, t] of Object.entries(types)) {
    const x = await get(p);
    check(x.status === 200 && x.headers['content-type'].startsWith(t), `${p} served as ${t}`, x.status);
  }
  for (const p of ['/../server/serve.c', '/%2e%2e/server/serve.c', '/%2E%2E/%2E%2E/etc/passwd', '/vendor/../../Makefile',
    '/vendor/%2e%2e/%2e%2e/Makefile', '/.gitignore', '//etc/passwd', '/index.html%00.js', '/nothing-here.js',
    '/../../../../etc/passwd', '/web/index.html', '/app.js/..']) {
    const x = await get(p);
    check(x.status >= 400 && x.status < 500 && !/hilbench serve|root:/.test(x.text), `static ${p} refused (${x.status})`);
  }
  const post = await request(srv.base, { method: 'POST', path: '/index.html', body: {}, headers: {} });
  check(post.status === 405, 'POST to a static file is 405', post.status);
}

async function fullRunOnNone() {
  const r = await post('/api/experiments', SHORT);
  check(r.status === 201 && Number.isInteger(r.json.id) && ['queued', 'running'].includes(r.json.status),
    'POST /api/experiments 201 {id,status}', r.json);
  const id = r.json.id;
  const e = await waitFinal(srv.base, id, 60000);
  check(e.status === 'done', `run ${id} on none reaches done`, e);
  for (const k of ['id', 'scenario', 'airframe', 'board', 'mode', 'rate_hz', 'seed', 'status', 'reason', 'created_at',
    'started_at', 'finished_at', 'params', 'provenance', 'metrics'])
    check(k in e, `experiment object has ${k}`);
  check(e.progress === 1, 'a done run has progress 1', e.progress);
  const again = await get(`/api/experiments/${id}`);
  check(JSON.stringify(again.json) === JSON.stringify(e), 'GET of a finished run answers the same object twice');
  const cli = spawnSync(BIN, ['show', String(id), '--json', '--db', path.join(srv.dir, 'hilbench.db')], { cwd: ROOT, encoding: 'utf8' });
  check(cli.status === 0, '`hilbench show ID --json` reads the store the server writes', (cli.stderr || '').slice(0, 200));
  let shown = null;
  try { shown = JSON.parse(cli.stdout); } catch { /* checked below */ }
  check(shown && canonical(shown) === canonical(e), '`hilbench show ID --json` and GET /api/experiments/ID give the same object',
    cli.stdout.slice(0, 200));
  // ...spelled alike: every real in its shortest form, as the API (and JavaScript) has it
  const sigDigits = tok => tok.split(/e/i)[0].replace(/[-.]/g, '').replace(/^0+/, '').length;
  const shortest = v => { for (let p = 1; p <= 17; p++) if (Number(v.toPrecision(p)) === v) return p; return 17; };
  const longReals = (cli.stdout.replace(/"(?:[^"\\]|\\.)*"/g, '""').match(/-?\d+\.\d+(e-?\d+)?/g) || [])
    .filter(tok => !tok.endsWith('.0') && sigDigits(tok) > shortest(Number(tok)));
  check(longReals.length === 0, '`hilbench show ID --json` spells each real shortest, as GET does', longReals.slice(0, 5));

  const s = await get(`/api/experiments/${id}/samples?fields=t_s,alt_m,yaw_rad&max_points=50`);
  check(s.status === 200 && s.json.columns && Array.isArray(s.json.columns.t_s) && Array.isArray(s.json.columns.alt_m),
    'samples are columnar', s.json && Object.keys(s.json));
  check(s.json.columns.t_s.length <= 50 && s.json.columns.t_s.length > 10 && s.json.columns.alt_m.length === s.json.columns.t_s.length,
    'samples downsampled to max_points', s.json.columns.t_s.length);
  const full = await get(`/api/experiments/${id}/samples?fields=alt_m&max_points=0`);
  const altFull = full.json.columns.alt_m, altDown = s.json.columns.alt_m;
  check(Math.max(...altDown) === Math.max(...altFull) && Math.min(...altDown) === Math.min(...altFull),
    'downsampling keeps the extremes');
  checkBucketExtremes(full.json.columns.t_s, altFull, s.json.columns.t_s, altDown, 'alt_m');
  // a noisy column over 5,000 rows: plain decimation would lose most spikes
  const noisy = await post('/api/experiments', { scenario: 'hover', board: 'none', duration_s: 20 });
  const ne = await waitFinal(srv.base, noisy.json.id, 60000);
  check(ne.status === 'done', 'a 20 s hover with sensor noise', ne.status);
  const nf = await get(`/api/experiments/${noisy.json.id}/samples?fields=acc_z_ms2&max_points=0`);
  const nd = await get(`/api/experiments/${noisy.json.id}/samples?fields=acc_z_ms2&max_points=200`);
  check(nd.json.columns.t_s.length <= 200 && nd.json.columns.t_s.length >= 100,
    'max_points=200 of 5,000 rows gives 100 to 200 points', nd.json.columns.t_s.length);
  checkBucketExtremes(nf.json.columns.t_s, nf.json.columns.acc_z_ms2, nd.json.columns.t_s, nd.json.columns.acc_z_ms2, 'acc_z_ms2');
  const bad = await get(`/api/experiments/${id}/samples?fields=nope`);
  check(bad.status === 400 && bad.json.error, 'unknown sample field is 400', bad.json);
  const badmp = await get(`/api/experiments/${id}/samples?max_points=-4`);
  check(badmp.status === 400, 'negative max_points is 400', badmp.status);

  const csv = await get(`/api/experiments/${id}/samples.csv`);
  const header = csv.text.split('\n')[0];
  check(csv.status === 200 && csv.headers['content-type'].startsWith('text/csv') && header.startsWith('t_s,x_m,y_m,z_m,alt_m'),
    'samples.csv with the vocabulary header', header.slice(0, 60));
  check(/attachment/.test(csv.headers['content-disposition'] || ''), 'csv is a download');
  const rows = csv.text.trim().split('\n').length - 1;
  check(rows === e.samples || e.samples === undefined, 'csv has every row', { rows, samples: e.samples });
  const ej = await get(`/api/experiments/${id}/export.json`);
  check(ej.status === 200 && ej.json && Array.isArray(ej.json.rows), 'export.json download', ej.status);
  return id;
}

async function listing(doneId) {
  const l = await get('/api/experiments');
  check(l.status === 200 && Array.isArray(l.json.experiments) && typeof l.json.total === 'number', 'GET /api/experiments shape');
  const byScenario = await get('/api/experiments?scenario=paper-fig4&status=done');
  check(byScenario.json.experiments.length >= 1 && byScenario.json.experiments.every(x => x.scenario === 'paper-fig4' && x.status === 'done'),
    'filter by scenario and status');
  const none = await get('/api/experiments?scenario=hover&board=virtual&status=done&since=2000-01-01&until=2000-01-02');
  check(none.status === 200 && none.json.total === 0, 'date window with no runs');
  const sorted = await get('/api/experiments?sort=id&order=asc&limit=2&offset=0');
  const ids = sorted.json.experiments.map(x => x.id);
  check(sorted.status === 200 && ids.length <= 2 && ids.every((v, i) => i === 0 || v > ids[i - 1]), 'sort and limit', ids);
  const metricHigh = await get('/api/experiments?metric.wall_s.max=1000000');
  const metricNone = await get('/api/experiments?max_wall_s=-1');
  check(metricHigh.status === 200 && metricNone.status === 200 && metricNone.json.total === 0 && metricHigh.json.total >= 1,
    'metric thresholds (metric.NAME.max and max_NAME)', [metricHigh.status, metricHigh.json?.total, metricNone.json?.total]);
  for (const q of ['sort=;DROP TABLE experiments', 'order=sideways', 'limit=abc', 'offset=-1', 'bogus=1', 'status=flying', 'since=yesterday']) {
    const [k, v] = q.split('=');
    const r = await get(`/api/experiments?${k}=${encodeURIComponent(v)}`);
    check(r.status === 400 && r.json?.error, `list ?${q} is 400`, r.status);
  }
  const inj = await get(`/api/experiments?scenario=${encodeURIComponent("x' OR '1'='1")}`);
  check(inj.status === 200 && inj.json.total === 0, 'SQL-looking filter value matches nothing', inj.json?.total);
  const page = await get(`/api/experiments?limit=1&offset=0`);
  check(page.json.experiments.length === 1 && page.json.total >= 1, 'paging');
  // A date alone is its whole day: since=until=the day a run was made lists it.
  const day = (await get(`/api/experiments/${doneId}`)).json.created_at.slice(0, 10);
  const sameDay = await get(`/api/experiments?since=${day}&until=${day}&limit=1000`);
  check(sameDay.status === 200 && sameDay.json.experiments.some(x => x.id === doneId),
    `since=until=${day} lists the run made that day`, sameDay.json?.total);
  const swapped = await get('/api/experiments?since=2026-12-13&until=2026-12-12');
  check(swapped.status === 400 && /until earlier than since/.test(swapped.json?.error || ''),
    'list with until before since is 400, saying so', [swapped.status, swapped.json?.error]);
  for (const q of ['since=2026-02-30', 'until=2026-13-01', 'until=2026-12-13T24:00', 'since=2026-12-1']) {
    const r = await get(`/api/experiments?${q}`);
    const field = q.split('=')[0];
    check(r.status === 400 && r.json?.error?.startsWith(`${field}:`) && /YYYY-MM-DD/.test(r.json.error),
      `list ?${q} is 400 naming ${field} and the accepted forms`, [r.status, r.json?.error]);
  }
  // The newest run deleted: the next one gets a new id, never the deleted one's.
  const newest = await post('/api/experiments', SHORT);
  await waitFinal(srv.base, newest.json.id, 60000);
  const gone = await del(`/api/experiments/${newest.json.id}`);
  const next = await post('/api/experiments', SHORT);
  check(newest.status === 201 && gone.status === 200 && next.status === 201 && next.json.id > newest.json.id,
    'an id is never reused after the newest run is deleted', [newest.json?.id, gone.status, next.json?.id]);
  await waitFinal(srv.base, next.json.id, 60000);
  return doneId;
}

async function queueing() {
  const a = await post('/api/experiments', LONG);
  check(a.json.status === 'running' && a.json.place === 0,
    'a start on an idle board answers running, place 0 (not in line behind nothing)', a.json);
  for (let i = 0; i < 100; i++) {  // its runner picks it up
    if ((await get(`/api/experiments/${a.json.id}`)).json.place === 0) break;
    await sleep(50);
  }
  const b = await post('/api/experiments', SHORT);
  check(a.status === 201 && b.status === 201, 'two runs on one board accepted');
  check(b.json.status === 'queued' && b.json.place === 1, 'the second waits, first in line', b.json);
  const bq = await get(`/api/experiments/${b.json.id}`);
  check(bq.json.status === 'queued' && bq.json.place === 1, 'GET shows the queued place', bq.json);
  const c = await post('/api/experiments', SHORT);
  check(c.json.place === 2, 'a third is second in line', c.json);
  const cancel = await post(`/api/experiments/${c.json.id}/stop`, {});
  check(cancel.status === 200 && cancel.json.status === 'aborted', 'a queued run can be cancelled', cancel.json);
  const cGet = await get(`/api/experiments/${c.json.id}`);
  check(cGet.json.status === 'aborted' && !('place' in cGet.json && cGet.json.place !== null && cGet.json.place >= 0),
    'the cancelled run is aborted and out of line', cGet.json);
  // Many starts at once: each row's id and its place in line follow one order (first
  // come, first served by id), then all are cancelled.
  const burst = await Promise.all(Array.from({ length: 12 }, () => post('/api/experiments', SHORT)));
  const queuedNow = burst.filter(r => r.status === 201).map(r => r.json).sort((x, y) => x.id - y.id);
  check(queuedNow.length === 12 && queuedNow.every((r, i) => r.status === 'queued' && (i === 0 || r.place > queuedNow[i - 1].place)),
    '12 starts at once: places follow ids (first come, first served)', queuedNow.map(r => [r.id, r.place]));
  const cancels = await Promise.all(queuedNow.map(r => post(`/api/experiments/${r.id}/stop`, {})));
  check(cancels.every(r => r.status === 200), 'and each is cancelled', cancels.map(r => r.status));
  const delRunning = await del(`/api/experiments/${a.json.id}`);
  check(delRunning.status === 409, 'DELETE of a running run is refused (409)', delRunning.status);
  const delQueued = await del(`/api/experiments/${b.json.id}`);
  check(delQueued.status === 409 && /is queued: cancel it first/.test(delQueued.json?.error || ''),
    'DELETE of a queued run is refused (409), "cancel it first"', [delQueued.status, delQueued.json]);
  await sleep(300);
  const aRun = await get(`/api/experiments/${a.json.id}`);
  check(aRun.json.status === 'running' && aRun.json.place === 0 && aRun.json.progress >= 0, 'the first runs', aRun.json);
  const stop = await post(`/api/experiments/${a.json.id}/stop`, {});
  check(stop.status === 202, 'POST stop on a running run is 202', stop.status);
  const aEnd = await waitFinal(srv.base, a.json.id, 20000);
  check(aEnd.status === 'aborted' && aEnd.reason === 'stopped', 'the stopped run ends aborted, reason "stopped"', aEnd);
  check(Number.isFinite(aEnd.metrics?.jitter_p99_us) && Number.isInteger(aEnd.metrics?.deadline_misses) &&
    aEnd.metrics.sched_fifo === false, 'a real-time run on none records its jitter and deadline misses', aEnd.metrics);
  const bEnd = await waitFinal(srv.base, b.json.id, 60000);
  check(bEnd.status === 'done', 'then the queued one runs to done', bEnd);
  check(Date.parse(bEnd.started_at) >= Date.parse(aEnd.finished_at),
    'one after the other: the second started after the first ended', [aEnd.finished_at, bEnd.started_at]);
  const stopDone = await post(`/api/experiments/${b.json.id}/stop`, {});
  check(stopDone.status === 409, 'stop of a finished run is 409', stopDone.status);
  // One line per serial device, whatever baud rate the spec names.
  // (not on the kernel's console, console=ttyS0 on many VMs: a run would write MAVLink
  // to it; tests/cli/test_cli_queue_device.sh checks the same on a pty)
  let consoles = [];
  try { consoles = fs.readFileSync('/sys/class/tty/console/active', 'utf8').trim().split(/\s+/); } catch { /* none */ }
  const serial = (await get('/api/boards')).json.boards.find(x => x.kind === 'serial' &&
    !consoles.includes(x.spec.replace(/@\d+$/, '').replace(/^serial:\/dev\//, '')));
  if (serial) {
    const dev = serial.spec.replace(/@\d+$/, '');
    const s1 = await post('/api/experiments', { scenario: 'hover', board: `${dev}@57600`, props_off: true, duration_s: 1 });
    const s2 = await post('/api/experiments', { scenario: 'hover', board: dev, props_off: true, duration_s: 1 });
    await sleep(300); // both runners (if there were two lines) would have started by now
    const g1 = (await get(`/api/experiments/${s1.json.id}`)).json;
    const g2 = (await get(`/api/experiments/${s2.json.id}`)).json;
    check(s1.status === 201 && s2.status === 201 && g1.place === 0 && g2.status === 'queued' && g2.place === 1,
      `${dev}@57600 and ${dev} wait in one line`, [g1.status, g1.place, g2.status, g2.place]);
    await post(`/api/experiments/${s2.json.id}/stop`, {});
    await post(`/api/experiments/${s1.json.id}/stop`, {});
    await waitFinal(srv.base, s1.json.id, 20000);
    await waitFinal(srv.base, s2.json.id, 20000);
  } else {
    console.log('note: no serial port here but the console; one line per device is checked on a pty by tests/cli/test_cli_queue_device.sh');
  }
  return a.json.id;
}

// Listen to /live: returns the events array (filled as they come) and a promise that
// is true when the server ends the stream, false on an error or after ms.
function listenLive(base, id, ms) {
  const events = [];
  const done = new Promise(resolve => {
    const u = new URL(base);
    const req = http.get({ host: u.hostname, port: u.port, path: `/api/experiments/${id}/live` }, res => {
      events.contentType = res.headers['content-type'];
      let buf = '';
      res.on('data', d => {
        buf += d;
        let i;
        while ((i = buf.indexOf('\n\n')) >= 0) {
          const block = buf.slice(0, i); buf = buf.slice(i + 2);
          const ev = /^event: (.*)$/m.exec(block)?.[1];
          const data = /^data: (.*)$/m.exec(block)?.[1];
          if (ev) events.push({ ev, data: JSON.parse(data), at: Date.now() });
        }
      });
      res.on('end', () => resolve(true));
    });
    req.on('error', () => resolve(false));
    setTimeout(() => { req.destroy(); resolve(false); }, ms);
  });
  return { events, done };
}

async function liveStream() {
  const a = await post('/api/experiments', LONG);
  const id = a.json.id;
  const { events, done } = listenLive(srv.base, id, 20000);
  await sleep(1500);
  await post(`/api/experiments/${id}/stop`, {});
  const ended = await done;
  check(events.contentType === 'text/event-stream', 'live is text/event-stream', events.contentType);
  check(ended, 'the live stream closes at the end of the run');
  const kinds = new Set(events.map(e => e.ev));
  check(kinds.has('status') && kinds.has('progress') && kinds.has('samples') && kinds.has('end'),
    'live sends status, progress, samples and end', [...kinds]);
  const samples = events.filter(e => e.ev === 'samples');
  check(samples.length >= 5 && samples.every(e => Array.isArray(e.data.columns.t_s) && e.data.columns.t_s.length <= 200),
    'live samples arrive in many small events', samples.length);
  const span = samples.length > 1 ? (samples[samples.length - 1].at - samples[0].at) / (samples.length - 1) : 0;
  check(span >= 30 && span <= 200, 'about 20 sample events a second', span.toFixed(1) + ' ms apart');
  const end = events[events.length - 1];
  check(end.ev === 'end' && end.data.status === 'aborted', 'the last event is end (aborted)', end);
  const after = await get(`/api/experiments/${id}/live`);
  check(after.status === 200 && /event: end/.test(after.text), 'live on a finished run answers its end at once');
  // A HEAD has no body (none after the headers: a keep-alive client would read it as
  // a broken next response).
  for (const p of [`/api/experiments/${id}/live`, `/api/experiments/${id}/samples.csv`, `/api/experiments/${id}/export.json`]) {
    const out = await raw(`HEAD ${p} HTTP/1.1\r\nHost: ${new URL(srv.base).host}\r\nConnection: close\r\n\r\n`);
    const end = out.indexOf('\r\n\r\n');
    check(/^HTTP\/1\.1 200/.test(out) && end > 0 && out.length === end + 4, `HEAD ${p.split('/').pop()}: 200, headers only`,
      JSON.stringify(out.slice(end, end + 60)));
  }
  const unknown = await get('/api/experiments/987654/live');
  check(unknown.status === 404, 'live on an unknown id is 404');
  // a page leaving a live view closes its stream: an ordinary end, not a logged fault
  const b = await post('/api/experiments', LONG);
  const early = listenLive(srv.base, b.json.id, 1000);
  check((await early.done) === false && early.events.length > 0, 'a client closes a live stream after a second');
  await sleep(800);
  check(!/no longer available for sending/.test(srv.log()), 'the server logs nothing when a client closes a live stream');
  await post(`/api/experiments/${b.json.id}/stop`, {});
  await waitFinal(srv.base, b.json.id, 20000);
  return id;
}

// One address other than loopback may hold at most PER_IP_LIMIT connections
// (server/http.h): idle sockets beyond it are closed by the server at once, so one
// host cannot take every slot. Loopback is exempt (every local client is 127.0.0.1
// there; a local script holding 64 sockets must not cut the page off its Stop): it has
// only the global limit. The per-address limit is shown on this machine's own
// non-loopback address (a server listening there with a token; the peer then is that
// address), when it has one.
const PER_IP_LIMIT = 64;
function holdSockets(host, port, n) {
  const opened = [];
  for (let i = 0; i < n; i++) {
    const sock = net.connect({ host, port });
    const s = { sock, closed: false, data: false };
    sock.on('data', () => { s.data = true; });
    sock.on('error', () => {});
    sock.on('close', () => { s.closed = true; });
    opened.push(s);
  }
  return opened;
}

function rawTo(host, port, text) {
  return new Promise(resolve => {
    const sock = net.connect({ host, port }, () => sock.write(text));
    let out = '';
    sock.on('data', d => { out += d; });
    sock.on('error', () => resolve(out));
    sock.on('close', () => resolve(out));
    setTimeout(() => { sock.destroy(); resolve(out); }, 3000);
  });
}

async function connectionLimit() {
  const u = new URL(srv.base);
  const run = await post('/api/experiments', LONG);
  const local = holdSockets(u.hostname, Number(u.port), PER_IP_LIMIT + 36);
  await sleep(1500);
  const closedLocal = local.filter(s => s.closed).length;
  check(closedLocal === 0, `${local.length} idle loopback sockets: all held (loopback has no per-address limit)`, { closed: closedLocal });
  const t0 = Date.now();
  const h = await rawTo(u.hostname, Number(u.port), `GET /api/health HTTP/1.1\r\nHost: ${u.host}\r\nConnection: close\r\n\r\n`);
  const stop = await post(`/api/experiments/${run.json.id}/stop`, {});
  check(/^HTTP\/1\.1 200/.test(h) && stop.status === 202 && Date.now() - t0 < 2000,
    'with them held: /api/health on a new connection and a Stop answer at once', { health: h.slice(0, 40), stop: stop.status, ms: Date.now() - t0 });
  check((await waitFinal(srv.base, run.json.id, 20000)).status === 'aborted', 'and the run stops');
  for (const s of local) s.sock.destroy();

  // The limit itself, on loopback (tests talk to loopback only): a second server with
  // HILBENCH_HTTP_LIMIT_LOOPBACK=1 counts 127.0.0.1 as it counts any other peer.
  const lan = '127.0.0.1';
  const dir = fs.mkdtempSync(path.join(path.dirname(srv.dir), 'hilbench-web-limit-'));
  const t = await startServer({ host: lan, dir, env: { HILBENCH_HTTP_LIMIT_LOOPBACK: '1' } });
  try {
    const opened = holdSockets(lan, t.port, PER_IP_LIMIT + 16);
    await sleep(1500);
    const closed = opened.filter(s => s.closed).length, held = opened.length - closed;
    // (the start's keep-alive probe may hold a slot; the daemon's threads accept in
    // parallel, so a few over the limit may slip in)
    check(held >= PER_IP_LIMIT - 4 && held <= PER_IP_LIMIT + 8 && closed >= 8 && opened.every(s => !s.data),
      `${opened.length} idle sockets from ${lan}: ${PER_IP_LIMIT} held, the rest closed at once without an answer`, { held, closed });
    const blocked = await rawTo(lan, t.port, `GET /api/health HTTP/1.1\r\nHost: ${lan}:${t.port}\r\nConnection: close\r\n\r\n`);
    check(blocked === '', `with the limit held, a request on a new connection from ${lan} finds no room (closed unanswered)`, blocked.slice(0, 80));
    for (const s of opened) s.sock.destroy();
    await sleep(200);
    const again = await rawTo(lan, t.port, `GET /api/health HTTP/1.1\r\nHost: ${lan}:${t.port}\r\nConnection: close\r\n\r\n`);
    check(/^HTTP\/1\.1 200/.test(again), 'once they are closed it answers again at once', again.slice(0, 80));
  } finally {
    await t.stop();
    fs.rmSync(dir, { recursive: true, force: true });
  }
}

// An idle connection is closed by the server after HTTP_IDLE_TIMEOUT_S (15 s), so idle
// sockets hold their slots for seconds, not a minute. Opened at the start, checked at
// the end of the test (which takes longer than that).
function idleProbe() {
  const u = new URL(srv.base);
  const t0 = Date.now();
  const sock = net.connect({ host: u.hostname, port: Number(u.port) });
  sock.on('error', () => {});
  let closedAfter = null;
  sock.on('close', () => { closedAfter = Date.now() - t0; });
  return () => { sock.destroy(); return closedAfter; };
}

// Progress as the run goes: a 4 s real-time run on none sends progress events that
// rise (the first is 0, the last 1), several of them strictly between, and a GET in the
// middle of it answers a progress strictly between 0 and 1.
async function liveProgress() {
  const a = await post('/api/experiments', { scenario: 'hover', board: 'none', duration_s: 4, mode: 'realtime' });
  const id = a.json.id;
  const { events, done } = listenLive(srv.base, id, 20000);
  await sleep(2000);
  const mid = (await get(`/api/experiments/${id}`)).json;
  check(mid.status === 'running' && mid.progress > 0 && mid.progress < 1, 'a GET 2 s into a 4 s real-time run: 0 < progress < 1',
    { status: mid.status, progress: mid.progress });
  check(await done, 'its live stream ends with the run');
  const ps = events.filter(e => e.ev === 'progress').map(e => e.data.progress);
  const rising = ps.every((p, i) => i === 0 || p > ps[i - 1]);
  const between = ps.filter(p => p > 0 && p < 1);
  check(rising && between.length >= 10 && ps[ps.length - 1] === 1, 'live progress events rise through the run to 1',
    { n: ps.length, between: between.length, first: ps.slice(0, 3), last: ps.slice(-3) });
  const spread = between.length ? between[between.length - 1] - between[0] : 0;
  check(spread > 0.5, 'and span most of it', spread);
  check((await waitFinal(srv.base, id, 10000)).status === 'done', 'the run is done');
}

// A stored board message that is not UTF-8 (a STATUSTEXT cut at its 50 bytes inside a
// character; put in the store here with the sqlite3 shell): the run's object and the
// live `message` event carry it, its bad byte spelled \xNN, instead of dropping it.
async function badEventText() {
  const a = await post('/api/experiments', LONG);
  const id = a.json.id;
  for (let i = 0; i < 100 && !((await get(`/api/experiments/${id}`)).json.samples > 0); i++) await sleep(50);
  // BEGIN IMMEDIATE takes the write lock first, waiting for the run's sample writer
  // (an INSERT on its own would start as a reader and get SQLITE_BUSY at once if the
  // writer committed meanwhile).
  const sql = `.timeout 5000\nBEGIN IMMEDIATE;\nINSERT INTO events (experiment_id, at, t_s, kind, message) VALUES (${id}, ` +
    `CAST(strftime('%s','now') AS REAL), 0.5, 'board', CAST(X'626F617264207361797320C3' AS TEXT));\nCOMMIT;\n`;
  let ins = null;
  for (let i = 0; i < 5 && ins?.status !== 0; i++) {
    ins = spawnSync('sqlite3', ['-bail', path.join(srv.dir, 'hilbench.db')], { input: sql, encoding: 'utf8', timeout: 10000 });
    if (ins.status !== 0) await sleep(200);
  }
  check(ins.status === 0, 'a board message cut inside a character stored (sqlite3)', ins.stderr);
  const { events, done } = listenLive(srv.base, id, 20000);
  for (let i = 0; i < 40 && !events.some(e => e.ev === 'message'); i++) await sleep(100);
  const running = (await get(`/api/experiments/${id}`)).json;
  await post(`/api/experiments/${id}/stop`, {});
  await done;
  const msg = events.find(e => e.ev === 'message');
  check(msg && msg.data.message === 'board says \\xC3' && msg.data.kind === 'board', 'the live stream sends it as a message event, \\xC3 for the cut byte',
    events.filter(e => e.ev === 'message'));
  const ev = ev0 => (ev0?.events || []).find(e => e.kind === 'board');
  check(ev(running)?.message === 'board says \\xC3', 'GET /api/experiments/ID of the running run has its message', ev(running));
  const final = await waitFinal(srv.base, id, 20000);
  check(final.status === 'aborted' && ev(final)?.message === 'board says \\xC3', 'and so does the finished run', ev(final));
}

async function deleting(id) {
  const d = await del(`/api/experiments/${id}`);
  check(d.status === 200 && d.json.deleted === id, 'DELETE a finished run', d.json);
  const g = await get(`/api/experiments/${id}`);
  check(g.status === 404 && g.json.error, 'then GET is 404');
  const d2 = await del(`/api/experiments/${id}`);
  check(d2.status === 404, 'DELETE again is 404');
  const l = await get(`/api/experiments?limit=1000`);
  check(!l.json.experiments.some(x => x.id === id), 'gone from the list');
}

// GETs racing a DELETE of the same finished run: once the DELETE has answered, the
// run is gone for good, from the object cache and the samples cache alike.
async function deleteRace() {
  const ids = [];
  for (let i = 0; i < 40; i++) {
    const r = await post('/api/experiments', { ...SHORT, duration_s: 0.2 });
    check(r.status === 201, `race run ${i} created`, r.status);
    if (r.status === 201) ids.push(r.json.id);
    if (i % 10 === 9) // stay under the board's queue limit
      for (const id of ids.slice(-10)) await waitFinal(srv.base, id, 20000);
  }
  let stale = 0, staleSamples = 0;
  for (const id of ids) {
    const gets = [0, 1, 2, 3].map(() => get(`/api/experiments/${id}`));
    const samples = [0, 1].map(() => get(`/api/experiments/${id}/samples?max_points=50`));
    const deleting = del(`/api/experiments/${id}`);
    const later = [0, 1, 2, 3].map(() => get(`/api/experiments/${id}`));
    const d = await deleting;
    await Promise.all([...gets, ...samples, ...later]);
    check(d.status === 200, `race run ${id} deleted`, d.status);
    if ((await get(`/api/experiments/${id}`)).status !== 404) stale++;
    if ((await get(`/api/experiments/${id}/samples?max_points=50`)).status !== 404) staleSamples++;
  }
  check(stale === 0, `no deleted run still served after its DELETE (${stale} of ${ids.length})`);
  check(staleSamples === 0, `no deleted run's samples still served (${staleSamples} of ${ids.length})`);
}

async function badInputs() {
  const before = await total();
  const anyId = (await get('/api/experiments?limit=1')).json.experiments[0]?.id ?? 1;
  const big = JSON.stringify({ scenario: 'hover', pad: 'x'.repeat(70 * 1024) });
  let deep = '{"scenario":"hover","params":' + '{"a":'.repeat(40) + '1' + '}'.repeat(40) + '}';
  // Nesting beyond 8 levels is refused as such, before anything else is looked at:
  // inside params, in a field that would be refused for its type, in an unknown field,
  // as the whole body; each answer names the depth (every other refusal says another
  // thing), so a missing depth check shows.
  const nested = [
    ['deeply nested JSON inside params', deep],
    ['deeply nested JSON in a known field', '{"scenario":"hover","seed":' + '['.repeat(40) + '1' + ']'.repeat(40) + '}'],
    ['deeply nested JSON in an unknown field', '{"scenario":"hover","x":' + '{"a":'.repeat(40) + '1' + '}'.repeat(40) + '}'],
    ['deeply nested JSON as the body', '['.repeat(40) + '1' + ']'.repeat(40)],
    ['nine levels of arrays', '{"scenario":"hover","params":{"a":' + '['.repeat(8) + '1' + ']'.repeat(8) + '}}'],
  ];
  for (const [what, body] of nested) {
    const r = await request(srv.base, { method: 'POST', path: '/api/experiments', body, headers: { 'Content-Type': 'application/json' } });
    check(r.status === 400 && /nested deeper than 8 levels/.test(r.json?.error || ''), `${what}: 400 naming the depth`, [r.status, r.json]);
  }
  {
    // eight levels are fine as far as depth goes (then refused for what they hold)
    const r = await request(srv.base, { method: 'POST', path: '/api/experiments',
      body: '{"scenario":"hover","params":{"a":' + '['.repeat(6) + '1' + ']'.repeat(6) + '}}', headers: { 'Content-Type': 'application/json' } });
    check(r.status === 400 && !/nested/.test(r.json?.error || '') && /parameter 'a' must be a number/.test(r.json?.error || ''),
      'eight levels: refused for the value, not the depth', [r.status, r.json]);
  }
  const cases = [
    ['malformed JSON', '{"scenario": "hover",', {}],
    ['not an object', '[1,2,3]', {}],
    ['empty body', '', {}],
    ['unknown scenario', { scenario: 'loop-the-loop' }],
    ['unknown board', { scenario: 'hover', board: 'warp-drive' }],
    ['unknown serial board', { scenario: 'hover', board: 'serial:/dev/ttyNOPE0', props_off: true }],
    ['serial without props_off', { scenario: 'hover', board: 'serial:/dev/ttyNOPE0' }],
    ['unknown parameter', { scenario: 'hover', params: { wobble: 1 } }],
    ['parameter out of range', { scenario: 'hover', params: { alt_m: 1e6 } }],
    ['negative duration', { scenario: 'hover', duration_s: -5 }],
    ['zero duration', { scenario: 'hover', duration_s: 0 }],
    ['huge duration', { scenario: 'hover', duration_s: 1e12 }],
    ['huge rate', { scenario: 'hover', rate_hz: 1e9 }],
    ['scenario as number', { scenario: 42 }],
    ['seed as string', { scenario: 'hover', seed: 'seven' }],
    ['seed negative', { scenario: 'hover', seed: -1 }],
    ['mode unknown', { scenario: 'hover', mode: 'warp' }],
    ['props_off as string', { scenario: 'hover', props_off: 'yes' }],
    ['params as array', { scenario: 'hover', params: [1, 2] }],
    ['param value as string', { scenario: 'hover', params: { alt_m: '2' } }],
    ['unknown field', { scenario: 'hover', colour: 'red' }],
    ['duplicate key', '{"scenario":"hover","scenario":"hover"}', {}],
    ['SQL in scenario', { scenario: "hover'; DROP TABLE experiments; --" }],
    ['SQL in board', { scenario: 'hover', board: "none' OR 1=1 --" }],
    ['SQL in airframe', { scenario: 'hover', airframe: "x525'); DELETE FROM experiments; --" }],
    ['airframe as a server path', { scenario: 'hover', airframe: '/etc/hostname' }],
    ['airframe as a relative .json', { scenario: 'hover', airframe: 'airframes/x525.json' }],
    ['more rows than a run may have', { scenario: 'paper-fig4', duration_s: 86400, rate_hz: 10000 }],
    ['a step-alt target below the ground', { scenario: 'step-alt', params: { step_m: -5 } }],
    ['a zero roll step', { scenario: 'step-roll', params: { step_deg: 0 } }],
    ['a run that ends before its (default) step time', { scenario: 'step-roll', duration_s: 0.5 }],
    ['a motor-step wider than the pins carry', { scenario: 'motor-step', params: { to_us: 2100 } }],
    ['deeply nested JSON', deep, {}],
    ['oversized body', big, {}],
  ];
  for (const [what, body] of cases) {
    const r = await request(srv.base, { method: 'POST', path: '/api/experiments', body,
      headers: typeof body === 'string' ? { 'Content-Type': 'application/json' } : {} });
    check(r.status >= 400 && r.status < 500 && r.json && typeof r.json.error === 'string', `${what}: ${r.status} ${r.json?.error ?? r.text.slice(0, 80)}`);
  }
  // A refused number is quoted as given, never as the bound it missed by a hair
  // (%g said 0.9999999 Hz as "1 Hz out of range (1 to 10000)").
  for (const [body, want] of [
    [{ scenario: 'hover', rate_hz: 0.9999999 }, 'rate 0.9999999 Hz out of range (1 to 10000)'],
    [{ scenario: 'hover', duration_s: 86400.00001 }, "'duration_s' must be at most 86400, not 86400.00001"],
    [{ scenario: 'hover', rate_hz: 10000.000001 }, "'rate_hz' must be at most 10000, not 10000.000001"],
    [{ scenario: 'step-alt', params: { alt_m: 100.0000001 } }, 'parameter alt_m=100.0000001 out of range (0.2 to 100 m)'],
  ]) {
    const r = await post('/api/experiments', body);
    check(r.status === 400 && r.json?.error === want, `the refused number is quoted exactly: ${want}`, [r.status, r.json?.error]);
  }
  // Parameter names are case-insensitive, as --set's: two spellings of one (a scenario
  // parameter, a flight gain) are a repeat, refused naming both, not one of them kept.
  for (const params of [{ step_deg: 5, STEP_DEG: 6 }, { ATC_RAT_RLL_P: 0.1, atc_rat_rll_p: 0.2 }]) {
    const [a, b] = Object.keys(params);
    const n0 = await total();
    const r = await post('/api/experiments', { scenario: 'step-roll', duration_s: 2, params });
    check(r.status === 400 && (r.json?.error || '').includes(`'${a}', then '${b}'`) && await total() === n0,
      `params ${a} and ${b}: 400 naming both, nothing stored`, [r.status, r.json]);
  }
  const leak = await post('/api/experiments', { scenario: 'hover', airframe: '/etc/hostname' });
  const host = fs.readFileSync('/etc/hostname', 'utf8').trim();
  check(leak.status === 400 && /built-in airframes/.test(leak.json?.error || '') && !(host && leak.json.error.includes(host)),
    'an airframe path is refused without reading the file', leak.json);
  // (not on the kernel's console, console=ttyS0 on many VMs: a run would write MAVLink
  // to it; tests/cli/test_cli_queue_device.sh checks the same on a pty)
  let consoles = [];
  try { consoles = fs.readFileSync('/sys/class/tty/console/active', 'utf8').trim().split(/\s+/); } catch { /* none */ }
  const serial = (await get('/api/boards')).json.boards.find(x => x.kind === 'serial' &&
    !consoles.includes(x.spec.replace(/@\d+$/, '').replace(/^serial:\/dev\//, '')));
  if (serial) {
    const r = await post('/api/experiments', { scenario: 'hover', board: serial.spec });
    check(r.status === 400 && /propellers/.test(r.json?.error || ''), `a real board (${serial.spec}) without props_off is refused`, r.json);
    check(serial.props_off_required === true, 'boards say a serial board needs the confirmation');
  } else {
    console.log('note: no serial port on this machine; the props_off rule is checked on a made-up one only');
  }
  const big413 = await request(srv.base, { method: 'POST', path: '/api/experiments', body: big, headers: { 'Content-Type': 'application/json' } });
  check(big413.status === 413, 'oversized body is 413', big413.status);

  const hdr = [
    ['POST as text/plain', { 'Content-Type': 'text/plain' }, 415],
    ['POST without content type', { 'Content-Type': '' }, 415],
    ['POST as a form', { 'Content-Type': 'application/x-www-form-urlencoded' }, 415],
    ['foreign Host', { 'Content-Type': 'application/json', Host: 'evil.example:80' }, 403],
    ['foreign Host, our port', { 'Content-Type': 'application/json', Host: `evil.example:${srv.port}` }, 403],
    ['foreign Origin', { 'Content-Type': 'application/json', Origin: 'http://evil.example' }, 403],
    ['null Origin', { 'Content-Type': 'application/json', Origin: 'null' }, 403],
    ['Origin on another port', { 'Content-Type': 'application/json', Origin: `http://127.0.0.1:${srv.port + 1}` }, 403],
  ];
  for (const [what, headers, want] of hdr) {
    const r = await request(srv.base, { method: 'POST', path: '/api/experiments', body: JSON.stringify(SHORT), headers });
    check(r.status === want && r.json?.error, `${what}: ${want}`, [r.status, r.json]);
  }
  const own = await request(srv.base, { method: 'POST', path: '/api/experiments', body: JSON.stringify({ ...SHORT, duration_s: 0.2 }),
    headers: { 'Content-Type': 'application/json; charset=utf-8', Origin: srv.base } });
  check(own.status === 201, 'own Origin and a charset are accepted', own.status);
  if (own.json?.id) await waitFinal(srv.base, own.json.id, 30000);
  // stop and DELETE obey the same rules: the finished run stays
  if (own.json?.id) {
    for (const [method, p] of [['POST', `/api/experiments/${own.json.id}/stop`], ['DELETE', `/api/experiments/${own.json.id}`]])
      for (const [what, headers, want] of hdr.filter(([w]) => /Host|Origin/.test(w))) {
        const r = await request(srv.base, { method, path: p, headers });
        check(r.status === want && r.json?.error, `${method} ${p.replace(/\d+/, 'ID')} with a ${what}: ${want}`, [r.status, r.json]);
      }
    // ... and need Content-Type: application/json too (a form or a bare request from
    // another page cannot stop or delete a run)
    for (const [method, p] of [['POST', `/api/experiments/${own.json.id}/stop`], ['DELETE', `/api/experiments/${own.json.id}`]])
      for (const [what, headers, want] of hdr.filter(([w]) => /text\/plain|without content type|form/.test(w))) {
        const r = await request(srv.base, { method, path: p, headers });
        check(r.status === want && /Content-Type: application\/json/.test(r.json?.error || ''),
          `${method} ${p.replace(/\d+/, 'ID')} ${what.replace('POST ', '')}: ${want}`, [r.status, r.json]);
      }
    check((await get(`/api/experiments/${own.json.id}`)).status === 200, 'the run refused deletion is still there');
  }
  // A query key given twice: 400 naming it (a handler would read one of them).
  for (const p of ['/api/experiments?scenario=hover&scenario=step-roll', '/api/experiments?limit=5&order=asc&limit=6',
    `/api/experiments/${anyId}/samples?fields=alt_m&max_points=10&fields=roll_rad`, '/api/health?x=1&x=1']) {
    const r = await get(p);
    const key = /[?&](\w+)=.*[?&]\1=/.exec(p)[1];
    check(r.status === 400 && r.json?.error.includes(`'${key}' is given more than once`), `GET ${p}: 400 naming '${key}'`, [r.status, r.json]);
  }
  // Two spellings of one filter are one key given twice: 400 naming both.
  for (const p of ['/api/experiments?min_rms_error=1&metric.rms_error.min=2', '/api/experiments?metric.rms_error.max=2&max_rms_error=1']) {
    const r = await get(p);
    const [a, b] = p.split('?')[1].split('&').map(x => x.split('=')[0]);
    check(r.status === 400 && r.json?.error.includes(`'${a}'`) && r.json.error.includes(`'${b}'`), `GET ${p}: 400 naming both spellings`, [r.status, r.json]);
  }
  // An empty piece (?a&&b, a trailing &) is no argument at all.
  for (const p of ['/api/experiments?scenario=hover&&status=done', '/api/experiments?limit=5&', '/api/health?&&']) {
    const r = await get(p);
    check(r.status === 200, `GET ${p}: 200, the empty piece ignored`, [r.status, r.json]);
  }
  const distinct = await get('/api/experiments?scenario=hover&status=done&limit=5');
  check(distinct.status === 200, 'distinct keys are fine', distinct.status);
  const foreignGet = await request(srv.base, { path: '/api/health', headers: { Host: 'rebind.example:80' } });
  check(foreignGet.status === 403, 'a GET with a foreign Host (DNS rebinding) is 403', foreignGet.status);

  for (const p of ['/api/experiments/999999', '/api/experiments/abc', '/api/experiments/0', '/api/experiments/-1',
    '/api/experiments/1%20OR%201=1', '/api/experiments/999999/samples', '/api/experiments/999999/samples.csv',
    '/api/experiments/12/nothing', '/api/nothing', '/api/experiments/..%2f..%2fetc']) {
    const r = await get(p);
    check(r.status === 404 && r.json?.error, `GET ${p} is 404`, r.status);
  }
  for (const [what, method, p, body] of [
    ['stop with a malformed body', 'POST', '/api/experiments/1/stop', '{garbage'],
    ['stop with a field', 'POST', '/api/experiments/1/stop', '{"force":true}'],
    ['DELETE with a body', 'DELETE', '/api/experiments/1', '{"x":1}'],
  ]) {
    const r = await request(srv.base, { method, path: p, body, headers: { 'Content-Type': 'application/json' } });
    check(r.status === 400 && /takes no fields/.test(r.json?.error || ''), `${what}: 400`, [r.status, r.json]);
  }
  // A body does not turn an unknown endpoint into a bad request: it is still not there.
  for (const [method, p] of [['POST', '/api/experiments/1/nothing'], ['PUT', '/api/experiments/1/nothing'],
    ['DELETE', '/api/experiments/1/samples/x']]) {
    const r = await request(srv.base, { method, path: p, body: '{"x":1}', headers: { 'Content-Type': 'application/json' } });
    check(r.status === 404 && /no such endpoint/.test(r.json?.error || ''), `${method} ${p} with a body: 404`, [r.status, r.json]);
  }
  // An empty field list names no field, as an empty item does not: 400, not every
  // field; a value with no name (?=1) is no filter or argument: 400, not ignored.
  for (const [p, re] of [
    [`/api/experiments/${anyId}/samples?max_points=2&fields=`, /the field list '' has an empty item/],
    [`/api/experiments/${anyId}/samples?max_points=2&fields=%20`, /has an empty item/],
    [`/api/experiments/${anyId}/samples?max_points=2&fields=,alt_m`, /empty item/],
    ['/api/experiments?=1', /a query argument has no name \('=1'\)/],
    ['/api/experiments?limit=1&=', /a query argument has no name \('='\)/],
    ['/api/health?=x', /a query argument has no name/],
  ]) {
    const r = await get(p);
    check(r.status === 400 && re.test(r.json?.error || ''), `GET ${p}: 400 naming it`, [r.status, r.json ?? r.text.slice(0, 120)]);
  }
  {
    const r = await get('/api/experiments?limit=1&&offset=0&');
    check(r.status === 200, 'empty pieces of a query (&&, a trailing &) are still ignored', [r.status, r.json]);
    const all = await get(`/api/experiments/${anyId}/samples?max_points=2`);
    check(all.status === 200 && all.json?.fields?.length > 5, 'samples without fields: every field', [all.status, all.json?.fields]);
  }
  // Bytes that are not UTF-8 (and a key cut inside a character): 4xx whose error names
  // what was wrong, with the bad bytes spelled \xNN (jansson takes no other text).
  for (const [what, p, want, re] of [
    ['fields=%ff', `/api/experiments/${anyId}/samples?fields=%ff`, 400, /unknown field '\\xFF'/],
    ['fields=alt_m,%c3%28', `/api/experiments/${anyId}/samples?fields=alt_m,%c3%28`, 400, /unknown field '\\xC3\('/],
    ['sort=%ff', '/api/experiments?sort=%ff', 400, /sort by '\\xFF'/],
    ['min_%ff=1', '/api/experiments?min_%ff=1', 400, /metric '\\xFF'/],
    ['status=%ff', '/api/experiments?status=%ff', 400, /status '\\xFF'/],
    ['limit=%ff', '/api/experiments?limit=%ff', 400, /limit .*'\\xFF'/],
    ['since=%ff', '/api/experiments?since=%ff', 400, /since: '\\xFF'/],
    ['/api/experiments/%ff', '/api/experiments/%ff', 404, /no experiment '\\xFF'/],
    ['/api/%ff', '/api/%ff', 404, /no such endpoint: \/api\/\\xFF/],
    ['a query of invalid UTF-8 %c0%af', '/api/experiments?scenario=%c0%af', 200, null],
  ]) {
    const r = await get(p);
    check(r.status === want && (re ? re.test(r.json?.error || '') : r.json && !r.json.error), `GET ${what}: ${want}${re ? ' naming it' : ''}`,
      [r.status, r.json ?? r.text.slice(0, 120)]);
  }
  {
    const out = await raw(`POST /api/experiments HTTP/1.1\r\nHost: ${new URL(srv.base).host}\r\nOrigin: http://\xff\r\n` +
      'Content-Type: application/json\r\nContent-Length: 2\r\nConnection: close\r\n\r\n{}', 'latin1');
    const status = Number((/^HTTP\/1\.\d (\d{3})/.exec(out) || [])[1] || 0);
    let json = null;
    try { json = JSON.parse(out.slice(out.indexOf('\r\n\r\n') + 4)); } catch { /* checked below */ }
    check(status === 403 && /Origin http:\/\/\\xFF/.test(json?.error || ''), 'an Origin that is not UTF-8: 403 naming it', [status, json, out.slice(0, 80)]);
  }
  {
    // an unknown field whose quoted name (64 bytes at most) is cut inside a character
    const r = await post('/api/experiments', { scenario: 'hover', ['k'.repeat(63) + 'é']: 1 });
    check(r.status === 400 && /unknown field 'k{63}\\xC3'/.test(r.json?.error || ''), 'a field name cut inside a character in the message: 400 naming it',
      [r.status, r.json]);
  }
  const stopUnknown = await post('/api/experiments/999999/stop', {});
  check(stopUnknown.status === 404, 'stop of an unknown id is 404');
  const delUnknown = await del('/api/experiments/999999');
  check(delUnknown.status === 404, 'DELETE of an unknown id is 404');
  const put = await request(srv.base, { method: 'PUT', path: '/api/experiments', body: {}, headers: {} });
  check(put.status === 405, 'PUT is 405', put.status);
  const postHealth = await post('/api/health', {});
  check(postHealth.status === 405, 'POST /api/health is 405');
  const after = await total();
  check(after === before + 1, 'nothing stored for a rejected request (only the one accepted run)', { before, after });
}

// Started first (its board boots for a while) and awaited before the steps that run
// long rows-as-fast-as-possible runs on none: those can starve another run's status
// updates of the store's write lock (reported to the store's owner).
let virtualPost = null;
// Its set-up stages as they come, from the live stream and from GET meanwhile.
let virtualLive = null, virtualStages = null;
async function virtualStart() {
  virtualPost = await post('/api/experiments', { scenario: 'hover', board: 'virtual', duration_s: 2 });
  check(virtualPost.status === 201, 'POST a run on the virtual board', virtualPost.json);
  virtualLive = listenLive(srv.base, virtualPost.json.id, 120000);
  virtualStages = (async () => {
    const seen = [];
    for (let i = 0; i < 1200; i++) {
      const e = (await get(`/api/experiments/${virtualPost.json.id}`)).json;
      seen.push({ status: e.status, stage: e.stage, progress: e.progress, has: 'stage' in e });
      if (!['queued', 'running'].includes(e.status)) break;
      await sleep(100);
    }
    return seen;
  })();
}

// Raw bytes that are not proper HTTP: the server answers 4xx or closes, and lives on.
function raw(bytes, encoding = 'utf8') {
  return new Promise(resolve => {
    const u = new URL(srv.base);
    const sock = net.connect({ host: u.hostname, port: Number(u.port) });
    let out = '';
    sock.on('data', d => { out += d; });
    sock.on('error', () => resolve(out));
    sock.on('close', () => resolve(out));
    sock.setTimeout(3000, () => sock.destroy());
    sock.write(bytes, encoding, () => sock.end());
  });
}

async function rawRequests() {
  const cases = [
    ['garbage request line', 'GARBAGE\r\n\r\n'],
    ['no Host on HTTP/1.1', 'GET /api/health HTTP/1.1\r\n\r\n'],
    ['huge header', `GET /api/health HTTP/1.1\r\nHost: x\r\nX-Big: ${'a'.repeat(100000)}\r\n\r\n`],
    ['bad Content-Length', 'POST /api/experiments HTTP/1.1\r\nHost: x\r\nContent-Length: -5\r\n\r\n'],
    ['a Content-Length beyond 64 bits', 'POST /api/experiments HTTP/1.1\r\nHost: x\r\nContent-Length: 99999999999999999999\r\n\r\n'],
    ['body shorter than its length', 'POST /api/experiments HTTP/1.1\r\nHost: x\r\nContent-Length: 100\r\n\r\n{"a":'],
  ];
  for (const [what, bytes] of cases) {
    const out = await raw(bytes);
    const status = Number((/^HTTP\/1\.\d (\d{3})/.exec(out) || [])[1] || 0);
    check(status === 0 || (status >= 400 && status < 500), `${what}: answered ${status || 'by closing'}`);
  }
  // Refused by the server itself, as JSON with the security headers: MHD lets a
  // request this long through (its connection memory is larger), the handler refuses it.
  const parse = out => {
    const head = out.split('\r\n\r\n')[0];
    const body = out.slice(head.length + 4);
    let json = null;
    try { json = JSON.parse(body.includes('{') ? body.slice(body.indexOf('{'), body.lastIndexOf('}') + 1) : body); } catch { /* not JSON */ }
    return { status: Number((/^HTTP\/1\.\d (\d{3})/.exec(head) || [])[1] || 0), head, json };
  };
  for (const [what, bytes, want] of [
    ['a 100 KB query string', `GET /api/experiments?scenario=${'x'.repeat(100000)} HTTP/1.1\r\nHost: ${new URL(srv.base).host}\r\nConnection: close\r\n\r\n`, 414],
    ['100 KB of headers', `GET /api/health HTTP/1.1\r\nHost: ${new URL(srv.base).host}\r\nX-Big: ${'a'.repeat(100000)}\r\nConnection: close\r\n\r\n`, 431],
  ]) {
    const r = parse(await raw(bytes));
    check(r.status === want && r.json?.error && /application\/json/i.test(r.head) && /Content-Security-Policy/i.test(r.head) &&
      /X-Content-Type-Options: nosniff/i.test(r.head), `${what}: ${want} as JSON with CSP and nosniff`, [r.status, r.json, r.head.slice(0, 200)]);
  }
  const sane = await get(`/api/experiments?limit=5&offset=${'0'.repeat(5600)}`);
  check(sane.status === 200 && sane.json.offset === 0, 'a long but sane query string (5.6 KB) is answered', [sane.status, sane.json?.error]);
  const many = await get(`/api/experiments?${Array.from({ length: 300 }, (_, i) => `k${i}=1`).join('&')}`);
  check(many.status === 400 && /more than 256 arguments/.test(many.json?.error || ''), 'a query of 300 arguments: 400', [many.status, many.json]);
  const h = await get('/api/health');
  check(h.status === 200, 'the server lives on after raw garbage');
  // A second server on the same port must not start and share it (SO_REUSEPORT would
  // split the requests between two stores).
  const dir2 = fs.mkdtempSync(path.join(path.dirname(srv.dir), 'hilbench-web-second-'));
  const second = spawnSync(BIN, ['serve', '--listen', `127.0.0.1:${srv.port}`, '--db', path.join(dir2, 'db')],
    { encoding: 'utf8', timeout: 10000 });
  check(second.status === 1 && /cannot listen .*the port is in use/.test(second.stderr), 'a second serve on a port in use exits 1 saying so',
    { status: second.status, stderr: second.stderr.slice(-200) });
  check(second.stderr.trim().split('\n').length === 1, 'and says it on one line (not libmicrohttpd\'s as well)', second.stderr);
  check(fs.readdirSync(dir2).length === 0, 'and leaves no new store behind', fs.readdirSync(dir2));
  for (const [what, args, re] of [
    ['a --listen with no address', ['--listen', `:${srv.port}`], /--listen wants/],
    ['the same --board twice', ['--board', 'virtual', '--board', 'virtual'], /given twice/],
    // (on the port in use: a server that took the --web would fail to listen, exit 1)
    ['a --web that does not exist', ['--listen', `127.0.0.1:${srv.port}`, '--web', path.join(dir2, 'nonexistent')],
      /--web .*nonexistent: not a directory holding the page/],
    ['a --web without the page', ['--listen', `127.0.0.1:${srv.port}`, '--web', dir2], /no .*index\.html/],
  ]) {
    const r = spawnSync(BIN, ['serve', ...args, '--db', path.join(dir2, 'db')], { encoding: 'utf8', timeout: 10000 });
    check(r.status === 2 && re.test(r.stderr), `serve refuses ${what} (exit 2)`, { status: r.status, stderr: r.stderr.slice(-200) });
  }
  fs.rmSync(dir2, { recursive: true, force: true });
  check(srv.log().includes(`hilbench serve: the page from ${path.join(ROOT, 'web')}`), 'at startup the server says which page directory it serves',
    srv.log().slice(0, 400));
}

// Every listed gain at its listed min, max and default is taken (the numbers are the
// floats' shortest decimals, 0.1 for 0.1f, which a check on doubles refused), just
// outside either bound refused naming it; a count gain says so and takes whole numbers.
async function gainBounds() {
  const gains = (await get('/api/gains')).json?.gains || [];
  check(gains.length >= 30 && gains.every(x => typeof x.integer === 'boolean'), 'every gain says whether it is a whole number',
    gains.filter(x => typeof x.integer !== 'boolean').map(x => x.key));
  const frames = gains.find(x => x.key === 'ARM_MIN_FRAMES');
  check(frames?.integer === true && frames.max_on_board === 14 && frames.max === 16, 'ARM_MIN_FRAMES: integer, 16 on none, 14 on a board', frames);
  const half = Math.ceil(gains.length / 2); // a request takes at most 32 parameters
  for (const which of ['min', 'max', 'default']) {
    for (const part of [gains.slice(0, half), gains.slice(half)]) {
      const params = Object.fromEntries(part.map(x => [x.key, x[which]]));
      const r = await post('/api/experiments', { scenario: 'hover', board: 'none', duration_s: 0.2, params });
      const e = r.json?.id ? await waitFinal(srv.base, r.json.id, 30000) : {};
      check(r.status === 201 && e.status === 'done', `${part[0].key}..${part.at(-1).key} all at their listed ${which}: taken, and the run reaches done`,
        { post: r.json, status: e.status, reason: e.reason });
    }
  }
  const refusedOne = [];
  for (const g of gains) {
    const d = Math.max((g.max - g.min) * 1e-3, 1e-6);
    for (const v of [g.min - d, g.max + d]) {
      const r = await post('/api/experiments', { scenario: 'hover', board: 'none', duration_s: 0.2, params: { [g.key]: v } });
      if (r.status !== 400 || !(r.json?.error || '').includes(g.key)) refusedOne.push([g.key, v, r.status, r.json]);
    }
  }
  check(refusedOne.length === 0, 'each gain just outside either bound is refused naming it', refusedOne.slice(0, 4));
  const frac = await post('/api/experiments', { scenario: 'hover', board: 'none', duration_s: 0.2, params: { ARM_MIN_FRAMES: 2.5 } });
  check(frac.status === 400 && /ARM_MIN_FRAMES.*whole number/.test(frac.json?.error || ''), 'ARM_MIN_FRAMES 2.5 is refused: a whole number', frac.json);
  // On a board the arm command goes behind a burst of max_on_board frames: that many
  // arm (a lockstep run reaches done); more would never arm and are refused up front.
  const onBoard = await post('/api/experiments', { scenario: 'hover', board: 'virtual', duration_s: 0.5, rate_hz: 100,
    mode: 'lockstep', params: { ARM_MIN_FRAMES: frames?.max_on_board } });
  const e = onBoard.json?.id ? await waitFinal(srv.base, onBoard.json.id, 120000) : {};
  check(onBoard.status === 201 && e.status === 'done', 'ARM_MIN_FRAMES at its board max arms the virtual board', { post: onBoard.json, status: e.status, reason: e.reason });
  for (const n of [15, 16]) {
    const r = await post('/api/experiments', { scenario: 'hover', board: 'virtual', duration_s: 0.5, rate_hz: 100, mode: 'lockstep', params: { ARM_MIN_FRAMES: n } });
    check(r.status === 400 && /ARM_MIN_FRAMES=\d+ is too many for a board/.test(r.json?.error || ''), `ARM_MIN_FRAMES ${n} on virtual is refused up front`, r.json);
  }
}

async function virtualRun() {
  const e = await waitFinal(srv.base, virtualPost.json.id, 120000);
  check(e.status === 'done' && e.samples > 0, 'the virtual board run reaches done', { status: e.status, reason: e.reason, samples: e.samples });
  // The set-up's stages reach the API: GET says what the board is doing while it runs
  // with no row yet, and null once the steps run; the stream's status events say it too,
  // before the first samples, and clear it afterwards.
  const seen = await virtualStages;
  const stages = [...new Set(seen.filter(x => x.status === 'running' && typeof x.stage === 'string').map(x => x.stage))];
  check(stages.some(x => /heartbeat|gains|priming|calibrating|arming|starting the virtual board/.test(x)),
    'GET /api/experiments/ID shows the board\'s set-up stage while it sets up', { stages, n: seen.length });
  check(seen.some(x => x.status === 'running' && x.stage === null && x.progress > 0) && !('stage' in e),
    'and stage null once the steps run (no stage on the finished run)', seen.slice(-3));
  await virtualLive.done;
  const evs = virtualLive.events;
  const firstRows = evs.findIndex(x => x.ev === 'samples');
  const before = evs.slice(0, firstRows < 0 ? evs.length : firstRows).filter(x => x.ev === 'status' && typeof x.data.stage === 'string' && x.data.stage);
  check(firstRows > 0 && before.length >= 2 && before.every(x => x.data.status === 'running'),
    'the live stream\'s status events carry the set-up stages before the first samples', before.map(x => x.data.stage));
  const after = evs.slice(firstRows).filter(x => x.ev === 'status');
  check(after.length >= 1 && after.every(x => x.data.stage === null), 'and stage null after them', after.map(x => x.data));
  const last = evs.filter(x => x.ev === 'status').at(-1);
  check(last?.data.status === 'done' && last.data.place === null, 'the status event of the finished run: place null', last?.data);
  check(e.metrics && e.metrics.frames_received > 0, 'with link metrics', e.metrics);
  // Stopped while its board sets up: aborted (someone stopped it), not failed.
  const s = await post('/api/experiments', { scenario: 'hover', board: 'virtual', duration_s: 5 });
  for (let i = 0; i < 100 && (await get(`/api/experiments/${s.json.id}`)).json.place !== 0; i++) await sleep(50);
  await sleep(500);
  const stop = await post(`/api/experiments/${s.json.id}/stop`, {});
  const se = await waitFinal(srv.base, s.json.id, 30000);
  check(stop.status === 202 && se.status === 'aborted' && se.reason === 'stopped' && !se.started_at,
    'a run stopped during its board set-up ends aborted, "stopped"', { stop: stop.status, status: se.status, reason: se.reason, started_at: se.started_at });
}


// The server's threads and CPU time so far (Linux /proc).
function procStat(pid) {
  const tasks = fs.readdirSync(`/proc/${pid}/task`).length;
  const f = fs.readFileSync(`/proc/${pid}/stat`, 'utf8').split(') ')[1].split(' ');
  return { tasks, cpuTicks: Number(f[11]) + Number(f[12]) };  // utime + stime
}

// GET a download and read it: {status, bytes, ms}; abortAfter: destroy after that
// many bytes; pause: keep the connection open without reading until resolve() is called.
function download(p, { method = 'GET', abortAfter = 0, pause = false } = {}) {
  const u = new URL(srv.base);
  let req, res0;
  const done = new Promise(resolve => {
    const t0 = Date.now();
    let bytes = 0, status = 0;
    req = http.request({ host: u.hostname, port: u.port, path: p, method }, res => {
      status = res.statusCode;
      res0 = res;
      if (pause) { res.pause(); resolve({ status, bytes, ms: Date.now() - t0, headers: res.headers }); return; }
      res.on('data', d => {
        bytes += d.length;
        if (abortAfter && bytes >= abortAfter) { req.destroy(); resolve({ status, bytes, ms: Date.now() - t0, aborted: true }); }
      });
      res.on('end', () => resolve({ status, bytes, ms: Date.now() - t0, headers: res.headers }));
      res.on('error', () => resolve({ status, bytes, ms: Date.now() - t0, aborted: true }));
    });
    req.on('error', () => resolve({ status, bytes, ms: Date.now() - t0, aborted: true }));
    req.end();
  });
  return { done, close: () => { req.destroy(); if (res0) res0.destroy(); } };
}

async function healthLatency(n) {
  let worst = 0;
  for (let i = 0; i < n; i++) {
    const t0 = Date.now();
    const h = await get('/api/health');
    worst = Math.max(worst, h.status === 200 ? Date.now() - t0 : 99999);
    await sleep(100);
  }
  return worst;
}

// A run of 600,000 rows: the samples endpoint's bounds, the server staying
// responsive while large answers and downloads are served, and downloads that stop
// when their client is gone.
async function heavyRequests() {
  const r = await post('/api/experiments', { scenario: 'paper-fig4', board: 'none', duration_s: 60, rate_hz: 10000 });
  const big = await waitFinal(srv.base, r.json.id, 60000);
  check(big.status === 'done' && big.samples === 600000, 'a 600,000-row run to work with', { status: big?.status, samples: big?.samples });
  const id = r.json.id;
  const S = q => get(`/api/experiments/${id}/samples?${q}`);
  const every = await S('max_points=0');
  check(every.status === 400 && /100000 rows/.test(every.json?.error || '') && /samples\.csv/.test(every.json.error),
    'every row (max_points=0) of a 600,000-row run: 400 pointing to samples.csv', [every.status, every.json]);
  const tooMany = await S('max_points=100001&fields=alt_m');
  check(tooMany.status === 400 && /100000/.test(tooMany.json?.error || ''), 'max_points above 100,000: 400', [tooMany.status, tooMany.json]);
  const tooWide = await S('max_points=100000');
  check(tooWide.status === 400 && /2000000 values/.test(tooWide.json?.error || '') && /max_points=\d+/.test(tooWide.json.error),
    '100,000 points of every field (over 2,000,000 values): 400 saying what fits', [tooWide.status, tooWide.json]);
  const narrow = await S('max_points=100000&fields=alt_m');
  check(narrow.status === 200 && narrow.json.points <= 100000 && narrow.json.points > 90000 && narrow.json.downsampled === true,
    '100,000 points of one field: 200', [narrow.status, narrow.json?.points]);
  const small = await get(`/api/experiments/${id}/samples?max_points=0&fields=alt_m`);
  check(small.status === 400, 'every row is refused whatever the fields', small.status);

  // Two large samples answers and two whole downloads at once: /api/health stays prompt.
  const pid = srv.proc.pid;
  const heavy = [S('max_points=40000'), S('max_points=40000&fields=alt_m,roll_rad,pitch_rad,yaw_rad,pwm1_us,pwm2_us,pwm3_us,pwm4_us,rpm1,rpm2,rpm3,rpm4,x_m,y_m,z_m,vx_ms,vy_ms,vz_ms,p_rads,q_rads,r_rads,acc_x_ms2,acc_y_ms2,acc_z_ms2,gyro_x_rads,gyro_y_rads,gyro_z_rads,mag_x_ga,mag_y_ga,mag_z_ga,baro_hpa,baro_alt_m,sp_roll_rad,sp_pitch_rad,sp_yaw_rad,sp_alt_m,est_roll_rad,est_pitch_rad,est_yaw_rad,est_alt_m')];
  const dl = [download(`/api/experiments/${id}/samples.csv`), download(`/api/experiments/${id}/export.json`)];
  await sleep(200);
  const worst = await healthLatency(8);
  const hs = await Promise.all(heavy);
  const ds = await Promise.all(dl.map(d => d.done));
  check(hs.every(h => h.status === 200 && h.json.points > 30000), 'the two large samples answers arrive', hs.map(h => [h.status, h.json?.points]));
  check(ds.every(d => d.status === 200 && d.bytes > 50e6), 'the two whole downloads arrive', ds.map(d => [d.status, d.bytes]));
  check(worst < 1000, '/api/health answers within 1 s while they are served', worst + ' ms');
  const csvDone = await download(`/api/experiments/${id}/samples.csv`, { abortAfter: 1 }).done;
  check(csvDone.status === 200, 'a download after them starts', csvDone);

  // At most four downloads at once: a fifth is 503 with Retry-After.
  await sleep(300);
  const base0 = procStat(pid);
  const held = [];
  for (let i = 0; i < 4; i++) { const d = download(`/api/experiments/${id}/samples.csv`, { pause: true }); held.push(d); await d.done; }
  const fifth = await get(`/api/experiments/${id}/samples.csv`);
  check(fifth.status === 503 && fifth.json?.error && fifth.headers['retry-after'], 'a fifth download at once: 503 JSON with Retry-After',
    [fifth.status, fifth.json, fifth.headers['retry-after']]);
  for (const d of held) d.close();

  // HEAD runs no export; aborted downloads stop: the threads go and the CPU rests.
  const threadsBack = async () => {
    for (let i = 0; i < 40; i++) { if (procStat(pid).tasks <= base0.tasks) return true; await sleep(100); }
    return false;
  };
  check(await threadsBack(), 'the held downloads\' threads end once their clients are gone', [procStat(pid).tasks, base0.tasks]);
  for (let i = 0; i < 5; i++) {
    const h = await download(`/api/experiments/${id}/samples.csv`, { method: 'HEAD' }).done;
    if (i === 0) check(h.status === 200 && !h.aborted && /text\/csv/.test(h.headers?.['content-type']) && /attachment/.test(h.headers['content-disposition']),
      'HEAD samples.csv: 200 with the download\'s headers', h);
  }
  const afterHead = procStat(pid);
  check(afterHead.tasks <= base0.tasks, 'HEAD started no export thread', [afterHead.tasks, base0.tasks]);
  for (let i = 0; i < 5; i++) await download(`/api/experiments/${id}/samples.csv`, { abortAfter: 1 }).done;
  for (let i = 0; i < 5; i++) await download(`/api/experiments/${id}/export.json`, { abortAfter: 100000 }).done;
  check(await threadsBack(), 'ten aborted downloads: their threads end within 4 s', [procStat(pid).tasks, base0.tasks]);
  const c0 = procStat(pid).cpuTicks;
  await sleep(1000);
  const c1 = procStat(pid).cpuTicks;
  check(c1 - c0 < 20, 'and the server is idle after them (CPU ticks in 1 s)', c1 - c0);
  const del1 = await del(`/api/experiments/${id}`);
  check(del1.status === 200, 'the big run deleted', del1.status);
}

async function statusFilter() {
  const one = await get('/api/experiments?status=aborted,done');
  const many = await get(`/api/experiments?status=${'aborted,'.repeat(8)}done`);
  check(one.status === 200 && one.json.total >= 1 && many.status === 200 && many.json.total === one.json.total,
    'a status filter naming a status many times counts each once (nothing after the 8th dropped)', [one.json?.total, many.status, many.json?.total]);
  const all = await get('/api/experiments?status=queued,running,done,aborted,failed,interrupted,done,done,aborted');
  const every = await get('/api/experiments');
  check(all.status === 200 && all.json.total === every.json.total, 'all six statuses, some twice, list every run', [all.json?.total, every.json?.total]);
  const empty = await get('/api/experiments?status=,');
  check(empty.status === 400 && /status needs/.test(empty.json?.error || ''), 'a status filter of commas only: 400', [empty.status, empty.json]);
}

async function queueLimit() {
  const a = await post('/api/experiments', LONG);
  for (let i = 0; i < 100; i++) {
    if ((await get(`/api/experiments/${a.json.id}`)).json.place === 0) break;
    await sleep(50);
  }
  const waiting = [];
  for (let i = 0; i < 20; i++) waiting.push(await post('/api/experiments', SHORT));
  check(waiting.every((w, i) => w.status === 201 && w.json.place === i + 1), '20 runs wait behind a running one',
    waiting.map(w => w.json?.place));
  const before = await total();
  const full = await post('/api/experiments', SHORT);
  check(full.status === 429 && /queue of board none is full/.test(full.json?.error || '') && full.headers['retry-after'],
    'the 21st waiting run: 429, the board\'s queue is full', [full.status, full.json]);
  check(await total() === before, 'nothing stored for the refused run');
  const virt = await post('/api/experiments', { ...SHORT, board: 'virtual', duration_s: 0.5 });
  check(virt.status === 201, 'another board\'s line is not full', virt.status);
  for (const w of waiting) await post(`/api/experiments/${w.json.id}/stop`, {});
  const again = await post('/api/experiments', SHORT);
  check(again.status === 201 && again.json.place === 1, 'once they are cancelled a run may wait again', again.json);
  await post(`/api/experiments/${again.json.id}/stop`, {});
  await post(`/api/experiments/${a.json.id}/stop`, {});
  await waitFinal(srv.base, a.json.id, 20000);
  await waitFinal(srv.base, virt.json.id, 120000);
}

// A board that needs the propellers-off confirmation, served by the test peer over
// tcp: (build/tests/hil_peer), on a server of its own.
async function propsOff() {
  const peerBin = path.join(ROOT, 'build/tests/hil_peer');
  if (!check(fs.existsSync(peerBin), 'build/tests/hil_peer exists (make build/tests/hil_peer)')) return;
  const peer = spawn(peerBin, [], { stdio: ['ignore', 'pipe', 'ignore'] });
  const port = await new Promise(resolve => {
    let out = '';
    peer.stdout.on('data', d => { out += d; if (/\n/.test(out)) resolve(Number(out.trim().split('\n')[0])); });
    setTimeout(() => resolve(0), 5000);
  });
  const board = `tcp:127.0.0.1:${port}`;
  let t = null;
  try {
    t = await startServer({ dir: srv.dir, args: ['--board', board] });
    const tp = body => request(t.base, { method: 'POST', path: '/api/experiments', body });
    const b = (await request(t.base, { path: '/api/boards' })).json.boards.find(x => x.spec === board);
    check(b && b.kind === 'tcp' && b.props_off_required === true, `${board} is listed, needing the confirmation`, b);
    const n0 = (await request(t.base, { path: '/api/experiments?limit=1' })).json.total;
    const run = { scenario: 'hover', board, duration_s: 1, mode: 'lockstep' };
    const without = await tp(run);
    check(without.status === 400 && /propellers/.test(without.json?.error || ''), 'a tcp: board without props_off: 400', [without.status, without.json]);
    const falseOne = await tp({ ...run, props_off: false });
    check(falseOne.status === 400, 'props_off: false: 400', falseOne.status);
    const n1 = (await request(t.base, { path: '/api/experiments?limit=1' })).json.total;
    check(n1 === n0, 'nothing stored for them', [n0, n1]);
    const ok = await tp({ ...run, props_off: true });
    check(ok.status === 201, 'with props_off: true: 201', [ok.status, ok.json]);
    const e = await waitFinal(t.base, ok.json.id, 60000);
    check(e.status === 'done' && e.samples > 0, 'the run on the peer reaches done', { status: e.status, reason: e.reason, samples: e.samples });
    check(e.props_off === true && e.board === board, 'GET /api/experiments/ID shows props_off: true', { props_off: e.props_off, board: e.board });
    const listed = (await request(t.base, { path: `/api/experiments?board=${encodeURIComponent(board)}` })).json.experiments[0];
    check(listed?.props_off === true, 'and so does the list', listed?.props_off);
  } finally {
    if (t) await t.stop();
    peer.kill('SIGKILL');
  }
}

async function tokenRules() {
  // 127.0.0.2 is loopback too, but any address but the default needs a token: that
  // exercises the rule for a bench listening on a LAN without leaving this machine.
  const port = freePort();
  const noToken = spawnSync(BIN, ['serve', '--listen', `127.0.0.2:${port}`, '--db', path.join(srv.dir, 't.db')],
    { cwd: ROOT, encoding: 'utf8', timeout: 10000 });
  check(noToken.status === 2 && /token-file/.test(noToken.stderr), 'another address without --token-file is refused', noToken.stderr);
  const tokenFile = path.join(srv.dir, 'token');
  const token = 'k7Qd9f2LxP0aZs8WmR4tYv6B';
  fs.writeFileSync(tokenFile, token + '\n', { mode: 0o644 });
  fs.chmodSync(tokenFile, 0o644);
  const loose = spawnSync(BIN, ['serve', '--listen', `127.0.0.2:${port}`, '--token-file', tokenFile, '--db', path.join(srv.dir, 't.db')],
    { encoding: 'utf8', timeout: 10000 });
  check(loose.status !== 0 && /chmod 600/.test(loose.stderr), 'a token file others can read is refused', loose.stderr);
  fs.chmodSync(tokenFile, 0o600);
  const t = await startServer({ host: '127.0.0.2', dir: srv.dir, args: ['--token-file', tokenFile] });
  const tpost = (headers) => request(t.base, { method: 'POST', path: '/api/experiments', body: JSON.stringify(SHORT),
    headers: { 'Content-Type': 'application/json', ...headers } });
  const n0 = (await request(t.base, { path: '/api/experiments?limit=1' })).json.total;
  const none = await tpost({});
  check(none.status === 401 && none.headers['www-authenticate'] === 'Bearer', 'no token: 401', none.status);
  const wrong = await tpost({ Authorization: `Bearer ${token.slice(0, -1)}X` });
  check(wrong.status === 401, 'wrong token: 401', wrong.status);
  const basic = await tpost({ Authorization: `Basic ${token}` });
  check(basic.status === 401, 'wrong scheme: 401', basic.status);
  const n1 = (await request(t.base, { path: '/api/experiments?limit=1' })).json.total;
  check(n1 === n0, 'refused requests stored nothing');
  const ok = await tpost({ Authorization: `Bearer ${token}` });
  check(ok.status === 201, 'right token: 201', ok.status);
  const g = await request(t.base, { path: '/api/health' });
  check(g.status === 200, 'reading needs no token');
  const delNoTok = await request(t.base, { method: 'DELETE', path: `/api/experiments/${ok.json.id}`, headers: { 'Content-Type': 'application/json' } });
  check(delNoTok.status === 401, 'DELETE without token: 401', delNoTok.status);
  await waitFinal(t.base, ok.json.id, 30000);
  const stopNoTok = await request(t.base, { method: 'POST', path: `/api/experiments/${ok.json.id}/stop`, headers: { 'Content-Type': 'application/json' } });
  check(stopNoTok.status === 401, 'stop without token: 401', stopNoTok.status);
  const r = await t.stop();
  check(r.code === 0, 'token server shuts down cleanly', r);

  // A token file's line with a space or a tab before the token (an editor's indent):
  // the token is what lies between, and a client sending it is let in.
  fs.writeFileSync(tokenFile, ` \t${token} \n`, { mode: 0o600 });
  const ts = await startServer({ host: '127.0.0.2', dir: srv.dir, args: ['--token-file', tokenFile] });
  const delTok = await request(ts.base, { method: 'DELETE', path: '/api/experiments/999999',
    headers: { 'Content-Type': 'application/json', Authorization: `Bearer ${token}` } });
  check(delTok.status === 404, 'a token file indented with blanks: the bare token is let in (404, not 401)', delTok.status);
  await ts.stop();
  // A NUL byte inside the token is said as that, not as "too short".
  fs.writeFileSync(tokenFile, Buffer.from(`k7Qd\0${token}\n`), { mode: 0o600 });
  const nul = spawnSync(BIN, ['serve', '--listen', `127.0.0.2:${port}`, '--token-file', tokenFile, '--db', path.join(srv.dir, 't.db')],
    { encoding: 'utf8', timeout: 10000 });
  check(nul.status === 2 && /contains a NUL byte/.test(nul.stderr), 'a token with a NUL byte is refused as that', nul.stderr);
  // A token longer than the file's line is refused, not cut (a client sending it whole
  // would never get in).
  fs.writeFileSync(tokenFile, 'A'.repeat(600) + '\n', { mode: 0o600 });
  const long = spawnSync(BIN, ['serve', '--listen', `127.0.0.2:${port}`, '--token-file', tokenFile, '--db', path.join(srv.dir, 't.db')],
    { encoding: 'utf8', timeout: 10000 });
  check(long.status === 2 && /is longer than 510 characters/.test(long.stderr), 'a 600-character token is refused as too long', [long.status, long.stderr]);
  fs.writeFileSync(tokenFile, token + '\n', { mode: 0o600 });

  // The same rule on IPv6 loopback ([::1]), with its own Host spelling.
  let v6 = null;
  try { v6 = await startServer({ host: '::1', dir: srv.dir, args: ['--token-file', tokenFile] }); } catch (err) {
    console.log(`note: no IPv6 loopback here (${err.message.split('\n')[0]}); [::1] not checked`);
  }
  if (v6) {
    const h6 = await request(v6.base, { path: '/api/health' });
    check(h6.status === 200, 'listening on [::1]: GET with Host [::1]:PORT', h6.status);
    const p6 = await request(v6.base, { method: 'POST', path: '/api/experiments', body: JSON.stringify(SHORT),
      headers: { 'Content-Type': 'application/json' } });
    check(p6.status === 401, '[::1] without the token: 401', p6.status);
    const lh = await request(v6.base, { path: '/api/health', headers: { Host: `localhost:${v6.port}` } });
    check(lh.status === 200, 'Host localhost:PORT names a loopback server', lh.status);
    await v6.stop();
  }
}

// A bench shared by a DNS name: listening on 0.0.0.0 (the test still talks to
// 127.0.0.1 only) with --host NAME, requests naming it in Host and Origin are served
// (any case); other names are refused; address literals name it too. `--listen 0:PORT`
// is the same wildcard.
async function hostNames() {
  const tokenFile = path.join(srv.dir, 'token-names');
  const token = 'Zq8Lm3Nv5Bx7Cw9Dt1Fy2Gh';
  fs.writeFileSync(tokenFile, token + '\n', { mode: 0o600 });
  const name = 'bench.lab.example.edu';
  const bad = spawnSync(BIN, ['serve', '--listen', `127.0.0.1:${freePort()}`, '--host', 'http://bench:80', '--db', path.join(srv.dir, 'h.db')],
    { cwd: ROOT, encoding: 'utf8', timeout: 10000 });
  check(bad.status === 2 && /--host wants a name/.test(bad.stderr), 'serve refuses a --host that is not a name (exit 2)', bad.stderr);
  const t = await startServer({ host: '0.0.0.0', reach: '127.0.0.1', dir: srv.dir,
    args: ['--token-file', tokenFile, '--host', name, '--host', 'bench'] });
  try {
    const at = host => request(t.base, { path: '/api/health', headers: { Host: host } });
    for (const host of [`${name}:${t.port}`, `BENCH.Lab.Example.EDU:${t.port}`, `bench:${t.port}`, `127.0.0.1:${t.port}`, `localhost:${t.port}`]) {
      const r = await at(host);
      check(r.status === 200, `listening on 0.0.0.0 with --host: Host ${host} is served`, [r.status, r.json]);
    }
    for (const host of [`other.example.edu:${t.port}`, `${name}.evil.example:${t.port}`, `${name}:${t.port + 1}`, `x${name}:${t.port}`]) {
      const r = await at(host);
      check(r.status === 403, `listening on 0.0.0.0 with --host: Host ${host} is refused`, [r.status, r.json]);
    }
    const n0 = (await request(t.base, { path: '/api/experiments?limit=1' })).json.total;
    const mk = (headers) => request(t.base, { method: 'POST', path: '/api/experiments', body: JSON.stringify({ ...SHORT, duration_s: 0.2 }),
      headers: { 'Content-Type': 'application/json', Authorization: `Bearer ${token}`, Host: `${name}:${t.port}`, ...headers } });
    const ok = await mk({ Origin: `http://${name}:${t.port}` });
    check(ok.status === 201, 'a POST named by --host in Host and Origin, with the token: 201', [ok.status, ok.json]);
    const foreign = await mk({ Origin: 'http://other.example.edu' });
    const noTok = await mk({ Origin: `http://${name}:${t.port}`, Authorization: '' });
    check(foreign.status === 403 && noTok.status === 401, 'a foreign Origin is still 403, no token still 401', [foreign.status, noTok.status]);
    if (ok.json?.id) await waitFinal(t.base, ok.json.id, 30000);
    const n1 = (await request(t.base, { path: '/api/experiments?limit=1' })).json.total;
    check(n1 === n0 + 1, 'only the accepted run is stored', { n0, n1 });
  } finally {
    await t.stop();
  }
  // --listen 0:PORT is 0.0.0.0 too: loopback and address literals name it; a DNS name
  // only when given with --host.
  const z = await startServer({ host: '127.0.0.1', listen: '0', dir: srv.dir, args: ['--token-file', tokenFile] });
  try {
    const lo = await request(z.base, { path: '/api/health' });
    const lit = await request(z.base, { path: '/api/health', headers: { Host: `10.1.2.3:${z.port}` } });
    const nm = await request(z.base, { path: '/api/health', headers: { Host: `${name}:${z.port}` } });
    check(lo.status === 200 && lit.status === 200 && nm.status === 403, '--listen 0:PORT: Host 127.0.0.1 and address literals served, a name without --host 403',
      [lo.status, lit.status, nm.status]);
    check(/http:\/\/0:\d+\//.test(z.log()) || /http:\/\/0\.0\.0\.0/.test(z.log()), 'and it says where it listens', z.log().slice(0, 300));
  } finally {
    await z.stop();
  }
}

// The virtual board is listed (and taken) by a plain `hilbench serve` whenever it is
// built, and not when its pieces are missing.
async function virtualListed() {
  const dir = fs.mkdtempSync(path.join(path.dirname(srv.dir), 'hilbench-web-plain-'));
  try {
    const plain = await startServer({ dir });
    const specs = (await request(plain.base, { path: '/api/boards' })).json.boards.map(b => b.spec);
    const v = (await request(plain.base, { path: '/api/boards' })).json.boards.find(b => b.spec === 'virtual');
    check(specs.includes('virtual') && v.kind === 'virtual' && v.props_off_required === false,
      'plain hilbench serve (no --board) lists the virtual board when it is built', specs);
    await plain.stop();
    const missing = await startServer({ dir, env: { HILBENCH_VBOARD: path.join(dir, 'no-vboard') } });
    const specs2 = (await request(missing.base, { path: '/api/boards' })).json.boards.map(b => b.spec);
    const r = await request(missing.base, { method: 'POST', path: '/api/experiments', body: { scenario: 'hover', board: 'virtual', duration_s: 1 } });
    check(!specs2.includes('virtual') && r.status === 400 && /unknown board 'virtual'/.test(r.json?.error || ''),
      'without the vboard built it is not listed, and a run on it is refused', { specs2, status: r.status, error: r.json?.error });
    await missing.stop();
  } finally {
    fs.rmSync(dir, { recursive: true, force: true });
  }
}

// Protocol details: OPTIONS (no preflight is answered: 405 with Allow, no CORS),
// Allow on every 405, a repeated Host / Origin / Content-Type / Authorization refused,
// reals in their shortest form (as the samples answer has them), the unknown id named
// as given.
async function protocolDetails() {
  const u = new URL(srv.base);
  for (const [p, allow] of [['/api/experiments', 'GET, HEAD, POST'], ['/api/health', 'GET, HEAD'], ['/api/experiments/1', 'GET, HEAD, DELETE'],
    ['/api/experiments/1/stop', 'POST'], ['/api/experiments/1/samples', 'GET, HEAD'], ['/index.html', 'GET, HEAD']]) {
    for (const headers of [{}, { Origin: 'http://evil.example', 'Access-Control-Request-Method': 'POST' }]) {
      const r = await request(srv.base, { method: 'OPTIONS', path: p, headers });
      check(r.status === 405 && r.headers.allow === allow && r.json?.error && !Object.keys(r.headers).some(k => k.startsWith('access-control-')),
        `OPTIONS ${p}${headers.Origin ? ' (a preflight from another site)' : ''}: 405, Allow: ${allow}, no CORS`, [r.status, r.headers.allow, r.json]);
    }
  }
  const put = await request(srv.base, { method: 'PUT', path: '/api/experiments', body: {} });
  const delStop = await request(srv.base, { method: 'DELETE', path: '/api/experiments/1/stop', headers: { 'Content-Type': 'application/json' } });
  check(put.status === 405 && put.headers.allow === 'GET, HEAD, POST' && delStop.status === 405 && delStop.headers.allow === 'POST',
    'PUT /api/experiments and DELETE .../stop: 405 with Allow', [put.status, put.headers.allow, delStop.status, delStop.headers.allow]);

  const before = await total();
  const body = JSON.stringify({ ...SHORT, duration_s: 0.2 });
  const head = `POST /api/experiments HTTP/1.1\r\nConnection: close\r\nContent-Length: ${body.length}\r\n`;
  for (const [what, extra] of [
    ['two Host headers', `Host: ${u.host}\r\nHost: evil.example:${u.port}\r\nContent-Type: application/json\r\n`],
    ['two Host headers, both ours', `Host: ${u.host}\r\nhost: ${u.host}\r\nContent-Type: application/json\r\n`],
    ['two Origin headers', `Host: ${u.host}\r\nOrigin: ${srv.base}\r\nOrigin: http://evil.example\r\nContent-Type: application/json\r\n`],
    ['two Content-Type headers', `Host: ${u.host}\r\nContent-Type: application/json\r\nContent-Type: text/plain\r\n`],
  ]) {
    const out = await raw(`${head}${extra}\r\n${body}`);
    const status = Number((/^HTTP\/1\.\d (\d{3})/.exec(out) || [])[1] || 0);
    const name = /two ([\w-]+) headers/.exec(what)[1];
    let json = null;
    try { json = JSON.parse(out.slice(out.indexOf('\r\n\r\n') + 4)); } catch { /* checked below */ }
    check(status === 400 && new RegExp(`the ${name} header is given 2 times`).test(json?.error || ''), `${what}: 400 naming it`, [status, json, out.slice(0, 60)]);
  }
  const twoHostGet = await raw(`GET /api/health HTTP/1.1\r\nHost: ${u.host}\r\nHost: ${u.host}\r\nConnection: close\r\n\r\n`);
  check(/^HTTP\/1\.1 400/.test(twoHostGet), 'a GET with two Host headers: 400', twoHostGet.slice(0, 40));
  check(await total() === before, 'nothing stored for the repeated headers');

  // Reals: shortest round trip, on the fresh answer and the cached one alike.
  const r = await post('/api/experiments', { scenario: 'paper-fig4', board: 'none', duration_s: 0.1 });
  const fin = await waitFinal(srv.base, r.json.id, 30000);
  const a = await get(`/api/experiments/${r.json.id}`), b = await get(`/api/experiments/${r.json.id}`);
  check(fin.status === 'done' && /"duration_s":0\.1[,}]/.test(a.text) && a.text === b.text,
    'GET /api/experiments/ID: "duration_s":0.1 (shortest form), the same text when cached', a.text.match(/"duration_s":[^,}]*/)?.[0]);
  // every real as JavaScript's shortest round trip spells its digits (strings left out)
  const digits = x => x.replace(/^-/, '').replace(/e.*$/i, '').replace('.', '').replace(/^0+/, '').replace(/0+$/, '');
  const reals = a.text.replace(/"(?:[^"\\]|\\.)*"/g, '""').match(/-?\d+\.\d+(e[-+]?\d+)?/gi) || [];
  const noisy = reals.filter(x => digits(x) !== digits(String(Number(x))));
  check(reals.length >= 3 && noisy.length === 0, `every real in the answer in its shortest form (${reals.length} reals)`, noisy);
  for (const [method, p, what] of [['POST', '/api/experiments/abc/stop', 'abc'], ['GET', '/api/experiments/abc/samples', 'abc'],
    ['DELETE', '/api/experiments/x1', 'x1']]) {
    const x = await request(srv.base, { method, path: p, headers: { 'Content-Type': 'application/json' } });
    check(x.status === 404 && x.json?.error === `no experiment '${what}'`, `${method} ${p}: 404 "no experiment '${what}'"`, [x.status, x.json]);
  }
  // A finished run's stream (read from the store): its status event says place null.
  const { events, done } = listenLive(srv.base, r.json.id, 10000);
  await done;
  const st = events.find(x => x.ev === 'status');
  check(st && st.data.status === 'done' && st.data.place === null && st.data.stage === null, 'the stream of a finished run: status with place null', st?.data);
}

// SIGHUP (the terminal the server ran in went away) stops it as SIGTERM does: the
// running run is stopped with its rows kept and ends aborted, saying why.
async function hangup() {
  const dir = fs.mkdtempSync(path.join(path.dirname(srv.dir), 'hilbench-web-hup-'));
  const t = await startServer({ dir });
  try {
    const r = await request(t.base, { method: 'POST', path: '/api/experiments', body: LONG });
    let e = null;
    for (let i = 0; i < 100 && !(e?.samples > 0); i++) { e = (await request(t.base, { path: `/api/experiments/${r.json.id}` })).json; await sleep(50); }
    const t0 = Date.now();
    const end = await t.stop('SIGHUP');
    check(end.code === 0 && Date.now() - t0 < 10000 && /shutting down/.test(t.log()), 'SIGHUP: the server stops cleanly (exit 0, promptly)',
      { end, ms: Date.now() - t0, log: t.log().slice(-300) });
    const again = await startServer({ dir });
    const after = (await request(again.base, { path: `/api/experiments/${r.json.id}` })).json;
    await again.stop();
    check(after.status === 'aborted' && after.samples > 0 && /server shut down/.test(after.reason || ''),
      'its running run ended aborted with its rows, saying the server shut down', { status: after.status, samples: after.samples, reason: after.reason });
    // Started under nohup (SIGHUP ignored, to outlive its terminal): a SIGHUP is ignored.
    const n = await startServer({ dir, wrap: ['nohup'] });
    n.proc.kill('SIGHUP');
    await sleep(1000);
    const alive = n.proc.exitCode === null && n.proc.signalCode === null;
    const h = alive ? await request(n.base, { path: '/api/health' }).catch(e => ({ status: String(e) })) : {};
    const nend = await n.stop('SIGTERM');
    check(alive && h.status === 200 && nend.code === 0, 'under nohup a SIGHUP leaves the server answering (SIGTERM still stops it)',
      { alive, health: h.status, nend, log: n.log().slice(-300) });
  } finally {
    await t.stop('SIGKILL');
    fs.rmSync(dir, { recursive: true, force: true });
  }
}

async function shutdown() {
  // A run on the virtual board, one on none, and one waiting behind it; then SIGTERM.
  // (The run on none starts once the virtual one is under way: a none run writes rows
  // as fast as it can, and a board starting meanwhile can find the store locked.)
  // Also downloads of a 100,000-row run held unread, so that their writer threads are
  // mid-export when the store closes (they must be awaited first: under ASan, see
  // mk/sanitize.mk, a writer left in a closed store is a use after free).
  const big = await post('/api/experiments', { scenario: 'paper-fig4', board: 'none', duration_s: 10, rate_hz: 10000 });
  const bigDone = await waitFinal(srv.base, big.json.id, 60000);
  check(bigDone?.status === 'done' && bigDone.samples === 100000, 'a 100,000-row run to download at shutdown', bigDone);
  const v = await post('/api/experiments', { scenario: 'hover', board: 'virtual', duration_s: 600 });
  let vRunning = false;
  for (let i = 0; i < 600 && !vRunning; i++) {
    const e = (await get(`/api/experiments/${v.json.id}`)).json;
    vRunning = e.started_at && e.samples > 0;
    if (!vRunning) await sleep(100);
  }
  const a = await post('/api/experiments', LONG);
  const b = await post('/api/experiments', SHORT);
  await sleep(300);
  check(vRunning, 'the virtual board run is going before the shutdown', { post: v.json, now: (await get(`/api/experiments/${v.json.id}`)).json.status, boards: (await get('/api/boards')).json, log: srv.log().slice(-600) });
  const live = listenLive(srv.base, v.json.id, 15000);
  const held = [download(`/api/experiments/${big.json.id}/samples.csv`, { pause: true }),
    download(`/api/experiments/${big.json.id}/export.json`, { pause: true })];
  const heldStarted = await Promise.all(held.map(d => d.done));
  await sleep(300);
  const t0 = Date.now();
  const r = await srv.stop('SIGTERM');
  check(heldStarted.every(d => d.status === 200), 'two downloads held unread at the shutdown', heldStarted.map(d => d.status));
  for (const d of held) d.close();
  const liveEnded = await live.done;
  const end = live.events.find(e => e.ev === 'end');
  check(liveEnded && end && /server shut down/.test(end.data.reason),
    'a live stream open at shutdown ends with an end event that says so', { liveEnded, end, kinds: live.events.map(e => e.ev) });
  check(r.code === 0, 'SIGTERM: the server exits 0', r);
  check(Date.now() - t0 < 10000, 'and promptly', Date.now() - t0);
  check(/shutting down/.test(srv.log()) && /stopped/.test(srv.log()), 'it says so on stderr', srv.log().slice(-800));
  const again = await startServer({ dir: srv.dir });
  const ev = (await request(again.base, { path: `/api/experiments/${v.json.id}` })).json;
  const ea = (await request(again.base, { path: `/api/experiments/${a.json.id}` })).json;
  const eb = (await request(again.base, { path: `/api/experiments/${b.json.id}` })).json;
  check(ev.status === 'aborted' && ev.samples > 0 && /server shut down/.test(ev.reason || ''),
    'the virtual run was stopped with its rows kept, and says the server shut down', { status: ev.status, samples: ev.samples, reason: ev.reason });
  check(ea.status === 'aborted' && ea.samples > 0 && /server shut down/.test(ea.reason || ''),
    'the run on none was stopped with its rows kept, and says why', { status: ea.status, samples: ea.samples, reason: ea.reason });
  check(eb.status === 'aborted' && /server stopped/.test(eb.reason || ''), 'the queued run was aborted: the server stopped before it started', { status: eb.status, reason: eb.reason });
  const eBig = (await request(again.base, { path: `/api/experiments/${big.json.id}` })).json;
  check(eBig.status === 'done' && eBig.samples === 100000, 'the run downloaded at the shutdown is intact', { status: eBig.status, samples: eBig.samples });
  await again.stop();
}

// A run whose board is still being set up (heartbeat, priming, arming: its row still
// says queued) is shown running by the list, so the status filter must agree with it:
// ?status=running finds it, ?status=queued does not, and the totals count it so.
async function setupStatusFilter() {
  const p = await post('/api/experiments', { scenario: 'hover', board: 'virtual', duration_s: 12 });
  const id = p.json?.id;
  let stage = null;
  for (let i = 0; i < 100 && !stage; i++) {
    const e = (await get(`/api/experiments/${id}`)).json;
    stage = e?.status === 'running' && typeof e.stage === 'string' ? e.stage : null;
    if (!stage) await sleep(20);
  }
  const q = (await get('/api/experiments?status=queued&board=virtual')).json;
  const r = (await get('/api/experiments?status=running&board=virtual')).json;
  const both = (await get('/api/experiments?status=queued,running&board=virtual')).json;
  const still = (await get(`/api/experiments/${id}`)).json;
  const inQ = q.experiments.filter(e => e.id === id), inR = r.experiments.filter(e => e.id === id);
  check(stage && typeof still.stage === 'string' && inR.length === 1 && inR[0].status === 'running' && inR[0].place === 0 && inQ.length === 0,
    'during a board\'s set-up: ?status=running lists the run (running, place 0), ?status=queued does not',
    { stage, still: still.stage, queued: q.experiments.map(e => [e.id, e.status, e.place]), running: r.experiments.map(e => [e.id, e.status, e.place]) });
  check(q.experiments.every(e => e.status === 'queued') && r.experiments.every(e => e.status === 'running') &&
    q.total === q.experiments.length && r.total === r.experiments.length && both.total === q.total + r.total,
  'and every listed status matches its filter, the totals too', { q: q.total, r: r.total, both: both.total });
  // sorted by status, the filter still holds (no stored status leaks through)
  const done = (await get('/api/experiments?status=done&board=virtual')).json;
  check(!done.experiments.some(e => e.id === id), 'a filter for another status leaves it out');
  await post(`/api/experiments/${id}/stop`, {});
  await waitFinal(srv.base, id, 30000);
}

// Any API path may end in one '/', never two.
async function trailingSlash(doneId) {
  const h = await get('/api/health/');
  check(h.status === 200 && h.json?.ok === true, 'GET /api/health/ is /api/health', [h.status, h.json]);
  const l = await get('/api/experiments/?limit=1');
  check(l.status === 200 && Array.isArray(l.json?.experiments) && l.json.limit === 1, 'GET /api/experiments/ is the list', [l.status, l.json]);
  const s = await get(`/api/experiments/${doneId}/samples/?max_points=10`);
  check(s.status === 200 && s.json?.columns?.t_s?.length > 0, 'GET …/ID/samples/ is the samples', [s.status, s.json?.error]);
  const e = await get(`/api/experiments/${doneId}/`);
  check(e.status === 200 && e.json?.id === doneId, 'GET …/ID/ is the run', e.status);
  const st = await post(`/api/experiments/${doneId}/stop/`, {});
  check(st.status === 409 && /not running/.test(st.json?.error || ''), 'POST …/ID/stop/ is the stop (409 for a finished run)', [st.status, st.json]);
  const b = await get('/api/boards/'), sc = await get('/api/scenarios/');
  check(b.status === 200 && sc.status === 200, '/api/boards/ and /api/scenarios/ too', [b.status, sc.status]);
  for (const p of ['/api/health//', `/api/experiments/${doneId}//`, `/api/experiments/${doneId}/samples//`, '/api/experiments//']) {
    const r = await get(p);
    check(r.status === 404, `${p}: two '/' is 404`, [r.status, r.json]);
  }
}

// max_points=0 on a running run counts the rows it will have (duration_s x rate_hz):
// 400 s at 250 Hz is 100,000 rows, within the limit; one more row is not.
async function everyRowRunning() {
  const at = await post('/api/experiments', { ...LONG, duration_s: 400 });
  const over = await post('/api/experiments', { ...LONG, board: 'none', duration_s: 400.004 });
  for (let i = 0; i < 100 && (await get(`/api/experiments/${at.json.id}`)).json.status !== 'running'; i++) await sleep(20);
  const a = await get(`/api/experiments/${at.json.id}/samples?max_points=0&fields=alt_m`);
  check(a.status === 200 && Array.isArray(a.json?.columns?.alt_m),
    'max_points=0 on a running run of exactly 100,000 planned rows: 200', [a.status, a.json?.error]);
  const o = await get(`/api/experiments/${over.json.id}/samples?max_points=0&fields=alt_m`);
  check(o.status === 400 && /will have 100001 rows/.test(o.json?.error || ''),
    'and on one planned at 100,001: 400 "will have 100001 rows"', [o.status, o.json]);
  await post(`/api/experiments/${over.json.id}/stop`, {});
  await post(`/api/experiments/${at.json.id}/stop`, {});
  await waitFinal(srv.base, at.json.id, 20000);
  await waitFinal(srv.base, over.json.id, 20000);
}

// One rule for a field list: an empty item is refused wherever it is, saying so.
async function fieldLists(doneId) {
  for (const f of ['alt_m,', ',alt_m', 'alt_m,,roll_rad', ',', ' ', '']) {
    const r = await get(`/api/experiments/${doneId}/samples?fields=${encodeURIComponent(f)}`);
    check(r.status === 400 && /empty item/.test(r.json?.error || ''), `fields='${f}': 400 naming the empty item`, [r.status, r.json]);
  }
  const ok = await get(`/api/experiments/${doneId}/samples?fields=alt_m,roll_rad&max_points=10`);
  check(ok.status === 200 && ok.json.fields.join() === 't_s,alt_m,roll_rad', 'fields=alt_m,roll_rad: 200', [ok.status, ok.json?.fields]);
  const sp = await get(`/api/experiments/${doneId}/samples?fields=${encodeURIComponent('alt_m, roll_rad')}&max_points=10`);
  check(sp.status === 200 && sp.json.fields.join() === 't_s,alt_m,roll_rad', 'a space after a comma is allowed', [sp.status, sp.json?.error]);
  const unk = await get(`/api/experiments/${doneId}/samples?fields=alt_m,nope`);
  check(unk.status === 400 && /unknown field 'nope'/.test(unk.json?.error || ''), 'an unknown field is named', [unk.status, unk.json]);
}

// Starts `hilbench run --board none` (real time) on the server's store, as another
// process; resolves once the list shows it running (id null if it never does).
async function spawnOtherRun(durationS, rateHz) {
  const before = (await get('/api/experiments?limit=1&sort=id&order=desc')).json.experiments[0]?.id || 0;
  const child = spawn(BIN, ['run', '--board', 'none', '--scenario', 'hover', '--duration', String(durationS),
    '--realtime', '--rate', String(rateHz), '--db', path.join(srv.dir, 'hilbench.db')],
  { cwd: ROOT, stdio: ['ignore', 'pipe', 'pipe'] });
  const run = { child, out: '', id: null };
  child.stdout.on('data', d => { run.out += d; });
  child.stderr.on('data', d => { run.out += d; });
  run.exited = new Promise(r => child.on('exit', (code, sig) => r({ code, sig })));
  for (let i = 0; i < 100 && !run.id; i++) {
    const e = (await get('/api/experiments?limit=1&sort=id&order=desc')).json.experiments[0];
    if (e && e.id > before && e.status === 'running') run.id = e.id;
    else await sleep(50);
  }
  return run;
}

async function stopOtherRun(run) {
  run.child.kill('SIGTERM');
  const t = setTimeout(() => run.child.kill('SIGKILL'), 10000);
  await run.exited;
  clearTimeout(t);
}

// A run another process writes into the server's store (hilbench run --db SAME): its
// live view gets its rows from the store, once a second, as samples events.
async function liveOtherProcess() {
  const run = await spawnOtherRun(30, 100);
  const { id } = run;
  try {
    check(id !== null, 'a run by another process shows in the list, running', run.out);
    if (!id) return;
    const live = listenLive(srv.base, id, 4500);
    await live.done;
    const samples = live.events.filter(x => x.ev === 'samples');
    const t = samples.flatMap(x => x.data.columns.t_s);
    check(samples.length >= 2 && t.length >= 100 && t.every((v, i) => i === 0 || v > t[i - 1]) &&
      samples.every(x => x.data.columns.alt_m?.length === x.data.columns.t_s.length && x.data.fields.includes('pwm1_us')),
    'its live stream sends the stored rows as samples events (t_s rising, every live field)',
    { events: live.events.map(x => x.ev), rows: t.length });
    check(samples.every(x => x.data.columns.t_s.length <= 200), 'at most 200 rows an event', samples.map(x => x.data.columns.t_s.length));
  } finally {
    await stopOtherRun(run);
  }
  await liveOtherProcessEnd();
  await liveOtherProcessKilled();
  await deleteOtherProcessRun();
}

// DELETE and stop of a run another process is flying name that process (neither can
// work from here), and a DELETE right after that process died marks the run and deletes
// it, instead of "stop it first" (a stop that cannot work either).
async function deleteOtherProcessRun() {
  const run = await spawnOtherRun(30, 100);
  const { id } = run;
  try {
    check(id !== null, 'a run by another process to delete shows running', run.out);
    if (!id) return;
    const d = await del(`/api/experiments/${id}`);
    check(d.status === 409 && /another process/.test(d.json?.error || ''),
      'DELETE of a run another process flies: 409 naming the other process', [d.status, d.json]);
    const s = await post(`/api/experiments/${id}/stop`, {});
    check(s.status === 409 && /another process.*stop it there/.test(s.json?.error || ''),
      'stop of a run another process flies: 409, stop it there', [s.status, s.json]);
    run.child.kill('SIGKILL');
    await run.exited;
    const s2 = await post(`/api/experiments/${id}/stop`, {});
    check(s2.status === 409 && /not running \(status interrupted\)/.test(s2.json?.error || ''),
      'stop right after that process was killed: it is marked interrupted first, and said so', [s2.status, s2.json]);
    const d2 = await del(`/api/experiments/${id}`);
    check(d2.status === 200 && d2.json?.deleted === id,
      'DELETE after that: the run (marked) is deleted (200)', [d2.status, d2.json]);
    const g = await get(`/api/experiments/${id}`);
    check(g.status === 404, 'and it is gone (404)', g.status);
  } finally {
    if (run.child.exitCode === null && run.child.signalCode === null) await stopOtherRun(run);
  }
}

// A run of another process killed with SIGKILL: the server marks it interrupted as soon
// as anyone looks (its live view's polling, GET), not only at the next open, and the
// live stream ends with that status.
async function liveOtherProcessKilled() {
  const run = await spawnOtherRun(30, 100);
  const { id } = run;
  try {
    check(id !== null, 'a run by another process to kill shows running', run.out);
    if (!id) return;
    const live = listenLive(srv.base, id, 15000);
    await sleep(1500);
    run.child.kill('SIGKILL');
    await run.exited;
    const ended = await live.done;
    const end = live.events.find(x => x.ev === 'end');
    const g = await get(`/api/experiments/${id}`);
    check(ended && end?.data.status === 'interrupted' && g.json?.status === 'interrupted' &&
      /owner process \d+ is gone/.test(g.json?.reason || ''),
    'a run of another process killed (SIGKILL): its live stream ends interrupted, and GET says so', { end: end?.data, get: g.json?.status, reason: g.json?.reason });
  } finally {
    if (run.child.exitCode === null && run.child.signalCode === null) await stopOtherRun(run);
  }
}

// A run of another process that ends normally: the stream's last samples event reaches
// the run's last stored t_s (the rows of its last second come before `end`).
async function liveOtherProcessEnd() {
  const run = await spawnOtherRun(3, 250);
  const { id } = run;
  try {
    check(id !== null, 'a second run by another process shows running', run.out);
    if (!id) return;
    const live = listenLive(srv.base, id, 15000);
    const ended = await live.done;
    const end = live.events.find(x => x.ev === 'end');
    const t = live.events.filter(x => x.ev === 'samples').flatMap(x => x.data.columns.t_s);
    const full = await get(`/api/experiments/${id}/samples?fields=t_s&max_points=0`);
    const all = full.json?.columns?.t_s || [];
    const lastT = all[all.length - 1], step = all.length > 1 ? all[all.length - 1] - all[all.length - 2] : NaN;
    check(ended && end?.data.status === 'done' && all.length > 600 && t.length > 0 &&
      t[t.length - 1] >= lastT - step - 1e-9,
    "a run of another process that ends: its last samples event reaches the run's last t_s (within one step)",
    { end: end?.data, sent: t[t.length - 1], last: lastT, step, rows: all.length });
  } finally {
    await stopOtherRun(run);
  }
}

// `serve --listen localhost:PORT`: the name is the problem, not the token.
async function listenByName() {
  const r = spawnSync(BIN, ['serve', '--listen', `localhost:${freePort()}`, '--db', path.join(srv.dir, 'n.db')],
    { cwd: ROOT, encoding: 'utf8', timeout: 10000 });
  check(r.status === 2 && /give a numeric address \(127\.0\.0\.1; \[::1\], 0\.0\.0\.0 .*need --token-file\)/.test(r.stderr) && !/token-file/.test(r.stderr.split(';')[0]) &&
    !fs.existsSync(path.join(srv.dir, 'n.db')), 'serve --listen localhost:PORT: "give a numeric address" first, nothing stored', r.stderr);
  const t = spawnSync(BIN, ['serve', '--listen', `bench.example:${freePort()}`, '--token-file', path.join(srv.dir, 'absent'),
    '--db', path.join(srv.dir, 'n.db')], { cwd: ROOT, encoding: 'utf8', timeout: 10000 });
  check(t.status === 2 && /give a numeric address/.test(t.stderr), 'a name with --token-file: the same', t.stderr);
  // An IPv4 address in brackets is not an IPv6 literal: refused, with or without a token.
  for (const extra of [[], ['--token-file', path.join(srv.dir, 'absent')]]) {
    const b = spawnSync(BIN, ['serve', '--listen', `[127.0.0.1]:${freePort()}`, ...extra, '--db', path.join(srv.dir, 'n.db')],
      { cwd: ROOT, encoding: 'utf8', timeout: 10000 });
    check(b.status === 2 && /brackets are for an IPv6 address/.test(b.stderr) && /127\.0\.0\.1:PORT/.test(b.stderr) &&
      !fs.existsSync(path.join(srv.dir, 'n.db')), `serve --listen [127.0.0.1]:PORT ${extra.length ? 'with' : 'without'} a token file: refused, exit 2`, b);
  }
  // The hint's [::1] is true: without --token-file it is refused for the token, not the address.
  const v6 = spawnSync(BIN, ['serve', '--listen', `[::1]:${freePort()}`, '--db', path.join(srv.dir, 'n.db')],
    { cwd: ROOT, encoding: 'utf8', timeout: 10000 });
  check(v6.status === 2 && /needs --token-file/.test(v6.stderr) && !/numeric address|brackets/.test(v6.stderr),
    'serve --listen [::1]:PORT without a token file: refused for the token, as the hint says', v6.stderr);
}

// Query arguments: a key given twice in another case is given twice; the samples
// endpoint names an argument it does not take, as the list does.
async function queryArgs(doneId) {
  const base = `/api/experiments/${doneId}/samples`;
  for (const q of ['max_points=3&MAX_POINTS=10', 'fields=alt_m&FIELDS=roll_rad', 'Max_Points=3&max_points=6']) {
    const r = await get(`${base}?${q}`);
    check(r.status === 400 && /given more than once/.test(r.json?.error || ''), `samples?${q}: 400, given twice`, r.json);
  }
  const l = await get('/api/experiments?limit=1&LIMIT=2');
  check(l.status === 400 && /given more than once/.test(l.json?.error || ''), 'list ?limit=1&LIMIT=2: 400', l.json);
  for (const [q, name] of [['max_point=3', 'max_point'], ['MAX_POINTS=10', 'MAX_POINTS'], ['fields=alt_m&limit=5', 'limit']]) {
    const r = await get(`${base}?${q}`);
    check(r.status === 400 && r.json?.error?.includes(`unknown query argument '${name}'`) && /fields, max_points/.test(r.json.error),
      `samples?${q}: 400 naming '${name}' and the arguments it takes`, r.json);
  }
  const ok = await get(`${base}?fields=alt_m&max_points=10&&`);
  check(ok.status === 200 && ok.json.columns.alt_m.length <= 10, 'samples?fields=alt_m&max_points=10&&: 200', ok.status);
  // endpoints without arguments name one given rather than ignore it
  for (const p of ['/api/health?verbose=1', '/api/boards?refresh=1', `/api/experiments/${doneId}/export.json?fields=alt_m`,
    `/api/experiments/${doneId}?fields=alt_m`, `/api/experiments/${doneId}/samples.csv?max_points=5`]) {
    const r = await get(p);
    const name = p.split('?')[1].split('=')[0];
    check(r.status === 400 && r.json?.error?.includes(`unknown query argument '${name}'`) && /takes none/.test(r.json.error),
      `GET ${p}: 400 naming '${name}', takes none`, r.json);
  }
  const d = await del(`/api/experiments/${doneId}?force=1`);
  const still = await get(`/api/experiments/${doneId}`);
  check(d.status === 400 && /unknown query argument 'force'/.test(d.json?.error || '') && still.status === 200,
    'DELETE with ?force=1: 400, the run is still there', [d.status, d.json, still.status]);
  // the live stream spells the end as GET does: a done run's reason is null, not ""
  const live = await get(`/api/experiments/${doneId}/live`);
  const endLine = (live.text.split('\n\n').find(b => b.startsWith('event: end')) || '').split('\ndata: ')[1];
  const one = await get(`/api/experiments/${doneId}`);
  check(endLine && JSON.parse(endLine).reason === null && one.json.reason === null,
    "live end of a done run: reason null, as GET's", [endLine, one.json.reason]);
  const miss = await get('/api/nothing?x=1');
  check(miss.status === 404, 'an unknown endpoint with an argument is still a 404', miss.status);
}

// Small protocol points: a 404 under /vendor/ names the path asked; a Host header with
// spaces after it (optional whitespace, RFC 9110) is this server's.
async function smallPoints() {
  const v = await get('/vendor/nothing.js');
  check(v.status === 404 && /\/vendor\/nothing\.js/.test(v.json?.error || ''), 'a 404 under /vendor/ names /vendor/FILE', v.json);
  for (const p of ['/.git/config', '/vendor/', '/apix', '/a/../../etc/passwd.js']) {
    const r = await get(p);
    check(r.status === 404 && (r.json?.error || '').startsWith('no such file: /'), `a static 404 (${p}) names the path`, r.json);
  }
  const tr = await request(srv.base, { method: 'TRACE', path: '/api/health' });
  check(tr.status === 405 && /GET, HEAD/.test(tr.headers?.allow || ''), 'TRACE: 405 with Allow, not 415', [tr.status, tr.headers?.allow]);
  const w = await get('/nothing.js');
  check(w.status === 404 && /no such file: \/nothing\.js/.test(w.json?.error || ''), 'and one under / names /FILE', w.json);
  const u = new URL(srv.base);
  const out = await raw(`GET /api/health HTTP/1.1\r\nHost: ${u.host}  \t\r\nConnection: close\r\n\r\n`);
  check(/^HTTP\/1\.1 200/.test(out), 'a Host header with trailing spaces and a tab: 200', out.slice(0, 200));
  const bad = await raw(`GET /api/health HTTP/1.1\r\nHost: ${u.hostname} :${u.port}\r\nConnection: close\r\n\r\n`);
  check(/^HTTP\/1\.1 403/.test(bad), 'a space inside the Host: 403', bad.slice(0, 200));
}

async function main() {
  try {
    srv = await startServer({ args: ['--board', 'virtual'] });
  } catch (err) {
    console.log(`FAIL server start: ${err.message}`);
    return summary();
  }
  const steps = [virtualStart, catalogue, staticFiles, fullRunOnNone, virtualRun, gainBounds, listing, queueing, queueLimit, statusFilter,
    liveStream, liveProgress, badEventText, connectionLimit, deleteRace, badInputs, protocolDetails, rawRequests, heavyRequests, propsOff, tokenRules,
    hostNames, virtualListed, hangup, setupStatusFilter, trailingSlash, everyRowRunning, fieldLists, liveOtherProcess, listenByName, queryArgs, smallPoints];
  let doneId = null, stoppedId = null;
  const idleClosed = idleProbe();
  // API_STEPS=a,b runs only those steps (while working on one); the default is all.
  const only = process.env.API_STEPS ? process.env.API_STEPS.split(',') : null;
  try {
    for (const step of steps.filter(x => !only || only.includes(x.name))) {
      console.log(`# ${step.name}`);
      const v = await step(doneId);
      if (step === fullRunOnNone) doneId = v;
      if (step === queueing) stoppedId = v;
    }
    if (!only) {
      const ms = idleClosed();
      check(ms !== null && ms >= 12000 && ms <= 30000, 'an idle connection is closed by the server after about 15 s', ms);
      console.log('# deleting');
      await deleting(stoppedId);
      console.log('# shutdown');
      await shutdown();
    }
  } catch (err) {
    check(false, 'no exception', err.stack);
    console.log(srv.log().slice(-2000));
  } finally {
    await srv.stop('SIGKILL');
    fs.rmSync(srv.dir, { recursive: true, force: true });
  }
  return summary();
}

process.exitCode = await main();
