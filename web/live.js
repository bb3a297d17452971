// live.js — the Live view: one run as it happens (progress bar, plots fed by the
// server-sent events, Stop or Cancel, its place in line while queued), or, without an
// id, the runs now queued or running on this bench. When the stream breaks (the server
// died or restarted, the network dropped) the browser retries by itself: the view says
// it is reconnecting meanwhile, and once the stream is back it reads the run again, so
// a run that ended in between shows its final state.
import { api, loadCatalogue } from './api.js';
import { h, badge, errorBox, ordinal, fmtTime, eventItem } from './util.js';
import { noteUnreachable, noteReachable } from './health.js';
import { RunPlots, runFields, showsStepRate } from './plots.js';

// The live columns stay bounded: past MAX_LIVE_POINTS rows (about 400 s of the
// stream's 50 rows/s), all but the newest are replaced by the run so far as the server
// downsamples it (PAST_POINTS, min and max per bucket), so a long run keeps its start,
// drawn coarser, with its spikes. Should that read fail, the oldest rows go beyond
// twice the bound.
const MAX_LIVE_POINTS = 20000;
const PAST_POINTS = 4000;
// The plots are drawn at most this often (the stream brings about 20 events a second).
const REDRAW_MS = 200;
const FINAL = new Set(['done', 'aborted', 'failed', 'interrupted']);
// A stream the browser gave up on (not a network error: an answer such as a 503) is
// opened again by the page after this long, as the browser does after a network error.
const RETRY_MS = 3000;

// The runs now queued or running, read again every LIST_POLL_MS while the list is
// shown (runs start, move up the line and end meanwhile); a failed read keeps the last
// list and says so.
const LIST_POLL_MS = 2500;
async function liveList(main) {
  const card = h('div', { class: 'card', id: 'live-list' });
  const note = h('div', { 'aria-live': 'polite' });
  main.append(h('div', { class: 'titlebar' }, h('h1', {}, 'Live'),
    h('span', { class: 'muted' }, 'updated every few seconds')), note, card);
  const draw = res => {
    const rows = res.experiments.map(e => h('tr', { 'data-id': e.id },
      h('td', {}, h('a', { href: `#/live/${e.id}` }, `#${e.id}`)), h('td', {}, e.scenario),
      h('td', {}, e.board), h('td', {}, badge(e.status)),
      h('td', {}, e.status === 'queued' && e.place ? `${ordinal(e.place)} in line` : ''),
      h('td', {}, fmtTime(e.created_at))));
    card.replaceChildren(rows.length
      ? h('div', { class: 'table-wrap' }, h('table', {},
        h('thead', {}, h('tr', {}, ['run', 'scenario', 'board', 'status', 'place', 'created'].map(t => h('th', {}, t)))),
        h('tbody', {}, rows)))
      : h('p', { class: 'muted' }, 'Nothing is running. ', h('a', { href: '#/start' }, 'Start a run.')));
  };
  const read = () => api.list({ status: 'queued,running', sort: 'id', order: 'asc', limit: 100 });
  draw(await read());
  let stopped = false, timer = null;
  const poll = async () => {
    try {
      const res = await read();
      if (stopped) return;
      note.replaceChildren();
      draw(res);
    } catch (err) {
      if (!stopped) note.replaceChildren(errorBox(err));
    }
    if (!stopped) timer = setTimeout(poll, LIST_POLL_MS);
  };
  timer = setTimeout(poll, LIST_POLL_MS);
  return () => { stopped = true; clearTimeout(timer); };
}

export async function liveView(main, id) {
  if (!id) return liveList(main);
  const [run, { airframes }] = await Promise.all([api.get(id), loadCatalogue()]);
  const airframe = airframes.find(a => a.name === run.airframe);
  const statusEl = h('span', { id: 'live-status' }, badge(run.status));
  const placeEl = h('span', { class: 'muted', id: 'live-place' });
  const bar = h('div', { id: 'live-bar' });
  const pct = h('span', { class: 'pct', id: 'live-pct' }, '0 %');
  const progressEl = h('div', { class: 'progress', id: 'live-progress', role: 'progressbar', 'aria-label': 'progress',
    'aria-valuemin': '0', 'aria-valuemax': '100', 'aria-valuenow': '0' }, bar);
  const stopBtn = h('button', { class: 'btn danger', id: 'stop' }, 'Stop');
  const notes = h('div', { 'aria-live': 'polite' });
  const messages = h('ul', { class: 'events', id: 'live-messages', hidden: true });
  const conn = h('div', { class: 'alert warn conn', id: 'live-conn', role: 'status', hidden: true });
  const plotsEl = h('div', { class: 'grid plots' });
  main.append(
    h('div', { class: 'titlebar' }, h('h1', {}, `Run #${run.id}`), statusEl,
      h('span', { class: 'muted' }, `${run.scenario} · ${run.board} · ${run.airframe}`),
      h('span', { class: 'spacer' }), placeEl, stopBtn),
    h('div', { class: 'card' }, h('div', { class: 'progress-row' }, progressEl, pct), conn, notes, messages),
    plotsEl);

  const plots = new RunPlots(plotsEl, airframe, run.rate_hz || 250, { stepRate: showsStepRate(run) });
  const cols = Object.fromEntries(runFields.map(f => [f, []]));
  let status = run.status, ended = false, pending = false;

  function setProgress(p) {
    const v = Math.max(0, Math.min(1, p || 0));
    bar.style.width = `${(v * 100).toFixed(1)}%`;
    pct.textContent = `${Math.round(v * 100)} %`;
    progressEl.setAttribute('aria-valuenow', String(Math.round(v * 100)));
  }
  // stage: what the board's set-up does now, from the server (null once it steps).
  function setStatus(st, place, stage) {
    status = st;
    statusEl.replaceChildren(badge(st));
    // A board spends seconds on its set-up (heartbeat, parameters, priming its
    // estimator, level calibration, arming; priming alone is 10 s of the run's frames)
    // before the first row: say which step it is on rather than show a bar stuck at 0 %.
    placeEl.textContent = st === 'queued' && place > 0 ? `${ordinal(place)} in line on ${run.board}`
      : st === 'running' && !cols.t_s.length && run.board !== 'none'
        ? (stage ? `setting up the board: ${stage}…` : 'setting up the board…') : '';
    stopBtn.textContent = st === 'queued' ? 'Cancel' : 'Stop';
    stopBtn.hidden = st !== 'queued' && st !== 'running';
  }
  // At most one draw each REDRAW_MS, in an animation frame (none while the tab is hidden).
  // Once ended, the run's full rows are drawn (finish) and the live columns never again:
  // a timer or frame still pending from the last samples event does nothing.
  // plotsEl's data-drawn says which was drawn last ("live" or "full").
  let lastDraw = 0, drawTimer = null, gone = false;
  function redraw() {
    if (pending || gone || ended) return;
    pending = true;
    drawTimer = setTimeout(() => requestAnimationFrame(() => {
      pending = false;
      if (gone || ended) return;
      lastDraw = performance.now();
      plots.draw(cols);
      plotsEl.dataset.drawn = 'live';
    }), Math.max(0, REDRAW_MS - (performance.now() - lastDraw)));
  }
  // The old rows, replaced by the run so far downsampled by the server (see PAST_POINTS).
  let compacting = false;
  async function compact() {
    if (compacting || ended) return;
    compacting = true;
    try {
      const past = await api.samples(run.id, runFields, PAST_POINTS);
      const t = past.columns.t_s || [];
      if (ended || gone || !t.length) return;
      const upTo = t[t.length - 1];
      let keep = 0;
      while (keep < cols.t_s.length && cols.t_s[keep] <= upTo) keep++;
      for (const f of runFields) {
        const src = past.columns[f] || new Array(t.length).fill(null);
        cols[f] = src.concat(cols[f].slice(keep));
      }
      redraw();
    } catch { /* the bound below still holds */ } finally { compacting = false; }
  }
  setStatus(run.status, run.place, run.stage);
  setProgress(run.progress);

  stopBtn.addEventListener('click', async () => {
    stopBtn.disabled = true;
    try { await api.stop(run.id); } catch (err) { notes.append(errorBox(err)); }
    stopBtn.disabled = false;
  });

  const seenMessages = new Set();
  let lost = false;
  const showConn = text => { conn.textContent = text || ''; conn.hidden = !text; };

  let es = null, retryTimer = null;

  // A view opened late in a long run: the rows so far from the store (downsampled)
  // go beneath what the stream brings, since its ring holds only the last minute or so.
  if (status === 'running') {
    api.samples(run.id, runFields, 2000).then(past => {
      const t = past.columns.t_s || [];
      const first = cols.t_s.length ? cols.t_s[0] : Infinity;
      let n = 0;
      while (n < t.length && t[n] < first) n++;
      if (ended || !n) return;
      for (const f of runFields) {
        const src = past.columns[f];
        cols[f].unshift(...(src ? src.slice(0, n) : new Array(n).fill(null)));
      }
      redraw();
    }).catch(() => { /* the stream still shows the rest */ });
  }

  // The run's end, from the stream's `end` event or from reading the run again.
  async function finish(d) {
    if (ended) return;
    ended = true;
    clearTimeout(drawTimer);
    pending = false;
    es.close();
    showConn('');
    setStatus(d.status, -1);
    if (d.status === 'done') setProgress(1);
    notes.replaceChildren(h('p', {}, d.reason ? `Ended: ${d.reason}. ` : 'Finished. ',
      h('a', { href: `#/run/${run.id}`, id: 'open-run' }, 'Open the run’s page')));
    try {
      const full = await api.samples(run.id, runFields, 2000);
      if (gone) return;
      plots.draw(full.columns);
      plotsEl.dataset.drawn = 'full';
      plotsEl.dataset.fullPoints = String((full.columns.t_s || []).length);
    } catch (err) { notes.append(errorBox(err)); }
  }

  // After a break: what the store says now (the run may have ended meanwhile).
  async function reread() {
    try {
      const cur = await api.get(run.id);
      if (FINAL.has(cur.status)) return finish(cur);
      setStatus(cur.status, cur.place, cur.stage);
      setProgress(cur.progress);
    } catch (err) {
      // Deleted meanwhile: nothing to reconnect to.
      if (err.status === 404 && !ended) {
        ended = true;
        es.close();
        clearTimeout(retryTimer);
        showConn('');
        notes.replaceChildren(errorBox(new Error(`Run #${run.id} no longer exists (it was deleted).`)));
      }
    }
  }

  // The stream, opened again by the page itself when the browser gave up on it (an
  // answer other than the stream, such as the 503 of a server shutting down).
  function connect() {
    es = new EventSource(api.liveUrl(run.id));
    listen(es);
  }
  function listen(es) {
    es.addEventListener('status', ev => { const d = JSON.parse(ev.data); setStatus(d.status, d.place, d.stage); });
    es.addEventListener('progress', ev => setProgress(JSON.parse(ev.data).progress));
    // What the board said (armed, failsafe, its build) as it said it; a stream opened
    // again after a break sends them all again.
    es.addEventListener('message', ev => {
      const d = JSON.parse(ev.data);
      const key = `${d.at}|${d.kind}|${d.message}`;
      if (seenMessages.has(key)) return;
      seenMessages.add(key);
      messages.hidden = false;
      // The newest in view ("armed", "failsafe…" come last), unless the reader has
      // scrolled up to an older one.
      const atEnd = messages.scrollHeight - messages.scrollTop - messages.clientHeight < 8;
      messages.append(eventItem(d));
      if (atEnd) messages.scrollTop = messages.scrollHeight;
    });
    es.addEventListener('samples', ev => {
      const d = JSON.parse(ev.data);
      // Rows this view has already (a stream opened again may repeat some) are skipped.
      const t = d.columns.t_s || [];
      const last = cols.t_s.length ? cols.t_s[cols.t_s.length - 1] : -Infinity;
      let from = 0;
      while (from < t.length && !(t[from] > last)) from++;
      if (t.length && from === t.length) return;
      for (const f of runFields) {
        const src = d.columns[f];
        if (!src) continue;
        const dst = cols[f];
        for (let i = from; i < src.length; i++) dst.push(src[i]);
        if (dst.length > 2 * MAX_LIVE_POINTS) dst.splice(0, dst.length - 2 * MAX_LIVE_POINTS);
      }
      if (cols.t_s.length > MAX_LIVE_POINTS) compact();
      if (placeEl.textContent.startsWith('setting up') && cols.t_s.length) placeEl.textContent = '';
      redraw();
    });
    es.addEventListener('end', ev => finish(JSON.parse(ev.data)));
    es.onopen = () => {
      noteReachable();
      if (!lost) return;
      lost = false;
      showConn('');
      reread();
    };
    es.onerror = () => {
      if (ended || gone) return;
      noteUnreachable();
      lost = true;
      showConn('Reconnecting to the server… the live stream broke; the page keeps trying.');
      if (es.readyState === EventSource.CLOSED) {
        reread();
        clearTimeout(retryTimer);
        retryTimer = setTimeout(() => { if (!ended && !gone) connect(); }, RETRY_MS);
      }
    };
  }
  connect();
  return () => { gone = true; clearTimeout(drawTimer); clearTimeout(retryTimer); es.close(); plots.destroy(); };
}
