// http_edge_test.mjs — request forms and framing a browser never sends, against a real
// `hilbench serve` this test starts (loopback, a free port, a temporary store): the
// absolute-form request target (RFC 9112 3.2.2) served like the origin-form when it
// names this server and refused like a foreign Host when not; Transfer-Encoding with
// Content-Length, repeated framing headers, an unknown transfer coding and chunked
// HTTP/1.0 refused before any body is read, the connection closed and nothing stored;
// and the odd requests (an over-long request line, a huge query, percent-encoded
// `..`, HEAD and OPTIONS on the API) answered 4xx or as they should, never crashing.
import fs from 'node:fs';
import net from 'node:net';
import { check, summary, request, startServer } from './lib.mjs';

let srv;

// Write raw bytes, read until the server closes (or ms pass). Returns the answers'
// status codes in order, the first answer's JSON body, whether the server closed.
function raw(bytes, ms = 3000) {
  return new Promise(resolve => {
    const sock = net.connect(srv.port, '127.0.0.1');
    const chunks = [];
    let closed = false;
    const done = () => {
      clearTimeout(timer);
      sock.destroy();
      const text = Buffer.concat(chunks).toString('latin1');
      const statuses = [...text.matchAll(/^HTTP\/1\.[01] (\d{3})/gm)].map(m => Number(m[1]));
      const head = text.split('\r\n\r\n')[0] || '';
      const m = /^Content-Length: (\d+)/mi.exec(head);
      const bodyStart = text.indexOf('\r\n\r\n') + 4;
      const body = m ? text.slice(bodyStart, bodyStart + Number(m[1])) : '';
      let json = null;
      try { json = JSON.parse(body); } catch { /* not JSON */ }
      resolve({ text, statuses, status: statuses[0], head, json, closed });
    };
    const timer = setTimeout(done, ms);
    sock.on('data', d => chunks.push(d));
    sock.on('end', () => { closed = true; done(); });
    sock.on('error', () => done());
    sock.write(typeof bytes === 'string' ? Buffer.from(bytes, 'latin1') : bytes);
  });
}

const host = () => `Host: 127.0.0.1:${srv.port}\r\n`;
const total = async () => (await request(srv.base, { path: '/api/experiments?limit=1' })).json.total;
const alive = async () => (await request(srv.base, { path: '/api/health' })).status === 200;

async function absoluteForm() {
  const P = srv.port;
  let r = await raw(`GET http://127.0.0.1:${P}/api/experiments?limit=1 HTTP/1.1\r\n${host()}Connection: close\r\n\r\n`);
  check(r.status === 200 && r.json && r.json.limit === 1 && Array.isArray(r.json.experiments),
    'GET http://127.0.0.1:PORT/api/experiments?limit=1 (absolute-form) is the list, its query read', r.text.slice(0, 300));
  r = await raw(`GET HTTP://LOCALHOST:${P} HTTP/1.1\r\n${host()}Connection: close\r\n\r\n`);
  check(r.status === 200 && /text\/html/.test(r.head), 'an absolute-form with no path (any case) is the page at /', r.head);
  r = await raw(`GET http://127.0.0.1:${P}/index.html HTTP/1.1\r\n${host()}Connection: close\r\n\r\n`);
  check(r.status === 200 && /text\/html/.test(r.head), 'an absolute-form static file is served', r.head);
  const before = await total();
  const body = JSON.stringify({ scenario: 'paper-fig4', board: 'none', duration_s: 0.2 });
  r = await raw(`POST http://127.0.0.1:${P}/api/experiments HTTP/1.1\r\n${host()}Content-Type: application/json\r\n` +
    `Content-Length: ${body.length}\r\nConnection: close\r\n\r\n${body}`);
  check(r.status === 201 && r.json && r.json.id > 0 && (await total()) === before + 1,
    'an absolute-form POST starts a run as the origin-form does', r.text.slice(0, 300));

  const refusals = [
    ['a foreign host in the target', `GET http://evil.example:${P}/api/health HTTP/1.1\r\n${host()}\r\n`, 403, /authority \(evil\.example/],
    ['another port in the target', `GET http://127.0.0.1:1/api/health HTTP/1.1\r\n${host()}\r\n`, 403, /does not name this server/],
    ['a foreign Host beside a target naming us', `GET http://127.0.0.1:${P}/api/health HTTP/1.1\r\nHost: evil.example\r\n\r\n`, 403, /Host header/],
    ['an https:// target', `GET https://127.0.0.1:${P}/api/health HTTP/1.1\r\n${host()}\r\n`, 400, /not an http:\/\/ URL/],
    ['a target with a user name', `GET http://u@127.0.0.1:${P}/api/health HTTP/1.1\r\n${host()}\r\n`, 400, /no user name/],
    ['a target with no authority', `GET http:///api/health HTTP/1.1\r\n${host()}\r\n`, 400, /needs an authority/],
  ];
  for (const [what, req, status, re] of refusals) {
    r = await raw(req.replace('\r\n\r\n', '\r\nConnection: close\r\n\r\n'));
    check(r.status === status && re.test(r.json?.error || ''), `absolute-form: ${what} is ${status} with a reason`, r.text.slice(0, 300));
  }
  const fbody = JSON.stringify({ scenario: 'paper-fig4', board: 'none', duration_s: 0.2 });
  const n0 = await total();
  r = await raw(`POST http://evil.example:${P}/api/experiments HTTP/1.1\r\n${host()}Content-Type: application/json\r\n` +
    `Content-Length: ${fbody.length}\r\nConnection: close\r\n\r\n${fbody}`);
  check(r.status === 403 && (await total()) === n0, 'an absolute-form POST naming a foreign host stores nothing', r.text.slice(0, 200));
}

async function framing() {
  const body = JSON.stringify({ scenario: 'paper-fig4', board: 'none', duration_s: 0.2 });
  const chunked = `${body.length.toString(16)}\r\n${body}\r\n0\r\n\r\n`;
  const next = `GET /api/health HTTP/1.1\r\n${host()}\r\n`;
  const before = await total();
  let r = await raw(`POST /api/experiments HTTP/1.1\r\n${host()}Content-Type: application/json\r\n` +
    `Transfer-Encoding: chunked\r\nContent-Length: 4\r\n\r\n${chunked}${next}`);
  check(r.status === 400 && /Transfer-Encoding and Content-Length/.test(r.json?.error || ''),
    'Transfer-Encoding: chunked with Content-Length is 400, saying why', r.text.slice(0, 400));
  check(r.statuses.length === 1 && r.closed && /^Connection: close/mi.test(r.head),
    'and the connection is closed: nothing after it is read as another request', { statuses: r.statuses, closed: r.closed });
  r = await raw(`POST /api/experiments HTTP/1.1\r\n${host()}Content-Type: application/json\r\n` +
    `Content-Length: 4\r\nTransfer-Encoding: chunked\r\n\r\n${chunked}`);
  check(r.status === 400 && r.closed, 'so is Content-Length before Transfer-Encoding', r.text.slice(0, 300));

  const cases = [
    ['two Transfer-Encoding headers', `Transfer-Encoding: chunked\r\nTransfer-Encoding: chunked\r\n\r\n${chunked}`, 400, /Transfer-Encoding header is given 2 times/],
    ['two Content-Length headers', `Content-Length: ${body.length}\r\nContent-Length: ${body.length + 1}\r\n\r\n${body} `, 400, /Content-Length header is given 2 times/],
    ['a transfer coding it does not know (gzip)', `Transfer-Encoding: gzip\r\n\r\n${body}`, 400, /'gzip' is not supported/],
    ['gzip, chunked', `Transfer-Encoding: gzip, chunked\r\n\r\n${chunked}`, 400, /not supported/],
  ];
  for (const [what, rest, status, re] of cases) {
    const t0 = Date.now();
    r = await raw(`POST /api/experiments HTTP/1.1\r\n${host()}Content-Type: application/json\r\n${rest}`);
    check(r.status === status && re.test(r.json?.error || '') && r.closed && Date.now() - t0 < 2500,
      `${what}: ${status} at once with a reason, the connection closed`, { text: r.text.slice(0, 300), ms: Date.now() - t0 });
  }
  // What a proxy may read as a framing header that libmicrohttpd keeps under another
  // name (or in another header's value): each would let the chunked body be read as
  // the next request on the same connection.
  const smuggled = [
    ['a space before the colon (Transfer-Encoding : chunked)', `Content-Length: 4\r\nTransfer-Encoding : chunked\r\n\r\n${chunked}${next}`, /malformed/],
    ['a space before the colon of Content-Length', `Content-Length : 4\r\nTransfer-Encoding: chunked\r\n\r\n${chunked}${next}`, /malformed/],
    ['a folded Transfer-Encoding', `Content-Length: 4\r\nTransfer-Encoding:\r\n chunked\r\n\r\n${chunked}${next}`, /malformed/],
    ['a continuation line carrying Transfer-Encoding', `Content-Length: 4\r\nX-A: 1\r\n Transfer-Encoding: chunked\r\n\r\n${chunked}${next}`, /malformed|CR or LF/],
    ['a bare CR inside a header', `Content-Length: 4\r\nX-A: a\rTransfer-Encoding: chunked\r\n\r\n${chunked}${next}`, /malformed|CR or LF/],
    ['a tab in a header name', `Content-Length: 4\r\nTransfer-Encoding\t: chunked\r\n\r\n${chunked}${next}`, /malformed/],
  ];
  for (const [what, rest, re] of smuggled) {
    r = await raw(`POST /api/health HTTP/1.1\r\n${host()}Content-Type: application/json\r\n${rest}`);
    check(r.statuses.length === 1 && r.status === 400 && re.test(r.json?.error || '') && r.closed,
      `${what}: 400 with a reason, one answer, the connection closed`, { statuses: r.statuses, text: r.text.slice(0, 300) });
  }
  r = await raw(`POST /api/experiments HTTP/1.0\r\n${host()}Content-Type: application/json\r\nTransfer-Encoding: chunked\r\n\r\n${chunked}`);
  check(r.status === 400 && /not HTTP\/1\.0/.test(r.json?.error || ''), 'chunked in an HTTP/1.0 request is 400', r.text.slice(0, 300));
  check((await total()) === before, 'none of the refused requests stored a run', { before, after: await total() });

  // The ordinary forms still work: chunked alone, and Content-Length alone.
  const n1 = await total();
  r = await raw(`POST /api/experiments HTTP/1.1\r\n${host()}Content-Type: application/json\r\nTransfer-Encoding: Chunked\r\nConnection: close\r\n\r\n${chunked}`);
  check(r.status === 201 && (await total()) === n1 + 1, 'a chunked body alone (any case) is taken', r.text.slice(0, 300));
  r = await raw(`POST /api/experiments HTTP/1.1\r\n${host()}Content-Type: application/json\r\nContent-Length: ${body.length}\r\nConnection: close\r\n\r\n${body}`);
  check(r.status === 201 && (await total()) === n1 + 2, 'a Content-Length body alone is taken', r.text.slice(0, 300));
}

async function oddRequests() {
  // A request line beyond MHD's per-connection memory: MHD's own 414 (HTML; it has no
  // hook for it), and the server goes on.
  let r = await raw(`GET /api/experiments?scenario=${'x'.repeat(200000)} HTTP/1.1\r\n${host()}Connection: close\r\n\r\n`);
  check(r.status === 414 && await alive(), 'a 200 KB request line is 414 and the server goes on', r.statuses);
  r = await raw(`GET /api/experiments?scenario=${'x'.repeat(60000)} HTTP/1.1\r\n${host()}Connection: close\r\n\r\n`);
  check(r.status === 414 && /longer than 8192/.test(r.json?.error || ''), 'a 60 KB query on the list is 414 as JSON', r.text.slice(0, 200));
  r = await raw(`GET /api/experiments?${Array.from({ length: 300 }, (_, i) => `k${i}=1`).join('&')} HTTP/1.1\r\n${host()}Connection: close\r\n\r\n`);
  check(r.status === 400 && /more than 256 arguments/.test(r.json?.error || ''), '300 query arguments are 400', r.text.slice(0, 200));
  r = await raw(`GET /api/health HTTP/1.1\r\n${host()}X-Long: ${'a'.repeat(200000)}\r\nConnection: close\r\n\r\n`);
  check(r.status === 431 && await alive(), 'a 200 KB header is 431 and the server goes on', r.statuses);
  r = await raw(`GET /api/health HTTP/1.1\r\n${host()}X-\0A: b\r\nConnection: close\r\n\r\n`);
  check(r.status === 400 && await alive(), 'a NUL in a header name is 400', r.statuses);
  // A raw NUL in a header value or the target: libmicrohttpd ends the text there and
  // reports no more (README), so the text before it is what is checked and used; what
  // follows never reaches a handler. An escaped %00 is kept as text, never cut.
  r = await raw(`GET /api/health HTTP/1.1\r\nHost: evil.example\x00127.0.0.1:${srv.port}\r\nConnection: close\r\n\r\n`);
  check(r.status === 403, 'a Host with a NUL is checked as the text before it (evil.example: 403)', r.statuses);
  r = await raw(`GET /api/health\0/../experiments HTTP/1.1\r\n${host()}Connection: close\r\n\r\n`);
  check(r.status === 200 && r.json?.ok === true, 'a target with a NUL is read as the path before it (/api/health)', r.text.slice(0, 200));
  r = await raw(`GET /api/health%00x HTTP/1.1\r\n${host()}Connection: close\r\n\r\n`);
  check(r.status === 404, 'an escaped %00 in an API path is kept, not cut: 404', r.statuses);

  const secret = fs.readFileSync(new URL('../../package.json', import.meta.url), 'utf8').slice(0, 20);
  for (const p of ['/%2e%2e/package.json', '/vendor/%2e%2e/%2e%2e/package.json', '/vendor/..%2f..%2fpackage.json',
    '/%2e%2e%2f%2e%2e%2fetc%2fpasswd', '/.%2e/.%2e/package.json', '/%252e%252e/package.json', '/index.html%00.js']) {
    r = await raw(`GET ${p} HTTP/1.1\r\n${host()}Connection: close\r\n\r\n`);
    check(r.status === 404 && !r.text.includes(secret) && !r.text.includes('root:'), `GET ${p} is 404, nothing outside web/ read`, r.text.slice(0, 200));
  }

  for (const p of ['/api/health', '/api/experiments', '/api/scenarios', '/api/boards', '/api/experiments/999999']) {
    const g = await request(srv.base, { path: p });
    const h = await request(srv.base, { method: 'HEAD', path: p });
    check(h.status === g.status && h.text === '' && h.headers['content-type'] === g.headers['content-type'],
      `HEAD ${p}: ${g.status} as GET, headers only`, { head: h.status, get: g.status, body: h.text.slice(0, 50) });
  }
  const hs = await request(srv.base, { method: 'HEAD', path: '/api/experiments/1/stop' });
  check(hs.status === 405 && /POST/.test(hs.headers.allow || ''), 'HEAD on a POST-only endpoint is 405 with Allow', hs.status);
  for (const p of ['/api/experiments', '/api/health', '/', '*']) {
    r = await raw(`OPTIONS ${p} HTTP/1.1\r\n${host()}Origin: http://evil.example\r\nAccess-Control-Request-Method: POST\r\nConnection: close\r\n\r\n`);
    check(r.status === 405 && /^Allow: /mi.test(r.head) && !/Access-Control-Allow/i.test(r.head),
      `OPTIONS ${p} is 405 with Allow, no CORS`, r.head);
  }
  r = await raw(`GET /api/health HTTP/1.2\r\n${host()}Connection: close\r\n\r\n`);
  check(r.status === 200, 'HTTP/1.2 is answered as HTTP/1.1 (RFC 9110 2.5)', r.statuses);
  check(await alive() && srv.proc.exitCode === null, 'the server is still up after all of it');
}

async function main() {
  try {
    srv = await startServer();
  } catch (err) {
    console.log(`FAIL server start: ${err.message}`);
    return summary();
  }
  try {
    for (const step of [absoluteForm, framing, oddRequests]) {
      console.log(`# ${step.name}`);
      await step();
    }
    const r = await srv.stop('SIGTERM');
    check(r.code === 0, 'the server shuts down cleanly', r);
    const log = srv.log();
    check(!/Segmentation|AddressSanitizer|assert/i.test(log), 'no crash in its log', log.slice(-500));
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
