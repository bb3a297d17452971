// util.js — small DOM and formatting helpers shared by the views. Text is always set
// as text (never parsed as HTML), so names and reasons from the server cannot inject
// markup.

export function h(tag, attrs = {}, ...children) {
  const el = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) {
    if (v === undefined || v === null || v === false) continue;
    if (k === 'class') el.className = v;
    else if (k.startsWith('on') && typeof v === 'function') el.addEventListener(k.slice(2), v);
    else if (k === 'dataset') Object.assign(el.dataset, v);
    else if (v === true) el.setAttribute(k, '');
    else el.setAttribute(k, String(v));
  }
  for (const c of children.flat(Infinity)) {
    if (c === undefined || c === null || c === false) continue;
    el.append(c instanceof Node ? c : document.createTextNode(String(c)));
  }
  return el;
}

export function badge(status) {
  return h('span', { class: `badge ${status}`, 'data-status': status }, status);
}

// Numbers as a student reads them: whole numbers as they are; from 1 up, `digits`
// decimals; below 1, `digits` significant digits (0.00123, not 0.001 or 1.23e-3);
// only below 1e-4 (or a fraction of a million and more) a power of ten, written out
// ("1.2 × 10⁻⁵").
const SUPERSCRIPT = { '-': '⁻', 0: '⁰', 1: '¹', 2: '²', 3: '³', 4: '⁴', 5: '⁵', 6: '⁶', 7: '⁷', 8: '⁸', 9: '⁹' };
const trimZeros = s => (s.includes('.') ? s.replace(/\.?0+$/, '') : s);
function powerOfTen(x, digits) {
  const [mant, exp] = x.toExponential(Math.max(1, digits - 1)).split('e');
  const e = String(Number(exp)).replace(/[-0-9]/g, c => SUPERSCRIPT[c]);
  return `${trimZeros(mant)}\u202f×\u202f10${e}`; // narrow no-break spaces: never split
}
export function fmtNum(x, digits = 3) {
  if (x === null || x === undefined || Number.isNaN(x)) return '—';
  if (typeof x !== 'number') return String(x);
  if (Number.isInteger(x)) return String(x);
  if (!Number.isFinite(x)) return x > 0 ? '∞' : '−∞';
  const a = Math.abs(x);
  if (a < 1e-4 || a >= 1e9) return powerOfTen(x, digits);
  if (a < 1) return trimZeros(x.toPrecision(digits));
  return trimZeros(x.toFixed(digits));
}

export function fmtTime(iso) {
  if (!iso) return '—';
  const d = new Date(iso);
  if (Number.isNaN(d.getTime())) return iso;
  return d.toLocaleString(undefined, { dateStyle: 'medium', timeStyle: 'short' });
}

export function ordinal(n) {
  const s = ['th', 'st', 'nd', 'rd'], v = n % 100;
  return n + (s[(v - 20) % 10] || s[v] || s[0]);
}

// Units of the run metrics (DESIGN.md), for tables.
export const metricUnits = {
  rise_time_s: 's', overshoot_pct: '%', settling_time_s: 's', steady_state_error: '',
  step_error: '', rms_error: '', link_rate_hz: 'Hz', frames_sent: '', frames_received: '', frames_lost: '',
  crc_errors: '', held_steps: '', latency_p50_ms: 'ms', latency_p99_ms: 'ms',
  jitter_p99_us: 'µs', deadline_misses: '', wall_s: 's',
};

const suffixUnits = { s: 's', pct: '%', hz: 'Hz', ms: 'ms', us: 'µs' };

// rms_error, steady_state_error and step_error are in the unit of what the scenario
// tracks (the server's metric column): metres, radians or rpm. Shown with it, and an
// angle in degrees too, as the plots draw it; filters take the stored unit.
const trackedUnit = {
  hover: 'm', 'step-alt': 'm', 'step-roll': 'rad', 'step-pitch': 'rad', 'step-yaw': 'rad',
  'motor-step': 'rpm',
};
const errorMetrics = new Set(['rms_error', 'steady_state_error', 'step_error']);

export function metricText(name, v, scenario, digits = 4) {
  const text = fmtNum(v, digits);
  const unit = errorMetrics.has(name) && typeof v === 'number' ? trackedUnit[scenario] : null;
  if (!unit) return text;
  return unit === 'rad' ? `${text} rad (${fmtNum(v * 180 / Math.PI, 3)}°)` : `${text} ${unit}`;
}

export function metricLabel(name) {
  const m = /_(s|pct|hz|ms|us)$/.exec(name);
  const unit = metricUnits[name] ?? (m ? suffixUnits[m[1]] : '');
  const base = name.replace(/_(s|pct|hz|ms|us)$/, '').replace(/_/g, ' ');
  return unit ? `${base} (${unit})` : base;
}

// The control metrics first, then the link's, then anything else by name.
export function metricOrder(a, b) {
  const order = Object.keys(metricUnits);
  const ia = order.indexOf(a), ib = order.indexOf(b);
  return (ia < 0 ? 99 : ia) - (ib < 0 ? 99 : ib) || a.localeCompare(b);
}

const dialog = () => document.getElementById('confirm');
export function confirmDialog(text, okLabel = 'OK') {
  const d = dialog();
  document.getElementById('confirm-text').textContent = text;
  document.getElementById('confirm-ok').textContent = okLabel;
  return new Promise(resolve => {
    d.addEventListener('close', () => resolve(d.returnValue === 'ok'), { once: true });
    d.returnValue = 'cancel';
    d.showModal();
  });
}

// The inputs among `inputs` the browser could not read (validity.badInput: "3e", "-",
// half a date): their value reads '' and a form would silently leave them out, so the
// caller refuses with this message ("Duration (s): not a number") instead. null: all read.
export function unreadable(inputs) {
  const bad = [...inputs].filter(el => el.validity && el.validity.badInput);
  if (!bad.length) return null;
  const name = el => (el.labels && el.labels[0] ? el.labels[0].textContent.trim() : el.name || el.id);
  const what = el => (el.type === 'date' ? 'not a complete date' : 'not a number');
  return { inputs: bad, message: `${bad.map(el => `${name(el)}: ${what(el)}`).join('; ')}. Nothing was sent: correct ${bad.length > 1 ? 'them' : 'it'} first.` };
}

// An error the server's absence caused (api.js marks it `unreachable`) is marked too:
// health.js takes such notes away as soon as the server answers again.
export function errorBox(err, detail) {
  return h('div', { class: `alert error${err && err.unreachable ? ' unreachable' : ''}`, role: 'alert' },
    h('span', { class: 'msg' }, err.message || String(err)), detail ? h('div', { class: 'detail muted' }, detail) : null);
}

// Whether a run had sensor noise: its provenance says (sensor_noise); true, false, or
// undefined when the run does not say (an older store).
export function sensorNoise(run) {
  const v = run?.noise ?? run?.provenance?.sensor_noise;
  return typeof v === 'boolean' ? v : undefined;
}
export function noiseText(run) {
  const v = sensorNoise(run);
  return v === undefined ? '—' : v ? 'on' : 'off';
}
export const modeText = mode => (mode === 'realtime' ? 'real time' : mode || '—');

export function motorLabel(airframe, n) {
  const m = airframe && airframe.motors && airframe.motors.find(x => x.n === n);
  return m ? `M${n} ${m.position} (${m.spin.toUpperCase()})` : `M${n}`;
}

// When a stored event happened, always as the clock time it was stored at, in the
// student's time zone (the same column for status changes, set-up and the board's
// messages); an event that happened during the flight also says its run time, as its
// own part of the line ("t = 1.25 s").
export function eventClock(ev) {
  const d = new Date(ev.at);
  return Number.isNaN(d.getTime()) ? '—' : d.toLocaleTimeString(undefined, { hour12: false });
}

// The server's messages speak to the command line ("use --rate 139 or less"): on the
// page they name the Start form's field instead.
export function pageWords(message) {
  return String(message ?? '').replace(/\buse --rate (\d+(?:\.\d+)?) or less\b/g,
    'set “Rate (steps/s)” to $1 or less on the Start form');
}

// A run's events {at, t_s, kind, message} as a compact list: clock time, kind, message.
export function eventItem(ev) {
  const kind = ev.kind || 'event';
  const runT = Number.isFinite(ev.t_s) ? `t = ${ev.t_s.toFixed(2)} s` : null;
  return h('li', { class: kind, 'data-kind': kind,
    title: [ev.at, runT && `run time ${runT}`].filter(Boolean).join(' · ') || undefined },
  h('span', { class: 'when' }, eventClock(ev)), h('span', { class: 'kind' }, kind),
  h('span', { class: 'msg' }, runT ? h('span', { class: 'run-t', title: 'run time' }, runT) : null, pageWords(ev.message)));
}

// A long list shows its first and last events (the last says how the run ended) with a
// button for the ones between; a short one shows them all.
const EVENTS_SHOWN = 12, EVENTS_HEAD = 6, EVENTS_TAIL = 5;
export function eventList(events, id) {
  const ul = h('ul', { class: 'events', id });
  if (events.length <= EVENTS_SHOWN) {
    ul.append(...events.map(eventItem));
    return ul;
  }
  const hidden = events.length - EVENTS_HEAD - EVENTS_TAIL;
  const more = h('button', { class: 'btn small', type: 'button', id: id ? `${id}-all` : undefined },
    `Show all ${events.length} events (${hidden} more)`);
  const fold = h('li', { class: 'fold' }, more);
  more.addEventListener('click', () => {
    fold.replaceWith(...events.slice(EVENTS_HEAD, EVENTS_HEAD + hidden).map(eventItem));
  });
  ul.append(...events.slice(0, EVENTS_HEAD).map(eventItem), fold, ...events.slice(-EVENTS_TAIL).map(eventItem));
  return ul;
}

// A line above a table's scrolling wrapper (.table-wrap) that says, while columns are
// hidden to the right (a phone), that the table scrolls sideways. Returns the line, to
// place above the wrapper, with update() (call once the table is drawn) and
// disconnect() (when the view goes).
export function scrollHint(wrap, id) {
  const el = h('p', { class: 'muted scroll-hint', id, hidden: true },
    'More columns to the right: scroll the table sideways →');
  const update = () => { el.hidden = wrap.scrollWidth - wrap.clientWidth - wrap.scrollLeft <= 2; };
  wrap.addEventListener('scroll', update, { passive: true });
  const resized = new ResizeObserver(update);
  resized.observe(wrap);
  return { el, update, disconnect: () => resized.disconnect() };
}
