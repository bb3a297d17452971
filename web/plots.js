// plots.js — uPlot charts for a run: attitude against setpoint, altitude, motor PWM and
// speed, link latency and rate. Data comes columnar ({t_s: [...], roll_rad: [...]}) from
// /samples or from the live stream; angles are shown in degrees, every axis says its
// unit, and motors are labelled by their position on the airframe.
import uPlot from '/vendor/uPlot.esm.js';
import { h, motorLabel, fmtNum, sensorNoise } from './util.js';

export const palette = ['#1f5fae', '#d1495b', '#2a9d5c', '#e09f1f', '#7b4bb7', '#00798c',
  '#8d6e63', '#c2185b'];

const deg = v => (v === null || v === undefined ? null : v * 180 / Math.PI);
const same = v => (v === undefined ? null : v);

// Yaw in degrees made continuous: each value moved by whole turns to within 180° of the
// value before it (gaps skipped), so that a yaw crossing ±180° is drawn going on (180.6°)
// rather than jumping a full turn down and back. The first value stays in ±180°, so a
// yaw and its setpoint, each unwrapped alike, stay on the same turn.
export function unwrapDeg(values) {
  const out = new Array(values.length);
  let prev = null;
  for (let i = 0; i < values.length; i++) {
    let v = values[i];
    if (v === null || v === undefined || !Number.isFinite(v)) { out[i] = v ?? null; continue; }
    if (prev !== null) v -= 360 * Math.round((v - prev) / 360);
    out[i] = v;
    prev = v;
  }
  return out;
}
const yawDeg = values => unwrapDeg(values.map(deg));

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
      id: 'attitude', title: 'Attitude vs setpoint (dashed)', unit: 'angle (°; yaw unwrapped)', series: [
        { field: 'roll_rad', label: 'roll', color: palette[0], f: deg },
        { field: 'sp_roll_rad', label: 'roll setpoint', color: palette[0], f: deg, dash: [6, 4] },
        { field: 'pitch_rad', label: 'pitch', color: palette[1], f: deg },
        { field: 'sp_pitch_rad', label: 'pitch setpoint', color: palette[1], f: deg, dash: [6, 4] },
        { field: 'yaw_rad', label: 'yaw', color: palette[2], all: yawDeg },
        { field: 'sp_yaw_rad', label: 'yaw setpoint', color: palette[2], all: yawDeg, dash: [6, 4] },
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

// uPlot's own y range, but never narrower than the values can be labelled by: a
// series (nearly) constant to within a thousandth of its size (or a thousandth of its
// unit near 0) is shown as flat over ±1 % of its value (±1 of its unit around 0). A
// motor test's attitude is exactly 0; a run's first rows hold altitude 1 m against its
// 1 m setpoint, 1e-8 apart, where uPlot's tick loop could not step at all ("Invalid
// array length") and a narrower floor gave labels like -0.00000050.
export function yRange(u, min, max) {
  if (min == null || max == null || !Number.isFinite(min) || !Number.isFinite(max)) return [min, max];
  const size = Math.max(Math.abs(min), Math.abs(max));
  if (max - min < Math.max(size * 2e-3, 1e-3)) {
    const mid = (min + max) / 2;
    const half = size < 1e-3 ? 1 : Math.max(size * 0.01, 1e-3);
    min = mid - half;
    max = mid + half;
  }
  return uPlot.rangeNum(min, max, 0.1, true);
}

// The decimals a tick step needs (0.0005 -> 4, 2.5 -> 1, 50 -> 0): uPlot's own labels
// stop at 3, so a narrow range around 1 m read "1.002, 1.002, 1.001, 1.001".
function stepDecimals(incr) {
  if (!(incr > 0) || !Number.isFinite(incr)) return 3;
  const [mant, exp] = (+incr.toPrecision(6)).toExponential().split('e');
  const frac = mant.includes('.') ? mant.split('.')[1].length : 0;
  return Math.max(0, frac - Number(exp));
}

// Tick labels a few characters wide (yRange keeps a range at least a thousandth of
// its values wide, so about 4 significant digits tell the ticks apart); a step finer
// than 0.0001 would be written in 4 significant digits rather than in a dozen places.
export function tickLabels(u, ticks, axisIdx, space, incr) {
  const d = stepDecimals(incr);
  return ticks.map(v => {
    if (v == null) return '';
    if (Math.abs(v) >= 1e4) return si(v);
    if (d <= 4) return v.toFixed(d);
    return String(+v.toPrecision(4));
  });
}

// The plot's ink as the page's CSS says it (dark on light, light in dark mode): a canvas
// cannot draw in 'currentColor', so the colour is read from the element and given to
// uPlot; grid and ticks are the same ink, faint.
function inkOf(el) {
  const c = getComputedStyle(el).color || 'rgb(27, 36, 48)';
  const m = /rgba?\(([\d.]+)[ ,]+([\d.]+)[ ,]+([\d.]+)/.exec(c);
  const rgb = m ? `${m[1]}, ${m[2]}, ${m[3]}` : '27, 36, 48';
  return { stroke: `rgb(${rgb})`, grid: `rgba(${rgb}, .14)`, ticks: `rgba(${rgb}, .35)` };
}

// A vertical axis as wide as its widest tick label (measured in the axis' font) plus
// its ticks and gap, so that its title never overlaps labels like "-150.5" or
// "1.0005"; the x axis keeps a fixed height.
export function axisSize(u, values, axisIdx, cycleNum) {
  const axis = u.axes[axisIdx];
  if (cycleNum > 1) return axis._size; // settled: uPlot asks again while it converges
  let size = (axis.ticks?.size ?? 10) + (axis.gap ?? 5);
  const longest = (values || []).reduce((a, v) => (String(v).length > a.length ? String(v) : a), '');
  if (longest) {
    u.ctx.font = axis.font?.[0] || '12px system-ui, sans-serif';
    size += u.ctx.measureText(longest).width / (window.devicePixelRatio || 1);
  }
  return Math.max(40, Math.ceil(size) + 2);
}

function axisFor(ink, label, side = 3, scale) {
  return { label, side, scale, labelSize: 18, size: side === 2 ? 56 : axisSize, stroke: ink.stroke, values: tickLabels,
    grid: { stroke: ink.grid }, ticks: { stroke: ink.ticks } };
}

// The charts drawn now: redrawn in the new ink when the system's light / dark changes.
const liveCharts = new Set();
const darkQuery = window.matchMedia ? window.matchMedia('(prefers-color-scheme: dark)') : null;
if (darkQuery) darkQuery.addEventListener('change', () => { for (const c of liveCharts) c.rebuild(); });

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
    this.last = null;
    liveCharts.add(this);
    this.ro = new ResizeObserver(() => this.u && this.u.setSize(sizeOf(this.body)));
    this.ro.observe(this.body);
  }

  // x: array; ys: arrays in defs order (already transformed).
  draw(x, ys) {
    this.last = [x, ys];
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
    const ink = inkOf(this.body);
    const axes = [axisFor(ink, 't (s)', 2, 'x'), axisFor(ink, this.units[0], 3, 'y')];
    if (defs.some(d => d.scale === 'hz')) {
      scales.hz = { range: yRange };
      axes.push({ ...axisFor(ink, this.units[1], 1, 'hz'), grid: { show: false },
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
          value: (u, v) => (v == null ? '—' : Math.abs(v) >= 100 ? v.toFixed(0) : fmtNum(v, 3)) }))],
    };
    this.u = new uPlot(opts, data, this.body);
  }

  // Drawn anew from its last data (the ink changed: light / dark).
  rebuild() {
    if (!this.card.isConnected) { liveCharts.delete(this); return; } // its view has gone
    if (!this.last) return;
    if (this.u) { this.u.destroy(); this.u = null; }
    this.sig = null;
    this.draw(...this.last);
  }

  destroy() { liveCharts.delete(this); this.ro.disconnect(); if (this.u) this.u.destroy(); this.card.remove(); }
}

// A series' values from its column: `all` takes the whole column (yaw unwrapping looks
// at the values before), `f` one value at a time.
function seriesValues(col, s) {
  return s.all ? s.all(col) : col.map(s.f || same);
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
      this.charts[i].draw(x, g.series.map(s => seriesValues(cols[s.field] || [], s)));
    });
  }

  destroy() { this.charts.forEach(c => c.destroy()); }
}

// "#3 step-roll on none, paper, real time, noise off, step_deg=5": what tells overlaid
// runs apart (the mode only when it is real time, the noise only when it is off: the
// defaults are left out to keep the legend short).
export function runLabel(r) {
  const params = Object.entries(r.params || {}).map(([k, v]) => `${k}=${v}`).join(' ');
  return `#${r.id} ${r.scenario} on ${r.board}${r.airframe ? `, ${r.airframe}` : ''}` +
    `${r.mode === 'realtime' ? ', real time' : ''}${sensorNoise(r) === false ? ', noise off' : ''}${params ? ', ' + params : ''}`;
}

// Where motor n sits on each run's airframe, when the runs do not all agree: a note
// for its chart ("motor 1 is not in the same place: #3 paper rear-left, #5 x525
// front-right"), or null.
export function motorMismatch(runs, n) {
  const where = runs.map(r => r.frame?.motors?.find(m => m.n === n));
  const key = m => (m ? `${m.position}/${m.spin}` : '?');
  if (new Set(where.map(key)).size <= 1) return null;
  return `Motor ${n} is not in the same place on these airframes: ` +
    runs.map((r, i) => `#${r.id} ${r.airframe}: ${where[i] ? `${where[i].position} (${where[i].spin.toUpperCase()})` : 'unknown'}`).join(', ') +
    '. The traces compare the same output number, not the same arm.';
}

// Several runs overlaid: one chart per variable, one series per run, on a joined x. A
// motor's series also name the motor's place on that run's airframe.
export function drawCompare(container, runs, variables) {
  const charts = [];
  for (const v of variables) {
    const defs = runs.map((r, i) => ({
      label: v.motor ? `${runLabel(r)} · ${motorLabel(r.frame, v.motor)}` : runLabel(r),
      color: palette[i % palette.length] }));
    const chart = new Chart(container, v.title, defs, [v.unit]);
    const note = v.motor ? motorMismatch(runs, v.motor) : null;
    if (note) chart.card.insertBefore(h('p', { class: 'alert warn motor-mismatch' }, note), chart.body);
    const tables = runs.map(r => [r.cols.t_s || [], seriesValues(r.cols[v.field] || [], v)]);
    const joined = tables.length ? uPlot.join(tables) : [[]];
    chart.draw(joined[0], joined.slice(1));
    charts.push(chart);
  }
  return charts;
}

const attitudeVariables = [
  { field: 'roll_rad', title: 'Roll', unit: 'roll (°)', f: deg },
  { field: 'pitch_rad', title: 'Pitch', unit: 'pitch (°)', f: deg },
  { field: 'yaw_rad', title: 'Yaw', unit: 'yaw (°, unwrapped)', all: yawDeg },
  { field: 'alt_m', title: 'Altitude', unit: 'altitude (m)' },
];

// The motor a motor-step run steps: its `motor` parameter, else the scenario's default.
function steppedMotor(run, scenarios) {
  const def = scenarios?.find(s => s.name === run.scenario)?.params?.find(p => p.key === 'motor')?.default;
  const n = Number(run.params?.motor ?? def ?? 1);
  return Number.isInteger(n) && n >= 1 && n <= 4 ? n : 1;
}

// What Compare overlays for these runs: attitude and altitude, then PWM and speed of
// the motors that matter (motor-step runs: the motor(s) their `motor` parameter names,
// over all the runs; any other mix: all four), then the link's latency.
export function compareVariablesFor(runs, scenarios) {
  const motors = runs.length && runs.every(r => r.scenario === 'motor-step')
    ? [...new Set(runs.map(r => steppedMotor(r, scenarios)))].sort()
    : [1, 2, 3, 4];
  return [...attitudeVariables,
    ...motors.flatMap(n => [
      { field: `pwm${n}_us`, title: `Motor ${n} PWM`, unit: 'pulse width (µs)', motor: n },
      { field: `rpm${n}`, title: `Motor ${n} speed`, unit: 'speed (rpm)', motor: n }]),
    { field: 'latency_ms', title: 'Link latency', unit: 'latency (ms)' }];
}
