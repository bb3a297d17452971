// live_shutdown_test.mjs — live streams open when `hilbench serve` is stopped (SIGTERM).
// Beside the server, a `hilbench run` on the same store flies a run of its own; the
// server flies one real-time run on board none with another queued behind it. A
// stream of each is open at the SIGTERM:
//   - the server's running run: `end` with the reason its runner stored ("stopped:
//     the server shut down", aborted), the same as GET says after a restart;
//   - the queued run: `end` with its stored reason ("the server stopped before this
//     run started"), not a made-up one;
//   - the other process's run: the stream closes with no `end` (the page takes it for a
//     lost stream and reconnects), and after a restart the run ends done, as that
//     process flew it.
import fs from 'node:fs';
import path from 'node:path';
import { spawn } from 'node:child_process';
import { BIN, ROOT, check, summary, request, startServer, sleep, liveEvents, waitFinal } from './lib.mjs';

const post = (srv, body) => request(srv.base, { method: 'POST', path: '/api/experiments', body });

// Every event of a run's live stream until the server closes it (or ms).
function collect(base, id, ms) {
  const events = [];
  const done = liveEvents(base, id, (ev, data) => { events.push({ ev, data }); return false; }, ms);
  return { events, done };
}

async function main() {
  const srv = await startServer({});
  const db = path.join(srv.dir, 'hilbench.db');
  let cli = null;
  try {
    cli = spawn(BIN, ['run', '--board', 'none', '--realtime', '--scenario', 'hover', '--duration', '12',
      '--db', db], { cwd: ROOT, stdio: ['ignore', 'pipe', 'pipe'] });
    let cliLog = '';
    cli.stdout.on('data', d => { cliLog += d; });
    cli.stderr.on('data', d => { cliLog += d; });
    const cliExit = new Promise(r => cli.on('exit', code => r(code)));
    // The other process's run, once it is stored running.
    let other = null;
    for (let i = 0; i < 200 && !other; i++) {
      const list = (await request(srv.base, { path: '/api/experiments?status=running' })).json;
      other = list?.experiments?.[0] || null;
      if (!other) await sleep(50);
    }
    if (!check(other, 'a run flown by another process (hilbench run) is listed running', cliLog)) return;
    const mine = await post(srv, { scenario: 'hover', board: 'none', mode: 'realtime', duration_s: 600, rate_hz: 100 });
    const queued = await post(srv, { scenario: 'hover', board: 'none', duration_s: 2 });
    check(mine.status === 201 && queued.status === 201, 'the server takes a long real-time run and one queued behind it',
      [mine.text, queued.text]);
    for (let i = 0; i < 100; i++) {
      const e = (await request(srv.base, { path: `/api/experiments/${mine.json.id}` })).json;
      if (e.samples > 0) break;
      await sleep(50);
    }
    const streams = {
      other: collect(srv.base, other.id, 20000),
      mine: collect(srv.base, mine.json.id, 20000),
      queued: collect(srv.base, queued.json.id, 20000),
    };
    // Each stream has said something (its status) before the SIGTERM.
    for (let i = 0; i < 100 && Object.values(streams).some(s => !s.events.length); i++) await sleep(50);
    const stopped = await srv.stop('SIGTERM');
    check(stopped.code === 0, 'SIGTERM: the server exits 0', stopped);
    const how = {};
    for (const [k, s] of Object.entries(streams)) how[k] = await s.done;
    const end = k => streams[k].events.find(e => e.ev === 'end')?.data || null;
    check(how.other === 'ended' && !end('other'),
      'the stream of a run another process flies closes without an end (the page reconnects)',
      { how: how.other, end: end('other'), kinds: streams.other.events.map(e => e.ev) });
    check(how.mine === 'ended' && end('mine')?.status === 'aborted' && end('mine')?.reason === 'stopped: the server shut down',
      'the stream of the run the server flew ends with its stored end', { how: how.mine, end: end('mine') });
    check(how.queued === 'ended' && end('queued')?.status === 'aborted' &&
      end('queued')?.reason === 'the server stopped before this run started',
    'the stream of the queued run ends with its stored reason', { how: how.queued, end: end('queued') });

    // Restarted: the stored ends are what the streams said, and the other run ends done.
    const again = await startServer({ dir: srv.dir });
    try {
      const m = (await request(again.base, { path: `/api/experiments/${mine.json.id}` })).json;
      const q = (await request(again.base, { path: `/api/experiments/${queued.json.id}` })).json;
      check(m.status === end('mine')?.status && m.reason === end('mine')?.reason, 'the running run is stored as its stream said',
        { stored: [m.status, m.reason], said: end('mine') });
      check(q.status === end('queued')?.status && q.reason === end('queued')?.reason, 'the queued run is stored as its stream said',
        { stored: [q.status, q.reason], said: end('queued') });
      const code = await Promise.race([cliExit, sleep(30000).then(() => 'timeout')]);
      const o = await waitFinal(again.base, other.id, 5000);
      check(code === 0 && o.status === 'done', 'the other process\'s run ends done after all', { code, status: o?.status, cliLog });
      // A stream opened on the restarted server reaches that end.
      const late = collect(again.base, other.id, 10000);
      await late.done;
      check(late.events.find(e => e.ev === 'end')?.data?.status === 'done', 'and a stream opened again says done',
        late.events.map(e => e.ev));
    } finally {
      await again.stop();
    }
  } finally {
    if (cli && cli.exitCode === null) cli.kill('SIGKILL');
    await srv.stop();
    fs.rmSync(srv.dir, { recursive: true, force: true });
  }
}

try {
  await main();
} catch (err) {
  check(false, 'no exception', err.stack);
}
process.exitCode = summary();
