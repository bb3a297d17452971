#!/usr/bin/env node
// live_peaks.mjs — the live view loses no peak (issue 6: the live stream's samples are
// thinned to about 20 events a second, and that thinning must keep every spike).
//
// Two paths, each with a real-time step-roll run on board none at 500 steps/s, whose
// PWM outputs (whole microseconds over sensor noise) reach their extremes at single
// steps with lower neighbours: a plain stride (the old ring kept every 10th step; the
// old store path every 3rd of a second's rows) misses such a step.
//  1. A run of this server (server/queue.c's ring, then api_live.c's buckets): the
//     stream, opened as the run starts, reaches for every field exactly the min and the
//     max of the stored rows, while sending about 50 points per simulated second.
//  2. A run another process writes (`hilbench run --db` into the store `hilbench serve`
//     reads; store_samples_since): the same, at most 200 points an event.
// Prints "N passed, N failed"; exits non-zero on failure. Every child is killed.
import fs from 'node:fs';
import path from 'node:path';
import os from 'node:os';
import { spawn } from 'node:child_process';
import { BIN, ROOT, check, liveEvents, request, sleep, startServer, summary, waitFinal } from '../api/lib.mjs';

const children = new Set(); // killed by the watchdog too
const RATE = 500, DURATION = 4, OLD_STRIDE = 10; // OLD_STRIDE: round(RATE / 50)

// Every event of a run's live stream until `end` (or ms): {samples: [...], end}.
async function readStream(base, id, ms = 30000) {
  const got = { samples: [], end: null, events: 0 };
  await liveEvents(base, id, (ev, data) => {
    got.events++;
    if (ev === 'samples') got.samples.push(data);
    if (ev === 'end') { got.end = data; return true; }
    return false;
  }, ms);
  return got;
}

const near = (a, b) => a === b || Math.abs(a - b) <= 1e-9 * Math.max(1, Math.abs(b));

function extremes(values) {
  let lo = Infinity, hi = -Infinity, n = 0;
  for (const v of values) if (v !== null) { n++; if (v < lo) lo = v; if (v > hi) hi = v; }
  return n ? [lo, hi] : null;
}

// Fields whose stored max or min is at one step only, its neighbours on both sides
// lower (higher), at a step a stride of `stride` from step 0 skips: the spikes a plain
// stride loses.
function oneStepSpikes(stored, fields, stride) {
  const out = [];
  for (const f of fields) {
    const v = stored[f];
    const e = extremes(v);
    if (!e) continue;
    for (const [want, sign] of [[e[1], 1], [e[0], -1]]) {
      const at = v.map((x, i) => (x === want ? i : -1)).filter(i => i >= 0);
      if (at.length !== 1) continue;
      const i = at[0];
      if (i > 0 && i < v.length - 1 && sign * (want - v[i - 1]) > 0 && sign * (want - v[i + 1]) > 0 && i % stride)
        out.push({ f, i, v: want });
    }
  }
  return out;
}

// Whether t is one of the sorted times (to 1e-9 s): a binary search.
function storedTime(sorted, t) {
  let lo = 0, hi = sorted.length - 1;
  while (lo <= hi) {
    const mid = (lo + hi) >> 1;
    if (Math.abs(sorted[mid] - t) <= 1e-9) return true;
    if (sorted[mid] < t) lo = mid + 1; else hi = mid - 1;
  }
  return false;
}

// The stream's points against every stored row: per field the same min and max; and in
// time order (t_s strictly increasing over all the events: a ring that sent a window's
// min/max pair of rows last-first would not be), each point a stored row's time.
async function compare(base, id, got, label) {
  const fields = got.samples[0]?.fields || [];
  const stored = (await request(base, { path: `/api/experiments/${id}/samples?max_points=0&fields=${fields.join(',')}` })).json;
  if (!check(stored && stored.columns && fields.length > 10, `${label}: the stream sent samples and the store has the rows`,
    { fields, stored: stored && stored.rows })) return null;
  const cols = stored.columns;
  const lost = [], live = {};
  for (const f of fields) live[f] = got.samples.flatMap(s => s.columns[f]);
  for (const f of fields) {
    const want = extremes(cols[f]);
    if (!want) continue;
    const have = extremes(live[f]);
    if (!have || !near(have[0], want[0]) || !near(have[1], want[1])) lost.push({ f, want, have });
  }
  const t = live.t_s || [];
  const backwards = [];
  for (let i = 1; i < t.length && backwards.length < 5; i++) if (!(t[i] > t[i - 1])) backwards.push({ i, prev: t[i - 1], t: t[i] });
  check(t.length > 0 && backwards.length === 0, `${label}: t_s strictly increases over all the stream's events`, backwards);
  const rowTimes = [...cols.t_s].sort((a, b) => a - b);
  const strays = t.filter(x => !storedTime(rowTimes, x)).slice(0, 5);
  check(t.length > 0 && strays.length === 0, `${label}: each point's t_s is a stored row's t_s`, strays);
  const spikes = oneStepSpikes(cols, fields.filter(f => /^pwm|^rpm|_rad$/.test(f)), OLD_STRIDE);
  check(spikes.length > 0, `${label}: the run has one-step extremes a plain stride skips (the test can fail)`,
    spikes.slice(0, 4));
  check(lost.length === 0, `${label}: every field's min and max over the stored rows reach the live stream`, lost);
  return { rows: stored.rows, points: live.t_s.length, spikes };
}

// 1. A run of this server.
async function ownRun(srv) {
  const r = await request(srv.base, { method: 'POST', path: '/api/experiments', body:
    { scenario: 'step-roll', board: 'none', mode: 'realtime', duration_s: DURATION, rate_hz: RATE, seed: 7 } });
  if (!check(r.status === 201 || r.status === 200, 'own run: a real-time run starts', r.text)) return;
  const id = r.json.id;
  const got = await readStream(srv.base, id, (DURATION + 20) * 1000);
  const done = await waitFinal(srv.base, id, 20000);
  check(got.end && got.end.status === 'done' && done.status === 'done', 'own run: the stream ends with the run, done',
    { end: got.end, status: done && done.status });
  const c = await compare(srv.base, id, got, 'own run');
  if (c) check(c.points <= DURATION * 55 + 10 && c.points >= DURATION * 40,
    'own run: still thinned (about 50 points per simulated second)', { rows: c.rows, points: c.points });
}

// 2. A run another process writes into the store this server reads.
async function otherProcess(srv) {
  const db = path.join(srv.dir, 'hilbench.db');
  const before = (await request(srv.base, { path: '/api/experiments?limit=1' })).json.experiments[0]?.id || 0;
  const child = spawn(BIN, ['run', '--board', 'none', '--scenario', 'step-roll', '--realtime', '--rate', String(RATE),
    '--duration', String(DURATION), '--seed', '7', '--db', db], { cwd: ROOT, stdio: ['ignore', 'pipe', 'pipe'] });
  children.add(child);
  let log = '';
  child.stdout.on('data', d => { log += d; });
  child.stderr.on('data', d => { log += d; });
  const exited = new Promise(res => child.on('exit', code => res(code)));
  try {
    let id = 0;
    for (let i = 0; i < 100 && !id && child.exitCode === null; i++) {
      const e = (await request(srv.base, { path: '/api/experiments?limit=1' })).json.experiments[0];
      if (e && e.id > before && e.status === 'running') id = e.id;
      else await sleep(50);
    }
    if (!check(id > 0, 'other process: its run shows up running in the store', log)) return;
    const got = await readStream(srv.base, id, (DURATION + 20) * 1000);
    const code = await exited;
    check(code === 0 && got.end && got.end.status === 'done', 'other process: its run ends done, and the stream with it',
      { code, end: got.end, log: log.slice(-400) });
    const most = Math.max(0, ...got.samples.map(s => s.columns.t_s.length));
    check(most <= 200 && got.samples.length >= DURATION - 1, 'other process: at most 200 points an event, about one event a second',
      { most, events: got.samples.length });
    await compare(srv.base, id, got, 'other process');
  } finally {
    if (child.exitCode === null) { child.kill('SIGKILL'); await exited; }
  }
}

async function main() {
  const dir = fs.mkdtempSync(path.join(os.tmpdir(), 'hilbench-live-'));
  let srv = null;
  try {
    srv = await startServer({ dir });
    children.add(srv.proc);
    console.log(`server at ${srv.base}`);
    await ownRun(srv);
    await otherProcess(srv);
  } catch (err) {
    check(false, 'no exception', err.stack);
  } finally {
    if (srv) await srv.stop();
    fs.rmSync(dir, { recursive: true, force: true });
  }
  process.exitCode = summary();
}

const watchdog = setTimeout(() => {
  for (const c of children) if (c.exitCode === null) c.kill('SIGKILL');
  console.log('FAIL timed out\n0 passed, 1 failed');
  process.exit(1);
}, 90000);
main().finally(() => clearTimeout(watchdog));
