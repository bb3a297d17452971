// start.js — the Start view: pick a scenario (its parameters and defaults come from
// /api/scenarios), a board, an airframe, duration, rate, mode, seed and sensor noise,
// for a closed-loop scenario the flight gains (/api/gains, in a section that opens),
// and start the run. A real board (serial or tcp: the server says which in props_off_required) needs
// the "propellers are off" confirmation, which the run records (props_off); the page
// sends what the student ticked and shows the server's answer, so the server's rule is
// the one that holds. "Other board…" takes a typed spec (serial:PATH@BAUD, or a tcp:
// board the bench was started with) for what the list does not show.
import { api, loadCatalogue } from './api.js';
import { h, errorBox, unreadable } from './util.js';

function field(label, input, hint) {
  const id = input.id || `f-${Math.random().toString(36).slice(2, 8)}`;
  input.id = id;
  return h('div', { class: 'field' }, h('label', { for: id }, label), input,
    hint ? h('span', { class: 'hint' }, hint) : null);
}

// A motor's speed parameter (rpmN) says where motor N sits on the airframe picked
// (GET /api/airframes lists each motor's position and spin): motor 1 is rear-left on
// `paper`, front-right on `x525`. Any other parameter: the server's description.
function paramHint(p, airframe) {
  const n = /^rpm([1-4])$/.exec(p.key)?.[1];
  const m = n && airframe?.motors?.find(x => x.n === Number(n));
  return m ? `motor ${n} speed: ${m.position}, ${m.spin.toUpperCase()} on ${airframe.name}` : p.description;
}

function paramInputs(sc, airframe) {
  return (sc.params || []).map(p => {
    const input = h('input', { type: 'number', step: p.integer ? '1' : 'any', name: p.key,
      value: p.default, min: p.min ?? undefined, max: p.max ?? undefined,
      'data-param': p.key, 'data-default': p.default, 'data-name': p.key, 'data-unit': p.unit || '' });
    const unit = p.unit ? ` (${p.unit})` : '';
    const f = field(`${p.key}${unit}`, input, paramHint(p, airframe));
    f.querySelector('.hint')?.setAttribute('data-hint', p.key);
    return f;
  });
}

// The flight gains (GET /api/gains), grouped as the server groups them. Empty means
// the default: only gains the student changed are sent, so a run's params say what was
// tuned. Two defaults come from the run itself (the airframe's hover thrust, the
// simulated field's declination): those start empty and say so.
function gainInputs(gains) {
  const groups = new Map();
  for (const g of gains) {
    if (!groups.has(g.group)) groups.set(g.group, []);
    const derived = g.default_from ? `from the ${g.default_from === 'airframe' ? 'airframe' : 'sensor model'}` : null;
    const input = h('input', { type: 'number', step: g.integer ? 1 : 'any', name: g.key, min: g.min, max: g.max,
      value: derived ? '' : g.default, placeholder: derived || undefined,
      'data-gain': g.key, 'data-default': derived ? '' : g.default, 'data-name': g.key, 'data-unit': g.unit || '' });
    const unit = g.unit ? ` (${g.unit})` : '';
    const whole = g.integer ? 'a whole number, ' : '';
    const board = g.max_on_board !== undefined ? ` (at most ${g.max_on_board} on a board)` : '';
    groups.get(g.group).push(field(`${g.key}${unit}`, input, `${g.description}; ${whole}${g.min} to ${g.max}${board}`));
  }
  return [...groups].map(([name, fields]) => h('fieldset', { class: 'gain-group' },
    h('legend', {}, name), h('div', { class: 'form' }, fields)));
}

const OTHER = '__other__';

// The server names a request's fields as the API spells them ('duration_s' must be at
// most 86400; rate 5000 Hz out of range; parameter step_deg=99 out of range): the
// student sees the form's labels. The field a message names, as [input, its label,
// the message in the label's words], or null; the server's words stay as detail.
// A scenario parameter or a flight gain is named as its label shows it (data-name), the
// unit after the name: “Parameter “step_time_s” (s) = 50 s is not before …”.
const escRe = k => k.replace(/[.*+?^${}()|[\]\\]/g, '\\$&');
// How the server quotes a name: 'key', or key=VALUE; a name with an underscore
// (step_time_s) is also taken bare ("use a smaller step_time_s"), a plain word
// (motor, board) never: it may be the server's prose.
const quotedName = key => (/_/.test(key) ? `'?\\b${escRe(key)}\\b'?` : `'${escRe(key)}'|\\b${escRe(key)}(?==)`);

function paramMessage(el, message) {
  const kind = el.dataset.gain ? 'Flight gain' : 'Parameter';
  const name = `“${el.dataset.name}”`;
  const esc = escRe(el.dataset.name);
  const lead = new RegExp(`^(?:flight gain |gain |parameter )?'?${esc}'?(=|: ?| )`, 'i');
  const m = lead.exec(message);
  const named = new RegExp(quotedName(el.dataset.name), 'gi');
  if (!m) return `${kind} ${name}: ${message.replace(named, name)}`;
  const unit = el.dataset.unit ? ` (${el.dataset.unit})` : '';
  const rest = message.slice(m[0].length)
    .replace(named, name) // "use a smaller step_time_s"
    .replace(/^(\S+(?: s)?(?: \(the default\))?) out of range/, '$1 is out of range');
  return m[1] === '=' ? `${kind} ${name}${unit} = ${rest}` : `${kind} ${name}${unit}: ${rest}`;
}

// The field a 4xx answer of POST /api/experiments names, as [input, its label, the
// message in the form's words], or null (a full queue, or a message that names no
// field: then nothing is marked). The server names a field only in a few set forms
// (see server/api_request.c, server/experiment.c): 'key' quoted, key=VALUE, a leading
// "duration", "rate" or "seed", "unknown board/airframe '…'", and "props_off" for a
// real board's confirmation. The earliest name in the message is the field it is
// about ("from_us=1600 to to_us=1600 is no step: the ESC of airframe x525 …" is about
// from_us); words of the server's prose (airframe, board) are never taken for fields.
function namedField(form, message, status) {
  if (status === 429) return null;
  const inputs = [...form.querySelectorAll('input[name], select[name]')];
  const keyOf = el => el.dataset.param || el.dataset.gain || el.name;
  const labelOf = el => (el.labels && el.labels[0] ? el.labels[0].textContent.trim() : keyOf(el));
  const byKey = new Map(inputs.map(el => [keyOf(el), el]));
  const props = form.querySelector('#props-off');
  if (props && /"props_off"|propellers are off/.test(message)) {
    return [props, 'The propellers are off', 'This is a real board: tick “The propellers are off” (take them off first).'];
  }
  const unknown = /^unknown (board|airframe) /.exec(message);
  if (unknown) {
    const boardSel = byKey.get('board');
    const el = unknown[1] === 'board' && boardSel?.value === OTHER ? byKey.get('board_spec') : byKey.get(unknown[1]);
    if (el) return [el, labelOf(el), `“${labelOf(el)}”: ${message}`];
  }
  // The leading words the server uses for the run's own fields.
  const lead = { duration: 'duration_s', rate: 'rate_hz', seed: 'seed' };
  const m = /^(duration|rate|seed)\b\s*/.exec(message);
  if (m && byKey.has(lead[m[1]])) {
    const el = byKey.get(lead[m[1]]);
    return [el, labelOf(el), `${labelOf(el)}: ${message.slice(m[0].length)}`];
  }
  let first = null;
  for (const [key, el] of byKey) {
    if (!key || key === 'board_spec') continue;
    const at = message.search(new RegExp(quotedName(key)));
    if (at >= 0 && (!first || at < first.at)) first = { at, key, el };
  }
  if (!first) return null;
  const { key, el } = first;
  if (el.dataset.name) return [el, labelOf(el), paramMessage(el, message)];
  return [el, labelOf(el), message.replace(new RegExp(quotedName(key), 'g'), `“${labelOf(el)}”`)];
}

// A field marked invalid (and focused) until the student edits it.
function markInvalid(el) {
  el.setAttribute('aria-invalid', 'true');
  el.addEventListener(el.type === 'checkbox' ? 'change' : 'input', () => el.removeAttribute('aria-invalid'), { once: true });
  el.focus();
}

// The server's own rule (experiment_board_is_real) for a spec it did not list.
const typedIsReal = spec => /^(serial|tcp):/.test(spec.trim());

export async function startView(main) {
  const [{ scenarios, airframes }, boards, gains] = await Promise.all([loadCatalogue(), api.boards(), api.gains()]);
  const scenarioSel = h('select', { id: 'scenario', name: 'scenario' },
    scenarios.map(s => h('option', { value: s.name }, s.name)));
  const boardSel = h('select', { id: 'board', name: 'board' }, boards.map(b => {
    const load = b.running ? ` — busy, ${b.waiting} waiting` : '';
    // The kernel's console is listed (it is a port) but not offered: the server refuses it.
    return h('option', { value: b.spec, 'data-kind': b.kind, disabled: b.console === true,
      'data-props-off': b.props_off_required ? 'required' : undefined },
    `${b.spec}${b.console ? ' — the kernel\'s console' : ''}${load}`);
  }), h('option', { value: OTHER, 'data-kind': 'other' }, 'other board (tcp:HOST:PORT or serial:PATH)…'));
  const boardSpec = h('input', { type: 'text', id: 'board-spec', name: 'board_spec',
    placeholder: 'serial:/dev/ttyACM0@115200', autocomplete: 'off', spellcheck: 'false' });
  const specField = field('Board spec', boardSpec,
    'a serial port of this machine (any baud), or a tcp: board this bench was started with (serve --board)');
  const airframeSel = h('select', { id: 'airframe', name: 'airframe' });
  const duration = h('input', { id: 'duration', type: 'number', min: '0.1', step: 'any', name: 'duration_s' });
  const rate = h('input', { id: 'rate', type: 'number', min: '1', step: 'any', name: 'rate_hz' });
  const mode = h('select', { id: 'mode', name: 'mode' },
    h('option', { value: 'lockstep', title: 'deterministic: the plant waits for each answer' }, 'lockstep'),
    h('option', { value: 'realtime' }, 'real time'));
  const seed = h('input', { id: 'seed', type: 'number', min: '0', max: String(Number.MAX_SAFE_INTEGER), step: '1', value: '1', name: 'seed' });
  const desc = h('p', { class: 'desc' });
  const params = h('div', { class: 'form' });
  const gainsReset = h('button', { class: 'btn small', type: 'button', id: 'gains-reset' }, 'Back to the defaults');
  const gainsBox = h('details', { class: 'gains', id: 'gains' },
    h('summary', {}, 'Flight gains'),
    h('p', { class: 'muted' }, 'The flight code\'s gains for this run (the board is sent them before it arms). Leave a gain as it is for its default.'),
    gainInputs(gains), h('div', { class: 'actions' }, gainsReset));
  gainsReset.addEventListener('click', () => {
    for (const input of gainsBox.querySelectorAll('input[data-gain]')) input.value = input.dataset.default;
  });
  const noise = h('input', { type: 'checkbox', id: 'noise', checked: true });
  const noiseBox = h('label', { class: 'check', title: 'sensor noise and bias in the simulated IMU, compass and barometer' },
    noise, 'Sensor noise');
  const propsOff = h('input', { type: 'checkbox', id: 'props-off' });
  const propsBox = h('div', { class: 'alert warn', hidden: true },
    h('p', {}, 'This is a real board: its motors will spin. Take the propellers off before you start.'),
    h('label', { class: 'check' }, propsOff, 'The propellers are off'));
  const errors = h('div', { 'aria-live': 'polite' });
  const startBtn = h('button', { class: 'btn primary', type: 'submit', id: 'start' }, '▶ Start');

  const current = () => scenarios.find(s => s.name === scenarioSel.value);
  const pickedAirframe = () => airframes.find(a => a.name === (airframeSel.value || current().default_airframe));
  // An error (and its field's mark) is about the form as it was: another scenario
  // (other parameters, perhaps without the field named) or a new submit clears it.
  function clearErrors() {
    errors.replaceChildren();
    for (const el of (errors.closest('form') || document).querySelectorAll('[aria-invalid]')) el.removeAttribute('aria-invalid');
  }
  function onAirframe() {
    for (const hint of params.querySelectorAll('.hint[data-hint]')) {
      const p = (current().params || []).find(x => x.key === hint.dataset.hint);
      if (p) hint.textContent = paramHint(p, pickedAirframe());
    }
  }
  function onScenario() {
    const sc = current();
    clearErrors();
    desc.textContent = sc.description || '';
    duration.value = sc.default_duration_s;
    airframeSel.replaceChildren(h('option', { value: '' }, `default (${sc.default_airframe})`),
      ...airframes.map(a => h('option', { value: a.name }, a.name)));
    params.replaceChildren(...paramInputs(sc, pickedAirframe()));
    if (!sc.params || !sc.params.length) params.append(h('p', { class: 'muted' }, 'This scenario has no parameters.'));
    // Gains matter only where the flight code flies (a motor test drives the outputs).
    gainsBox.hidden = !sc.closed_loop;
  }
  const boardValue = () => boardSel.value === OTHER ? boardSpec.value.trim() : boardSel.value;
  let confirmedFor = null;
  function onBoard() {
    // A confirmation is for the board it was given on: another board asks again.
    if (boardValue() !== confirmedFor) propsOff.checked = false;
    const opt = boardSel.selectedOptions[0];
    const other = boardSel.value === OTHER;
    specField.hidden = !other;
    propsBox.hidden = other ? !typedIsReal(boardSpec.value) : opt?.dataset.propsOff !== 'required';
    rate.placeholder = boardValue() === 'none' ? '250 (default)' : '100 (default)';
    mode.value = boardValue() === 'none' ? 'lockstep' : mode.value;
  }
  scenarioSel.addEventListener('change', onScenario);
  airframeSel.addEventListener('change', onAirframe);
  boardSel.addEventListener('change', onBoard);
  boardSpec.addEventListener('input', onBoard);
  propsOff.addEventListener('change', () => { confirmedFor = propsOff.checked ? boardValue() : null; });
  onScenario();
  onBoard();

  const form = h('form', { class: 'card', id: 'start-form', novalidate: true },
    h('div', { class: 'form' },
      field('Scenario', scenarioSel), field('Board', boardSel), specField, field('Airframe', airframeSel),
      field('Duration (s)', duration), field('Rate (steps/s)', rate), field('Mode', mode),
      field('Seed', seed), h('div', { class: 'field' }, h('span', { class: 'label' }, 'Sensors'), noiseBox)),
    desc,
    h('div', { class: 'params' }, h('h2', {}, 'Scenario parameters'), params),
    gainsBox,
    propsBox, errors,
    h('div', { class: 'actions' }, startBtn));

  form.addEventListener('submit', async ev => {
    ev.preventDefault();
    // The last error's field is no longer marked: this submit's error (if any) marks its own.
    clearErrors();
    const board = boardValue();
    if (!board) {
      errors.append(errorBox(new Error('Type the board spec, e.g. serial:/dev/ttyACM0 or tcp:127.0.0.1:5760.')));
      return;
    }
    // A number the browser could not read ("3e") reads as '' and would be left out,
    // starting the run with the default: refused, naming the field, nothing sent.
    const bad = unreadable([...form.querySelectorAll('input[type=number]')]
      .filter(el => !(gainsBox.hidden && gainsBox.contains(el))));
    if (bad) {
      if (bad.inputs.some(el => gainsBox.contains(el))) gainsBox.open = true;
      bad.inputs[0].focus();
      errors.append(errorBox(new Error(bad.message)));
      return;
    }
    const req = { scenario: scenarioSel.value, board, mode: mode.value };
    if (airframeSel.value) req.airframe = airframeSel.value;
    if (duration.value !== '') req.duration_s = Number(duration.value);
    if (rate.value !== '') req.rate_hz = Number(rate.value);
    if (seed.value !== '') {
      // The page's numbers are doubles: a larger seed would be sent rounded.
      if (!/^\d+$/.test(seed.value) || BigInt(seed.value) > BigInt(Number.MAX_SAFE_INTEGER)) {
        errors.append(errorBox(new Error(`“Seed”: a whole number from 0 to ${Number.MAX_SAFE_INTEGER} here (the command line takes up to 2^63 - 1).`)));
        markInvalid(seed);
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
    if (!gainsBox.hidden) {
      for (const input of gainsBox.querySelectorAll('input[data-gain]')) {
        if (input.value !== '' && (input.dataset.default === '' || Number(input.value) !== Number(input.dataset.default))) {
          changed[input.dataset.gain] = Number(input.value);
        }
      }
    }
    if (Object.keys(changed).length) req.params = changed;
    req.noise = noise.checked;
    // Not ticked is sent as false: the server refuses the run and says why.
    if (!propsBox.hidden) req.props_off = propsOff.checked;
    startBtn.disabled = true;
    try {
      const res = await api.start(req);
      location.hash = `#/live/${res.id}`;
    } catch (err) {
      const named = err.status >= 400 && err.status < 500 ? namedField(form, err.message, err.status) : null;
      if (named) {
        const [el, , text] = named;
        if (gainsBox.contains(el)) gainsBox.open = true;
        errors.append(errorBox(new Error(text), `The server said: ${err.message}`));
        markInvalid(el);
      } else {
        errors.append(errorBox(err));
      }
    } finally {
      startBtn.disabled = false;
    }
  });

  main.append(h('div', { class: 'titlebar' }, h('h1', {}, 'Start a run'),
    h('span', { class: 'muted' }, 'the board flies a simulated quadcopter; every run is recorded')), form);
}
