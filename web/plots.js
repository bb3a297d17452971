// plots.js — uPlot charts for a run: attitude against setpoint, altitude, motor PWM and
// speed, link latency and rate. Data comes columnar ({t_s: [...], roll_rad: [...]}) from
// /samples or from the live stream; angles are shown in degrees, every axis says its
// unit, and motors are labelled by their position on the airframe.
import uPlot from '/vendor/uPlot.esm.js';
import { h, motorLabel } from './util.js';

export const palette = ['#1f5fae', '#d1495b', '#2a9d5c', '#e09f1f', '#7b4bb7', '#00798c',
  '#8d6e63', '#c2185b'];

const deg = v => (v === null || v === undefined ? null : v * 180 / Math.PI);
const same = v => (v === undefined ? null : v);

// A lockstep run on board none steps as fast as the host can: its steps per wall-clock
// second say nothing about the run (and there is no link, so no latency either), so
// that plot is left out for it.
export function showsStepRate(run) {
  return !(run.board === 'none' && run.mode === 'lockstep');
}

// Each group is one chart; each series takes a field and an optional transform.
// stepRate false: no link latency / step rate chart.
export function runGroups(airframe, { stepRate = true } = {}) {
  const motors = [1, 2, 3, 4];
  return [
    {
      id: 'attitude', title: 'Attitude vs setpoint (dashed)', unit: 'angle (°)', series: [
        { field: 'roll_rad', label: 'roll', color: palette[0], f: deg },
        { field: 'sp_roll_rad', label: 'roll setpoint', color: palette[0], f: deg, dash: [6, 4] },
        { field: 'pitch_rad', label: 'pitch', color: palette[1], f: deg },
        { field: 'sp_pitch_rad', label: 'pitch setpoint', color: palette[1], f: deg, dash: [6, 4] },
        { field: 'yaw_rad', label: 'yaw', color: palette[2], f: deg },
        { field: 'sp_yaw_rad', label: 'yaw setpoint', color: palette[2], f: deg, dash: [6, 4] },
      ],
    },
    {
      id: 'altitude', title: 'Altitude', unit: 'altitude (m)', series: [
        { field: 'alt_m', label: 'altitude', color: palette[0] },
        { field: 'sp_alt_m', label: 'setpoint', color: palette[3], dash: [6, 4] },
      ],
    },
    {
      id: 'pwm', title: 'Motor PWM', unit: 'pulse width (µs)',
      series: motors.map(n => ({ field: `pwm${n}_us`, label: motorLabel(airframe, n), color: palette[n - 1] })),
    },
    {
      id: 'rpm', title: 'Motor speed', unit: 'speed (rpm)',
      series: motors.map(n => ({ field: `rpm${n}`, label: motorLabel(airframe, n), color: palette[n - 1] })),
    },
    {
      id: 'link', title: 'Link latency and step rate', unit: 'latency (ms)', unit2: 'steps/s (wall clock)', series: [
        { field: 'latency_ms', label: 'latency (ms)', color: palette[4] },
        { field: 'link_rate_hz', label: 'steps/s (wall clock)', color: palette[5], scale: 'hz' },
      ],
    },
  ].filter(g => stepRate || g.id !== 'link');
}

export const runFields = ['t_s', 'roll_rad', 'pitch_rad', 'yaw_rad', 'sp_roll_rad', 'sp_pitch_rad',
  'sp_yaw_rad', 'alt_m', 'sp_alt_m', 'pwm1_us', 'pwm2_us', 'pwm3_us', 'pwm4_us', 'rpm1', 'rpm2',
  'rpm3', 'rpm4', 'latency_ms', 'wall_s'];

// Steps per wall-clock second, from simulated time and wall time (a sliding window).
export function addLinkRate(cols, rateHz) {
  const t = cols.t_s || [], w = cols.wall_s || [];
  const out = new Array(t.length).fill(null);
  const span = 5;
  for (let i = span; i < t.length; i++) {
    const dw = w[i] - w[i - span], dt = t[i] - t[i - span];
    if (w[i] !== null && w[i - span] !== null && dw > 1e-6) out[i] = (dt * rateHz) / dw;
  }
  cols.link_rate_hz = out;
  return cols;
}

function hasData(arr) {
  return Array.isArray(arr) && arr.some(v => v !== null && v !== undefined && Number.isFinite(v));
}

function sizeOf(el) {
  const w = Math.max(260, Math.floor(el.clientWidth || 600));
  return { width: w, height: w < 500 ? 200 : 240 };
}

// 1500 -> "1.5k", 2000000 -> "2M": short tick labels for wide ranges.
function si(v) {
  const a = Math.abs(v);
  if (a >= 1e6) return `${+(v / 1e6).toFixed(1)}M`;
  if (a >= 1e4) return `${+(v / 1e3).toFixed(1)}k`;
  return String(+v.toFixed(3));
}

// uPlot's own y range, but never narrower than a ten-thousandth of the values' size
// (and 1e-6): at a run's start a series can differ from its constant setpoint by 1e-8
// (altitude 1 m), and uPlot's tick loop cannot step through so narrow a range around
// 1 (it threw "Invalid array length" and left the chart blank).
function yRange(u, min, max) {
  if (min == null || max == null || !Number.isFinite(min) || !Number.isFinite(max)) return [min, max];
  const need = Math.max(Math.abs(min), Math.abs(max)) * 1e-4 || 1e-6;
  if (max - min < need) {
    const mid = (min + max) / 2;
    min = mid - need / 2;
    max = mid + need / 2;
  }
  return uPlot.rangeNum(min, max, 0.1, true);
}

// The decimals a tick step needs (0.0005 -> 4, 2.5 -> 1, 50 -> 0): uPlot's own labels
// stop at 3, so a narrow range around 1 m read "1.002, 1.002, 1.001, 1.001".
function stepDecimals(incr) {
  if (!(incr > 0) || !Number.isFinite(incr)) return 3;
  const [mant, exp] = (+incr.toPrecision(6)).toExponential().split('e');
  const frac = mant.includes('.') ? mant.split('.')[1].length : 0;
  return Math.min(10, Math.max(0, frac - Number(exp)));
}

function tickLabels(u, ticks, axisIdx, space, incr) {
  const d = stepDecimals(incr);
  return ticks.map(v => (v == null ? '' : Math.abs(v) >= 1e4 ? si(v) : v.toFixed(d)));
}

function axisFor(label, side = 3, scale) {
  return { label, side, scale, labelSize: 18, size: 56, stroke: 'currentColor', values: tickLabels,
    grid: { stroke: 'rgba(128,128,128,.15)' }, ticks: { stroke: 'rgba(128,128,128,.3)' } };
}

// One chart in a card; redraws itself on resize.
export class Chart {
  constructor(parent, title, seriesDefs, units) {
    this.defs = seriesDefs;
    this.units = units;
    this.card = h('div', { class: 'card plot', dataset: { plot: title } }, h('h2', {}, title));
    this.body = h('div', { class: 'plot-body' });
    this.card.append(this.body);
    this.body.append(h('div', { class: 'empty' }, 'waiting for samples…'));
    parent.append(this.card);
    this.u = null;
    this.ro = new ResizeObserver(() => this.u && this.u.setSize(sizeOf(this.body)));
    this.ro.observe(this.body);
  }

  // x: array; ys: arrays in defs order (already transformed).
  draw(x, ys) {
    const keep = this.defs.map((d, i) => hasData(ys[i]));
    if (!x.length || !keep.some(Boolean)) {
      if (this.u) { this.u.destroy(); this.u = null; }
      this.body.replaceChildren(h('div', { class: 'empty' }, 'no data for this plot'));
      return;
    }
    const defs = this.defs.filter((_, i) => keep[i]);
    const data = [x, ...ys.filter((_, i) => keep[i])];
    const sig = defs.map(d => d.label).join('|');
    if (this.u && this.sig === sig) { this.u.setData(data); return; }
    if (this.u) this.u.destroy();
    this.body.replaceChildren();
    this.sig = sig;
    const scales = { x: { time: false }, y: { range: yRange } };
    const axes = [axisFor('t (s)', 2, 'x'), axisFor(this.units[0], 3, 'y')];
    if (defs.some(d => d.scale === 'hz')) {
      scales.hz = { range: yRange };
      axes.push({ ...axisFor(this.units[1], 1, 'hz'), size: 64, grid: { show: false },
        values: (u, ticks) => ticks.map(si) });
    }
    const opts = {
      ...sizeOf(this.body),
      scales,
      axes,
      cursor: { drag: { x: true, y: false } },
      legend: { live: true },
      series: [{ label: 't (s)', value: (u, v) => (v == null ? '—' : v.toFixed(3)) },
        ...defs.map(d => ({ label: d.label, stroke: d.color, width: 1.6, dash: d.dash,
          scale: d.scale || 'y', spanGaps: false,
          value: (u, v) => (v == null ? '—' : Math.abs(v) >= 100 ? v.toFixed(0) : v.toFixed(3)) }))],
    };
    this.u = new uPlot(opts, data, this.body);
  }

  destroy() { this.ro.disconnect(); if (this.u) this.u.destroy(); this.card.remove(); }
}

// The run plots, fed columnar data.
export class RunPlots {
  constructor(container, airframe, rateHz, options = {}) {
    this.rateHz = rateHz;
    this.groups = runGroups(airframe, options);
    this.charts = this.groups.map(g => new Chart(container, g.title, g.series, [g.unit, g.unit2]));
  }

  draw(cols) {
    addLinkRate(cols, this.rateHz);
    const x = cols.t_s || [];
    this.groups.forEach((g, i) => {
      this.charts[i].draw(x, g.series.map(s => (cols[s.field] || []).map(s.f || same)));
    });
  }

  destroy() { this.charts.forEach(c => c.destroy()); }
}

// "#3 step-roll on none, step_deg=5": what tells overlaid runs apart.
export function runLabel(r) {
  const params = Object.entries(r.params || {}).map(([k, v]) => `${k}=${v}`).join(' ');
  return `#${r.id} ${r.scenario} on ${r.board}${params ? ', ' + params : ''}`;
}

// Several runs overlaid: one chart per variable, one series per run, on a joined x.
export function drawCompare(container, runs, variables) {
  const charts = [];
  for (const v of variables) {
    const defs = runs.map((r, i) => ({ label: runLabel(r), color: palette[i % palette.length] }));
    const chart = new Chart(container, v.title, defs, [v.unit]);
    const tables = runs.map(r => [r.cols.t_s || [], (r.cols[v.field] || []).map(v.f || same)]);
    const joined = tables.length ? uPlot.join(tables) : [[]];
    chart.draw(joined[0], joined.slice(1));
    charts.push(chart);
  }
  return charts;
}

export const compareVariables = [
  { field: 'roll_rad', title: 'Roll', unit: 'roll (°)', f: deg },
  { field: 'pitch_rad', title: 'Pitch', unit: 'pitch (°)', f: deg },
  { field: 'yaw_rad', title: 'Yaw', unit: 'yaw (°)', f: deg },
  { field: 'alt_m', title: 'Altitude', unit: 'altitude (m)' },
  { field: 'pwm1_us', title: 'Motor 1 PWM', unit: 'pulse width (µs)' },
  { field: 'rpm1', title: 'Motor 1 speed', unit: 'speed (rpm)' },
  { field: 'latency_ms', title: 'Link latency', unit: 'latency (ms)' },
];
