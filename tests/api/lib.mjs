// lib.mjs — what the API and browser tests share: a tiny HTTP client (node:http, so a
// test can send any Host, Origin or raw body), a server it starts itself on a free
// loopback port with a temporary store, and the pass/fail tally that prints the
// "N passed, N failed" line tests/run-tests adds up.
import http from 'node:http';
import { spawn } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

export const ROOT = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '../..');
export const BIN = process.env.HILBENCH_BIN || path.join(ROOT, 'build/hilbench');

let passed = 0, failed = 0;
export function check(cond, what, detail) {
  if (cond) { passed++; console.log(`ok   ${what}`); }
  else { failed++; console.log(`FAIL ${what}${detail !== undefined ? ': ' + (typeof detail === 'string' ? detail : JSON.stringify(detail)) : ''}`); }
  return !!cond;
}
export function summary() {
  console.log(`${passed} passed, ${failed} failed`);
  return failed === 0 ? 0 : 1;
}

export const sleep = ms => new Promise(r => setTimeout(r, ms));

// One request. opts: {method, path, headers, body (string|Buffer|object), host}
export function request(base, opts) {
  return new Promise((resolve, reject) => {
    const u = new URL(base);
    let body = opts.body;
    const headers = { ...(opts.headers || {}) };
    if (body !== undefined && typeof body === 'object' && !Buffer.isBuffer(body)) {
      body = JSON.stringify(body);
      if (!Object.keys(headers).some(k => k.toLowerCase() === 'content-type')) headers['Content-Type'] = 'application/json';
    }
    if (body !== undefined) headers['Content-Length'] = Buffer.byteLength(body);
    const req = http.request({ host: u.hostname.replace(/^\[|\]$/g, ''), port: u.port,
      method: opts.method || 'GET', path: opts.path, headers, setHost: !('Host' in headers) }, res => {
      const chunks = [];
      res.on('data', c => chunks.push(c));
      res.on('end', () => {
        const text = Buffer.concat(chunks).toString('utf8');
        let json = null;
        try { json = JSON.parse(text); } catch { /* not JSON */ }
        resolve({ status: res.statusCode, headers: res.headers, text, json });
      });
    });
    req.on('error', reject);
    req.setTimeout(30000, () => req.destroy(new Error('timeout')));
    if (body !== undefined) req.write(body);
    req.end();
  });
}

export function freePort() {
  return 20000 + Math.floor(Math.random() * 30000);
}

// Start `hilbench serve` and wait for /api/health. Returns {base, proc, dir, stop()}.
// wrap: a command that execs the server (['nohup']: started with SIGHUP ignored).
// reach: the address the test talks to (a server listening on 0.0.0.0 is reached on
// 127.0.0.1: tests send nothing beyond loopback); listen: the --listen address when it
// is spelled otherwise than host ('0' for 0.0.0.0).
export async function startServer({ host = '127.0.0.1', args = [], dir, wrap = [], env = {}, reach, listen: listenAs } = {}) {
  dir = dir || fs.mkdtempSync(path.join(os.tmpdir(), 'hilbench-web-'));
  for (let attempt = 0; attempt < 5; attempt++) {
    const port = freePort();
    const lh = listenAs || host;
    const listen = lh.includes(':') ? `[${lh}]:${port}` : `${lh}:${port}`;
    const argv = ['serve', '--listen', listen, '--db', path.join(dir, 'hilbench.db'), ...args];
    const proc = spawn(wrap.length ? wrap[0] : BIN, wrap.length ? [...wrap.slice(1), BIN, ...argv] : argv,
      { cwd: ROOT, stdio: ['ignore', 'pipe', 'pipe'], env: { ...process.env, ...env } });
    let log = '';
    proc.stdout.on('data', d => { log += d; });
    proc.stderr.on('data', d => { log += d; });
    const exited = new Promise(r => proc.on('exit', (code, sig) => r({ code, sig })));
    const to = reach || host;
    const base = `http://${to.includes(':') ? `[${to}]` : to}:${port}`;
    let up = false;
    for (let i = 0; i < 100 && proc.exitCode === null; i++) {
      try {
        const r = await request(base, { path: '/api/health' });
        if (r.status === 200) { up = true; break; }
      } catch { /* not yet */ }
      await sleep(50);
    }
    if (up) {
      return {
        base, proc, dir, port, log: () => log, exited,
        async stop(signal = 'SIGTERM') {
          if (proc.exitCode !== null) return { code: proc.exitCode };
          proc.kill(signal);
          const t = setTimeout(() => proc.kill('SIGKILL'), 10000);
          const r = await exited;
          clearTimeout(t);
          return r;
        },
      };
    }
    proc.kill('SIGKILL');
    await exited;
    if (!/cannot listen/.test(log)) throw new Error(`server did not start:\n${log}`);
  }
  throw new Error('no free port found');
}

// Poll an experiment until its status is final (or the time is up).
export async function waitFinal(base, id, ms = 60000) {
  const until = Date.now() + ms;
  let last = null;
  while (Date.now() < until) {
    const r = await request(base, { path: `/api/experiments/${id}` });
    last = r.json;
    if (r.status !== 200) return last;
    if (['done', 'aborted', 'failed', 'interrupted'].includes(last.status)) return last;
    await sleep(100);
  }
  return last;
}

// A run's live stream (server-sent events), read with node:http: onEvent(name, data)
// for each event, data parsed from JSON; the stream is closed when it returns true,
// when the server ends it, or after ms. Resolves with how it ended: 'stopped' (onEvent
// said so), 'ended' (the server closed it) or 'timeout'.
export function liveEvents(base, id, onEvent, ms = 30000) {
  return new Promise((resolve, reject) => {
    const u = new URL(base);
    let timer = null, done = false;
    const finish = (how, req) => {
      if (done) return;
      done = true;
      clearTimeout(timer);
      if (req) req.destroy();
      resolve(how);
    };
    const req = http.get({ host: u.hostname, port: u.port, path: `/api/experiments/${id}/live` }, res => {
      let buf = '';
      res.setEncoding('utf8');
      res.on('data', chunk => {
        buf += chunk;
        let at;
        while (!done && (at = buf.indexOf('\n\n')) >= 0) {
          const block = buf.slice(0, at);
          buf = buf.slice(at + 2);
          const ev = /^event: (.*)$/m.exec(block)?.[1];
          const data = /^data: (.*)$/m.exec(block)?.[1];
          if (ev && onEvent(ev, data === undefined ? null : JSON.parse(data))) finish('stopped', req);
        }
      });
      res.on('end', () => finish('ended'));
    });
    req.on('error', err => { if (err.code === 'ECONNRESET') finish('ended'); else if (!done) { done = true; clearTimeout(timer); reject(err); } });
    timer = setTimeout(() => finish('timeout', req), ms);
  });
}
