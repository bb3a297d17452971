// shutdown_lock_test.mjs — `hilbench serve` stopped (SIGTERM) while another process,
// a `sqlite3` shell in BEGIN IMMEDIATE, holds the store's write lock, with one run
// going and three queued on board none. Each write of the store waits out its busy
// timeout (5 s) while the lock is held; the shutdown must wait for it once, not once
// (or three times) per queued run, which took about 15 s a run.
//   1. The lock is held until the server has exited: it exits well under the 45 s
//      three queued runs used to take, names on stderr each run whose end it could not
//      store, and once the lock is let go the next open leaves none of them queued or
//      running (they are marked interrupted, their process gone).
//   2. The lock is let go 2 s after the SIGTERM: the running run ends aborted with its
//      rows and "stopped: the server shut down", the queued ones aborted with "the
//      server stopped before this run started" (README), and the exit is as prompt.
import fs from 'node:fs';
import path from 'node:path';
import { spawn, spawnSync } from 'node:child_process';
import { check, summary, request, startServer, sleep } from './lib.mjs';

// Well below the 45 s three queued runs waited before (100 s in all with the rest),
// with room for the running run's own end writes in run.c, each of which waits the
// busy timeout once (about 15 s in all here, 20 s under TSan).
const EXIT_BOUND_MS = 30000;
const LONG = { scenario: 'hover', board: 'none', duration_s: 600, rate_hz: 250, mode: 'realtime' };
const SHORT = { scenario: 'hover', board: 'none', duration_s: 2 };

// A sqlite3 shell that takes the write lock; resolves once it holds it.
async function holdLock(db) {
  const sq = spawn('sqlite3', [db], { stdio: ['pipe', 'pipe', 'pipe'] });
  let out = '';
  sq.stdout.on('data', d => { out += d; });
  sq.stderr.on('data', d => { out += d; });
  const exited = new Promise(r => sq.on('exit', code => r(code)));
  // The running run's writer commits batch after batch; sqlite3's own busy handler
  // may take a few seconds to find the lock free between them.
  sq.stdin.write('.timeout 30000\nBEGIN IMMEDIATE;\nSELECT \'locked\';\n');
  const until = Date.now() + 35000;
  while (!/locked/.test(out) && sq.exitCode === null && Date.now() < until) await sleep(50);
  return {
    held: /^locked$/m.test(out), out: () => out,
    async release() {
      if (sq.exitCode === null) sq.stdin.end('COMMIT;\n.quit\n');
      const t = setTimeout(() => sq.kill('SIGKILL'), 5000);
      await exited;
      clearTimeout(t);
    },
  };
}

async function queueRuns(srv) {
  const post = body => request(srv.base, { method: 'POST', path: '/api/experiments', body });
  const running = await post(LONG);
  const queued = [];
  for (let i = 0; i < 3; i++) queued.push(await post(SHORT));
  let going = false;
  for (let i = 0; i < 100 && !going; i++) {
    const e = (await request(srv.base, { path: `/api/experiments/${running.json.id}` })).json;
    going = e.status === 'running' && e.samples > 0;
    if (!going) await sleep(100);
  }
  const places = queued.map(q => q.json?.place);
  check(running.status === 201 && going && queued.every(q => q.status === 201) && places.join() === '1,2,3',
    'one run going on none and three queued behind it', { running: running.json, places });
  return { runningId: running.json.id, queuedIds: queued.map(q => q.json.id) };
}

async function sigterm(srv) {
  const t0 = Date.now();
  srv.proc.kill('SIGTERM');
  const guard = setTimeout(() => srv.proc.kill('SIGKILL'), 120000);
  const r = await srv.exited;
  clearTimeout(guard);
  return { ...r, ms: Date.now() - t0 };
}

async function lockHeldThroughout() {
  const srv = await startServer();
  const db = path.join(srv.dir, 'hilbench.db');
  let lock = null;
  try {
    const { runningId, queuedIds } = await queueRuns(srv);
    lock = await holdLock(db);
    check(lock.held, 'a sqlite3 shell holds the store\'s write lock (BEGIN IMMEDIATE)', lock.out());
    const r = await sigterm(srv);
    check(r.code === 0 && r.ms < EXIT_BOUND_MS, `SIGTERM with the lock held throughout: exit 0 in ${(r.ms / 1000).toFixed(1)} s, under ${EXIT_BOUND_MS / 1000} s (3 queued runs took 45 s and more)`, r);
    const log = srv.log();
    const named = [runningId, ...queuedIds].filter(id => new RegExp(`run ${id}: its end \\(aborted: [^)]*\\) is not stored`).test(log));
    check(named.length === 4, 'stderr names each run whose end could not be stored, and what it would have been', log.slice(-1500));
    await lock.release();
    lock = null;
    const again = await startServer({ dir: srv.dir });
    try {
      const rows = [];
      for (const id of [runningId, ...queuedIds]) rows.push((await request(again.base, { path: `/api/experiments/${id}` })).json);
      check(rows.every(e => e && ['aborted', 'interrupted'].includes(e.status)),
        'after the lock is let go the next open leaves none of them queued or running', rows.map(e => e && [e.id, e.status, e.reason]));
    } finally {
      await again.stop('SIGKILL');
    }
  } finally {
    if (lock) await lock.release();
    await srv.stop('SIGKILL');
    fs.rmSync(srv.dir, { recursive: true, force: true });
  }
}

async function lockLetGo() {
  const srv = await startServer();
  const db = path.join(srv.dir, 'hilbench.db');
  let lock = null;
  try {
    const { runningId, queuedIds } = await queueRuns(srv);
    lock = await holdLock(db);
    check(lock.held, 'the lock is held again', lock.out());
    const exit = sigterm(srv);
    await sleep(2000);
    await lock.release();
    lock = null;
    const r = await exit;
    check(r.code === 0 && r.ms < EXIT_BOUND_MS, `the lock let go 2 s after SIGTERM: exit 0 in ${(r.ms / 1000).toFixed(1)} s`, r);
    // Read the file as it was left, without another open marking anything.
    const q = spawnSync('sqlite3', ['-json', db, `SELECT id, status, reason, (SELECT count(*) FROM samples WHERE sample_key BETWEEN (e.id << 32) AND ((e.id << 32) | 4294967295)) AS rows FROM experiments e ORDER BY id`], { encoding: 'utf8' });
    let rows = [];
    try { rows = JSON.parse(q.stdout || '[]'); } catch { /* shown below */ }
    const byId = new Map(rows.map(e => [e.id, e]));
    const run = byId.get(runningId);
    check(run && run.status === 'aborted' && run.reason === 'stopped: the server shut down' && run.rows > 0,
      'the running run is stored aborted, "stopped: the server shut down", with its rows', { run, err: q.stderr });
    const queued = queuedIds.map(id => byId.get(id));
    check(queued.every(e => e && e.status === 'aborted' && e.reason === 'the server stopped before this run started'),
      'each queued run is stored aborted, "the server stopped before this run started"', queued);
  } finally {
    if (lock) await lock.release();
    await srv.stop('SIGKILL');
    fs.rmSync(srv.dir, { recursive: true, force: true });
  }
}

async function main() {
  if (spawnSync('sqlite3', ['-version']).status !== 0) {
    console.log('FAIL the sqlite3 shell is needed (apt-get install sqlite3)');
    return summary();
  }
  try {
    for (const step of [lockHeldThroughout, lockLetGo]) {
      console.log(`# ${step.name}`);
      await step();
    }
  } catch (err) {
    check(false, 'no exception', err.stack);
  }
  return summary();
}

process.exitCode = await main();
