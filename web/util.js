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

export function fmtNum(x, digits = 3) {
  if (x === null || x === undefined || Number.isNaN(x)) return '—';
  if (typeof x !== 'number') return String(x);
  if (Number.isInteger(x)) return String(x);
  const a = Math.abs(x);
  if (a !== 0 && (a < 1e-3 || a >= 1e6)) return x.toExponential(2);
  return x.toFixed(digits).replace(/\.?0+$/, '');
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

export function errorBox(err) {
  return h('div', { class: 'alert error', role: 'alert' }, err.message || String(err));
}

export function motorLabel(airframe, n) {
  const m = airframe && airframe.motors && airframe.motors.find(x => x.n === n);
  return m ? `M${n} ${m.position} (${m.spin.toUpperCase()})` : `M${n}`;
}

// When a stored event happened: its run time (t = 1.25 s) when it has one, else the
// clock time it was stored at (status changes, set-up), in the student's time zone.
export function eventWhen(ev) {
  if (Number.isFinite(ev.t_s)) return `t = ${ev.t_s.toFixed(2)} s`;
  const d = new Date(ev.at);
  return Number.isNaN(d.getTime()) ? 'set-up' : d.toLocaleTimeString(undefined, { hour12: false });
}

// A run's events {at, t_s, kind, message} as a compact list: time, kind, message.
export function eventItem(ev) {
  const kind = ev.kind || 'event';
  return h('li', { class: kind, 'data-kind': kind, title: ev.at || undefined },
    h('span', { class: 'when' }, eventWhen(ev)), h('span', { class: 'kind' }, kind),
    h('span', { class: 'msg' }, ev.message || ''));
}

export function eventList(events, id) {
  return h('ul', { class: 'events', id }, events.map(eventItem));
}
