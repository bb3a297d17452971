#!/usr/bin/env node
// mavlink_interop.test.js — our codec against node-mavlink, an independent MAVLink
// implementation, for every message the bench uses, in v1 and v2.
//
// For each message and version: random field values (and edge values: NaN, ±inf, -0,
// the extremes of every integer type, all zeros) are encoded by node-mavlink and
// decoded by our codec (through build/mavlink-interop, JSON lines), and encoded by our
// codec and decoded by node-mavlink's own splitter and parser; decoded values must
// equal the values sent, bit for bit. Frames must be byte-identical wherever both
// follow the spec. Where node-mavlink deviates from it (its v1 frames carry extension
// fields; its v2 truncation can empty an all-zero payload) the test says so, checks
// that our frame is the one the spec asks for, and still checks the values both ways.
// The table itself (ids, CRC_EXTRA, lengths, field names, types, order) is compared
// with node-mavlink's mappings first. Prints "N passed, N failed" last.
'use strict';
const { spawnSync } = require('child_process');
const path = require('path');
const { PassThrough } = require('stream');
const mavlink = require('node-mavlink');

const ROOT = path.resolve(__dirname, '../..');
const HELPER = path.join(ROOT, 'build/mavlink-interop');
const SAMPLES = Number(process.env.INTEROP_SAMPLES || 200);
const REGISTRY = { ...mavlink.minimal.REGISTRY, ...mavlink.common.REGISTRY };

let passed = 0, failed = 0;
const failures = [];
function check(ok, what) {
  if (ok) passed++;
  else { failed++; if (failures.length < 40) failures.push(what); }
}

// ---- deterministic random values ----
let seed = Number(process.env.INTEROP_SEED || 20261213) >>> 0;
function rnd32() { // xorshift32
  seed ^= seed << 13; seed >>>= 0; seed ^= seed >>> 17; seed ^= seed << 5; seed >>>= 0;
  return seed;
}
const f32 = new DataView(new ArrayBuffer(4));
function randomFloat() {
  for (;;) {
    f32.setUint32(0, rnd32());
    const v = f32.getFloat32(0);
    if (!Number.isNaN(v)) return v; // NaN payloads do not survive JavaScript; NaN is an edge case
  }
}
const INT_RANGE = {
  uint8_t: [0, 255], int8_t: [-128, 127], uint16_t: [0, 65535], int16_t: [-32768, 32767],
  uint32_t: [0, 4294967295], int32_t: [-2147483648, 2147483647], char: [32, 126],
};
const BIG_RANGE = { uint64_t: [0n, (1n << 64n) - 1n], int64_t: [-(1n << 63n), (1n << 63n) - 1n] };

function baseType(t) { return t.replace('[]', '').replace('_mavlink_version', ''); }

// kind: 'random' | 'min' | 'max' | 'nan' | 'zero' | 'small'
function scalar(type, kind) {
  if (type === 'float') {
    switch (kind) {
      case 'min': return -Infinity;
      case 'max': return Infinity;
      case 'nan': return NaN;
      case 'zero': return 0;
      case 'small': return [-0, 1.401298464324817e-45, 3.4028234663852886e38, -1.1754943508222875e-38][rnd32() % 4];
      default: return randomFloat();
    }
  }
  if (BIG_RANGE[type]) {
    const [lo, hi] = BIG_RANGE[type];
    if (kind === 'min') return lo;
    if (kind === 'max') return hi;
    if (kind === 'zero' || kind === 'nan') return 0n;
    const u = (BigInt(rnd32()) << 32n) | BigInt(rnd32());
    return type === 'int64_t' ? BigInt.asIntN(64, u) : u;
  }
  const [lo, hi] = INT_RANGE[type];
  if (kind === 'min') return lo;
  if (kind === 'max') return hi;
  if (kind === 'zero' || kind === 'nan') return 0;
  return lo + (rnd32() % (hi - lo + 1));
}

function randomString(len, kind) {
  if (kind === 'zero') return '';
  const n = kind === 'max' || kind === 'min' ? len : rnd32() % (len + 1);
  let s = '';
  for (let i = 0; i < n; i++) s += String.fromCharCode(scalar('char', 'random'));
  return s;
}

// values keyed by node-mavlink's field names
function makeValues(clazz, kind) {
  const v = {};
  for (const f of clazz.FIELDS) {
    const t = baseType(f.type);
    if (t === 'char' && f.length > 0) v[f.name] = randomString(f.length, kind);
    else if (f.length > 0) v[f.name] = Array.from({ length: f.length }, () => scalar(t, kind));
    else v[f.name] = scalar(t, kind);
  }
  return v;
}

// ---- JSON exchange with the C helper ----
function toJson(type, x) {
  if (typeof x === 'bigint') return x.toString();
  if (type === 'float') {
    if (Number.isNaN(x)) return 'NaN';
    if (x === Infinity) return 'Infinity';
    if (x === -Infinity) return '-Infinity';
    if (Object.is(x, -0)) return '-0';
  }
  return x;
}
function fromJson(type, x) {
  if (type === 'uint64_t' || type === 'int64_t') return BigInt(x);
  if (type === 'float' && typeof x === 'string')
    return { NaN: NaN, Infinity: Infinity, '-Infinity': -Infinity, '-0': -0 }[x];
  return x;
}
function fieldsToJson(clazz, values) {
  const out = {};
  for (const f of clazz.FIELDS) {
    const t = baseType(f.type), x = values[f.name];
    out[f.source] = Array.isArray(x) ? x.map(e => toJson(t, e)) : toJson(t, x);
  }
  return out;
}
function fieldsFromJson(clazz, json) {
  const out = {};
  for (const f of clazz.FIELDS) {
    const t = baseType(f.type), x = json[f.source];
    out[f.name] = Array.isArray(x) ? x.map(e => fromJson(t, e)) : fromJson(t, x);
  }
  return out;
}

// Equal as a field of base type t: a float through float32 (both sides hold one, so
// NaN equals NaN and -0 is not 0), a double as it is, integers exactly: a uint32 of
// 16777217 is not 16777216, which it would be through Math.fround.
function same(t, a, b) {
  if (Array.isArray(a)) return Array.isArray(b) && a.length === b.length && a.every((x, i) => same(t, x, b[i]));
  if (t === 'float' && typeof a === 'number' && typeof b === 'number') return Object.is(Math.fround(a), Math.fround(b));
  if (t === 'double' && typeof a === 'number' && typeof b === 'number') return Object.is(a, b);
  return a === b;
}
// The comparison itself, before it judges anything: a test of values that cannot tell
// two 32-bit integers apart would pass codecs that round them.
function checkComparator() {
  check(!same('uint32_t', 16777217, 16777216), 'uint32 16777217 and 16777216 compare unequal');
  check(!same('int32_t', -2147483647, -2147483648), 'int32 -2147483647 and -2147483648 compare unequal');
  check(!same('uint32_t', [1, 4294967295], [1, 4294967294]), 'uint32 arrays differing in the last value compare unequal');
  check(same('uint32_t', 4294967295, 4294967295) && same('int64_t', -5n, -5n), 'equal integers compare equal');
  check(same('float', NaN, NaN) && !same('float', -0, 0), 'floats: NaN equals NaN, -0 is not 0');
  check(same('float', 0.1, Math.fround(0.1)), 'a float compares through float32');
  check(!same('double', 0.1, Math.fround(0.1)), 'a double compares exactly');
}
function show(x) { return JSON.stringify(x, (k, v) => (typeof v === 'bigint' ? v.toString() + 'n' : Number.isNaN(v) ? 'NaN' : v)); }

function compareValues(clazz, want, got, what, extZero) {
  for (const f of clazz.FIELDS) {
    let w = want[f.name];
    if (extZero && f.extension) w = Array.isArray(w) ? w.map(() => zeroOf(f)) : zeroOf(f);
    check(got !== undefined && same(baseType(f.type), w, got[f.name]),
      `${what}: ${f.source} sent ${show(w)} got ${show(got && got[f.name])}`);
  }
}
function zeroOf(f) {
  const t = baseType(f.type);
  return t === 'uint64_t' || t === 'int64_t' ? 0n : t === 'char' ? '' : 0;
}

function runHelper(requests) {
  const input = requests.map(r => JSON.stringify(r)).join('\n') + '\n';
  const res = spawnSync(HELPER, [], { input, maxBuffer: 1 << 28 });
  if (res.status !== 0) throw new Error(`${HELPER} failed: ${res.stderr}`);
  return res.stdout.toString().trim().split('\n').map(l => JSON.parse(l));
}

// node-mavlink's own stream parser over our concatenated frames
async function nodeParse(buffers) {
  const input = new PassThrough();
  const reader = input.pipe(new mavlink.MavLinkPacketSplitter()).pipe(new mavlink.MavLinkPacketParser());
  const packets = [];
  reader.on('data', p => packets.push(p));
  const done = new Promise(resolve => reader.on('end', resolve));
  input.end(Buffer.concat(buffers));
  await done;
  return packets;
}

// ---- the table against node-mavlink's mappings ----
function checkTable(info) {
  for (const m of info.messages) {
    const clazz = REGISTRY[m.msgid];
    check(!!clazz, `node-mavlink knows ${m.name}`);
    if (!clazz) continue;
    check(clazz.MSG_NAME === m.name, `${m.msgid} named ${m.name} / ${clazz.MSG_NAME}`);
    check(clazz.MAGIC_NUMBER === m.crc_extra, `${m.name} CRC_EXTRA ${m.crc_extra} / ${clazz.MAGIC_NUMBER}`);
    check(clazz.PAYLOAD_LENGTH === m.full_len, `${m.name} length ${m.full_len} / ${clazz.PAYLOAD_LENGTH}`);
    const base = clazz.FIELDS.filter(f => !f.extension).reduce((s, f) => s + (f.length || 1) * f.size, 0);
    check(base === m.base_len, `${m.name} base length ${m.base_len} / ${base}`);
    check(clazz.FIELDS.length === m.fields.length, `${m.name} field count`);
    clazz.FIELDS.forEach((f, i) => {
      const ours = m.fields[i] || {};
      check(ours.name === f.source && ours.type === baseType(f.type) &&
            ours.count === (f.length || 1) && ours.extension === !!f.extension,
            `${m.name} field ${i}: ours ${show(ours)}, node ${f.source} ${f.type}[${f.length}] ext=${!!f.extension}`);
    });
  }
}

// A v2 frame with its payload replaced and its CRC recomputed by node-mavlink.
function v2WithPayload(frame, payload, crcExtra) {
  const head = Buffer.from(frame.subarray(0, 10));
  head[1] = payload.length;
  const out = Buffer.concat([head, payload, Buffer.alloc(2)]);
  out.writeUInt16LE(mavlink.x25crc(out, 1, 2, crcExtra), out.length - 2);
  return out;
}

async function main() {
  checkComparator();
  const [info] = runHelper([{ op: 'info' }]);
  checkTable(info);

  // cases: every message, both versions, edge kinds then random samples
  const kinds = ['zero', 'min', 'max', 'nan', 'small'];
  const cases = [];
  for (const m of info.messages) {
    const clazz = REGISTRY[m.msgid];
    if (!clazz) continue;
    for (const version of [1, 2]) {
      for (let i = 0; i < kinds.length + SAMPLES; i++) {
        const kind = i < kinds.length ? kinds[i] : 'random';
        cases.push({ m, clazz, version, kind, values: makeValues(clazz, kind),
          seq: cases.length & 255, sysid: 1 + (rnd32() % 255), compid: rnd32() % 256 });
      }
    }
  }

  // node encodes
  for (const c of cases) {
    const msg = new c.clazz();
    Object.assign(msg, c.values);
    const proto = c.version === 1 ? new mavlink.MavLinkProtocolV1(c.sysid, c.compid)
                                  : new mavlink.MavLinkProtocolV2(c.sysid, c.compid);
    c.nodeFrame = proto.serialize(msg, c.seq);
  }

  // our codec encodes, and decodes node's frames
  const requests = [];
  for (const c of cases) {
    requests.push({ op: 'encode', version: c.version, msg: c.m.name, seq: c.seq, sysid: c.sysid,
                    compid: c.compid, fields: fieldsToJson(c.clazz, c.values) });
    requests.push({ op: 'decode', frame: c.nodeFrame.toString('hex') });
  }
  const responses = runHelper(requests);
  const deviations = {};
  function deviation(key, text) { deviations[key] = deviations[key] || { text, count: 0 }; deviations[key].count++; }

  cases.forEach((c, i) => {
    const enc = responses[2 * i], dec = responses[2 * i + 1];
    const what = `${c.m.name} v${c.version} ${c.kind} #${i}`;
    check(!enc.error, `${what}: our encode: ${enc.error}`);
    c.ourFrame = Buffer.from(enc.frame || '', 'hex');
    // node -> ours
    check(dec.frames && dec.frames.length === 1, `${what}: we decode node's frame (${show(dec.stats)})`);
    if (dec.frames && dec.frames.length === 1) {
      const f = dec.frames[0];
      check(f.msgid === c.m.msgid && f.version === c.version && f.seq === c.seq &&
            f.sysid === c.sysid && f.compid === c.compid, `${what}: header of node's frame`);
      compareValues(c.clazz, c.values, fieldsFromJson(c.clazz, f.fields), `${what} node->ours`, false);
    }
    // bytes
    const ourLen = c.ourFrame[1], nodeLen = c.nodeFrame[1];
    const hasExt = c.m.full_len > c.m.base_len;
    if (c.version === 1) {
      check(ourLen === c.m.base_len, `${what}: our v1 length ${ourLen} is the base length ${c.m.base_len}`);
      if (hasExt && nodeLen !== c.m.base_len) {
        deviation(`v1ext ${c.m.name}`, `node-mavlink v1 ${c.m.name} carries extension fields: ${nodeLen} bytes of payload where the spec sends ${c.m.base_len}`);
        // the base fields are laid out alike: our payload is the start of node's
        const ours = c.ourFrame.subarray(6, 6 + ourLen), nodes = c.nodeFrame.subarray(6, 6 + c.m.base_len);
        check(ours.equals(nodes) && c.ourFrame.subarray(2, 6).equals(c.nodeFrame.subarray(2, 6)),
              `${what}: our v1 header and payload are node's first ${c.m.base_len} payload bytes (ours ${ours.toString('hex')} node ${nodes.toString('hex')})`);
      } else {
        check(c.ourFrame.equals(c.nodeFrame), `${what}: bytes identical (ours ${c.ourFrame.toString('hex')} node ${c.nodeFrame.toString('hex')})`);
      }
    } else {
      check(ourLen >= 1, `${what}: our v2 payload keeps its first byte`);
      if (nodeLen === 0) {
        // the whole frame, both ways: ours is node's with the one zero byte the spec
        // keeps, and node's is ours without it, each CRC recomputed by node-mavlink
        const spec = v2WithPayload(c.nodeFrame, Buffer.from([0]), c.m.crc_extra);
        const back = v2WithPayload(c.ourFrame, Buffer.alloc(0), c.m.crc_extra);
        check(ourLen === 1 && c.ourFrame[10] === 0 && c.ourFrame.equals(spec),
              `${what}: our all-zero v2 frame is node's with one zero byte (ours ${c.ourFrame.toString('hex')} spec ${spec.toString('hex')})`);
        check(back.equals(c.nodeFrame),
              `${what}: node's empty v2 frame is ours without its zero byte (node ${c.nodeFrame.toString('hex')} from ours ${back.toString('hex')})`);
        deviation(`v2empty ${c.m.name}`, `node-mavlink v2 ${c.m.name} all-zero payload truncated to 0 bytes, the spec keeps the first byte`);
      } else {
        check(c.ourFrame.equals(c.nodeFrame), `${what}: bytes identical (ours ${c.ourFrame.toString('hex')} node ${c.nodeFrame.toString('hex')})`);
      }
    }
  });

  // ours -> node, through node-mavlink's stream parser, all frames back to back
  const packets = await nodeParse(cases.map(c => c.ourFrame));
  check(packets.length === cases.length, `node-mavlink parsed ${packets.length} of our ${cases.length} frames`);
  cases.forEach((c, i) => {
    const p = packets[i];
    const what = `${c.m.name} v${c.version} ${c.kind} #${i} ours->node`;
    if (!p) { check(false, `${what}: missing`); return; }
    check(p.header.msgid === c.m.msgid && p.header.seq === c.seq && p.header.sysid === c.sysid &&
          p.header.compid === c.compid && p.protocol.constructor.START_BYTE === (c.version === 1 ? 0xfe : 0xfd),
          `${what}: header`);
    const data = p.protocol.data(p.payload, REGISTRY[p.header.msgid]);
    compareValues(c.clazz, c.values, data, what, c.version === 1); // v1 carries no extensions
  });

  // node-mavlink's signed v2 frames: we skip each one whole (CRC checked, 13 signature
  // bytes consumed) and deliver the unsigned frame right behind it
  const key = mavlink.MavLinkPacketSignature.key('hilbench interop');
  const signedReqs = [];
  const v2cases = cases.filter(c => c.version === 2 && c.kind === 'random');
  const signedCases = info.messages.map(m => v2cases.find(c => c.m.msgid === m.msgid)).filter(Boolean);
  for (const c of signedCases) {
    const proto = new mavlink.MavLinkProtocolV2(c.sysid, c.compid, mavlink.MavLinkProtocolV2.IFLAG_SIGNED);
    const msg = new c.clazz();
    Object.assign(msg, c.values);
    const signed = proto.sign(proto.serialize(msg, c.seq), 1, key);
    signedReqs.push({ op: 'decode', frame: Buffer.concat([signed, c.nodeFrame]).toString('hex') });
  }
  runHelper(signedReqs).forEach((r, i) => {
    const c = signedCases[i];
    check(r.stats && r.stats.signed_frames === 1 && r.frames.length === 1 && r.frames[0].seq === c.seq &&
          r.stats.crc_errors === 0 && r.stats.garbage_bytes === 0,
          `${c.m.name}: node-signed frame skipped whole, next frame delivered (${show(r.stats)})`);
  });

  // every node frame back to back, with bytes of noise (no magic) between some of them:
  // one parser must deliver all of them, in order
  const pieces = [];
  for (const c of cases) {
    pieces.push(c.nodeFrame);
    if (rnd32() % 4 === 0) pieces.push(Buffer.from([rnd32() % 0xfd, rnd32() % 0xfd, rnd32() % 0xfd]));
  }
  const [whole] = runHelper([{ op: 'decode', frame: Buffer.concat(pieces).toString('hex') }]);
  check(whole.frames && whole.frames.length === cases.length &&
        whole.frames.every((f, i) => f.msgid === cases[i].m.msgid && f.seq === cases[i].seq),
        `one stream of all ${cases.length} node frames: delivered ${whole.frames && whole.frames.length} (${show(whole.stats)})`);
  console.log(`interop: ${signedCases.length} node-signed frames skipped; one stream of ${cases.length} node frames ` +
              `with noise: ${whole.frames.length} delivered, ${whole.stats.garbage_bytes} noise bytes skipped`);

  const nMsgs = info.messages.length;
  console.log(`interop: ${nMsgs} messages x v1/v2 x ${kinds.length + SAMPLES} value sets = ${cases.length} cases, both directions`);
  for (const d of Object.values(deviations))
    console.log(`deviation (accepted, values still checked both ways): ${d.text} [${d.count} cases]`);
  for (const f of failures) console.log('FAIL ' + f);
  console.log(`${passed} passed, ${failed} failed`);
  process.exit(failed ? 1 : 0);
}

main().catch(e => { console.log('FAIL ' + (e.stack || e)); console.log(`${passed} passed, ${failed + 1} failed`); process.exit(1); });
