// start.js — the Start view: pick a scenario (its parameters and defaults come from
// /api/scenarios), a board, an airframe, duration, rate, mode and seed, and start the
// run. A real (serial) board needs the "propellers are off" confirmation, which the
// run records (props_off).
import { api, loadCatalogue } from './api.js';
import { h, errorBox } from './util.js';

function field(label, input, hint) {
  const id = input.id || `f-${Math.random().toString(36).slice(2, 8)}`;
  input.id = id;
  return h('div', { class: 'field' }, h('label', { for: id }, label), input,
    hint ? h('span', { class: 'hint' }, hint) : null);
}

function paramInputs(sc) {
  return (sc.params || []).map(p => {
    const input = h('input', { type: 'number', step: p.integer ? '1' : 'any', name: p.key,
      value: p.default, min: p.min ?? undefined, max: p.max ?? undefined,
      'data-param': p.key, 'data-default': p.default });
    const unit = p.unit ? ` (${p.unit})` : '';
    return field(`${p.key}${unit}`, input, p.description);
  });
}

export async function startView(main) {
  const [{ scenarios, airframes }, boards] = await Promise.all([loadCatalogue(), api.boards()]);
  const scenarioSel = h('select', { id: 'scenario', name: 'scenario' },
    scenarios.map(s => h('option', { value: s.name }, s.name)));
  const boardSel = h('select', { id: 'board', name: 'board' }, boards.map(b => {
    const load = b.running ? ` — busy, ${b.waiting} waiting` : '';
    return h('option', { value: b.spec, 'data-kind': b.kind }, `${b.spec}${load}`);
  }));
  const airframeSel = h('select', { id: 'airframe', name: 'airframe' });
  const duration = h('input', { id: 'duration', type: 'number', min: '0.1', step: 'any', name: 'duration_s' });
  const rate = h('input', { id: 'rate', type: 'number', min: '1', step: 'any', name: 'rate_hz' });
  const mode = h('select', { id: 'mode', name: 'mode' },
    h('option', { value: 'lockstep', title: 'deterministic: the plant waits for each answer' }, 'lockstep'),
    h('option', { value: 'realtime' }, 'real time'));
  const seed = h('input', { id: 'seed', type: 'number', min: '0', max: String(Number.MAX_SAFE_INTEGER), step: '1', value: '1', name: 'seed' });
  const desc = h('p', { class: 'desc' });
  const params = h('div', { class: 'form' });
  const propsOff = h('input', { type: 'checkbox', id: 'props-off' });
  const propsBox = h('div', { class: 'alert warn', hidden: true },
    h('p', {}, 'This is a real board: its motors will spin. Take the propellers off before you start.'),
    h('label', { class: 'check' }, propsOff, 'The propellers are off'));
  const errors = h('div', { 'aria-live': 'polite' });
  const startBtn = h('button', { class: 'btn primary', type: 'submit', id: 'start' }, '▶ Start');

  const current = () => scenarios.find(s => s.name === scenarioSel.value);
  function onScenario() {
    const sc = current();
    desc.textContent = sc.description || '';
    duration.value = sc.default_duration_s;
    airframeSel.replaceChildren(h('option', { value: '' }, `default (${sc.default_airframe})`),
      airframes.map(a => h('option', { value: a.name }, a.name)));
    params.replaceChildren(...paramInputs(sc));
    if (!sc.params || !sc.params.length) params.append(h('p', { class: 'muted' }, 'This scenario has no parameters.'));
  }
  function onBoard() {
    const kind = boardSel.selectedOptions[0]?.dataset.kind;
    propsBox.hidden = kind !== 'serial';
    rate.placeholder = boardSel.value === 'none' ? '250 (default)' : '100 (default)';
    mode.value = boardSel.value === 'none' ? 'lockstep' : mode.value;
  }
  scenarioSel.addEventListener('change', onScenario);
  boardSel.addEventListener('change', onBoard);
  onScenario();
  onBoard();

  const form = h('form', { class: 'card', id: 'start-form', novalidate: true },
    h('div', { class: 'form' },
      field('Scenario', scenarioSel), field('Board', boardSel), field('Airframe', airframeSel),
      field('Duration (s)', duration), field('Rate (steps/s)', rate), field('Mode', mode),
      field('Seed', seed)),
    desc,
    h('div', { class: 'params' }, h('h2', {}, 'Scenario parameters'), params),
    propsBox, errors,
    h('div', { class: 'actions' }, startBtn));

  form.addEventListener('submit', async ev => {
    ev.preventDefault();
    errors.replaceChildren();
    const req = { scenario: scenarioSel.value, board: boardSel.value, mode: mode.value };
    if (airframeSel.value) req.airframe = airframeSel.value;
    if (duration.value !== '') req.duration_s = Number(duration.value);
    if (rate.value !== '') req.rate_hz = Number(rate.value);
    if (seed.value !== '') {
      // The page's numbers are doubles: a larger seed would be sent rounded.
      if (!/^\d+$/.test(seed.value) || BigInt(seed.value) > BigInt(Number.MAX_SAFE_INTEGER)) {
        errors.append(errorBox(new Error(`The seed is a whole number from 0 to ${Number.MAX_SAFE_INTEGER} here (the command line takes up to 2^63 - 1).`)));
        return;
      }
      req.seed = Number(seed.value);
    }
    const changed = {};
    for (const input of params.querySelectorAll('input[data-param]')) {
      if (input.value !== '' && Number(input.value) !== Number(input.dataset.default)) {
        changed[input.dataset.param] = Number(input.value);
      }
    }
    if (Object.keys(changed).length) req.params = changed;
    if (!propsBox.hidden) {
      if (!propsOff.checked) {
        errors.append(errorBox(new Error('Confirm that the propellers are off first.')));
        return;
      }
      req.props_off = true;
    }
    startBtn.disabled = true;
    try {
      const res = await api.start(req);
      location.hash = `#/live/${res.id}`;
    } catch (err) {
      errors.append(errorBox(err));
    } finally {
      startBtn.disabled = false;
    }
  });

  main.append(h('div', { class: 'titlebar' }, h('h1', {}, 'Start a run'),
    h('span', { class: 'muted' }, 'the board flies a simulated quadcopter; every run is recorded')), form);
}
