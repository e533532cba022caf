// view.js - the viewer page: one WebSocket to tools/view, frames in, drawing on the next
// animation frame, an acknowledgement per frame drawn (the server sends no faster).
// window.hcView exposes what the page received, for people and for the browser tests.
'use strict';
const S = {
  frame: null, geometry: null, field: null, fieldsReceived: 0, trail: [], strip: [], runId: null,
};
const hcView = window.hcView = {
  frames: 0, fields: 0, runs: 0, counts: {}, errors: {}, status: null, source: null,
  armDrawn: 0, fieldDrawn: 0, draws: 0, connected: false, wsErrors: 0,
  liveFrames: 0, liveFirst: null, liveLast: null, fps: null, serverDropped: 0,
  control: (msg) => send(msg),
};
const MAX_KEEP = 60000;
let ws = null, dirty = false, lastSeq = 0, lastDrawnSeq = 0;
const $ = (id) => document.getElementById(id);

function send(msg) { if (ws && ws.readyState === 1) ws.send(JSON.stringify(msg)); }

function connect() {
  ws = new WebSocket(`ws://${location.host}/ws`);
  ws.onopen = () => { hcView.connected = true; };
  ws.onmessage = (ev) => {
    let f;
    try { f = JSON.parse(ev.data); } catch (e) { hcView.wsErrors++; return; }
    if (f.type === 'frame') onFrame(f);
  };
  ws.onclose = () => {
    hcView.connected = false;
    setBadge('lost', 'connection lost',
      'the connection to tools/view was lost (server stopped?); retrying every second');
    setTimeout(connect, 1000);
  };
  ws.onerror = () => { hcView.wsErrors++; };
}

function keep(arr, items) {
  for (const x of items) arr.push(x);
  if (arr.length > MAX_KEEP) arr.splice(0, arr.length - MAX_KEEP);
}

function onFrame(f) {
  hcView.frames++;
  lastSeq = f.seq;
  if (f.reset || f.run_id !== S.runId) {
    S.trail = []; S.strip = []; S.field = null; S.runId = f.run_id; hcView.runs++;
  }
  if (f.geometry) S.geometry = f.geometry.scenario ? f.geometry : null;
  if (f.field) { S.field = f.field; S.fieldsReceived = f.fields_received; hcView.fields++; }
  keep(S.trail, f.trail || []);
  keep(S.strip, f.strip || []);
  S.frame = f;
  hcView.counts = f.counts; hcView.errors = f.errors; hcView.status = f.status;
  hcView.source = f.source; hcView.serverDropped = f.dropped; hcView.t = f.t;
  hcView.fieldsInRun = f.counts.HARMONIC_FIELD || 0;
  if (f.status.state === 'live') {
    const now = performance.now();
    if (hcView.liveFirst === null) hcView.liveFirst = now;
    hcView.liveLast = now; hcView.liveFrames++;
    if (hcView.liveFrames > 1) hcView.fps = (hcView.liveFrames - 1) / ((now - hcView.liveFirst) / 1000);
  }
  updateText(f);            // the words at once; the canvases on the next animation frame
  if (!dirty) { dirty = true; requestAnimationFrame(draw); }
}

function setBadge(cls, label, text) {
  const b = $('badge'); b.className = 'badge ' + cls; b.textContent = label;
  $('statustext').textContent = text;
}

const LABELS = { waiting: 'no run on the bus', live: 'LIVE', ended: 'run ended', silent: 'run silent',
  replay: 'replay', error: 'bad input' };

function draw() {
  dirty = false;
  const f = S.frame;
  try {
    hcView.armDrawn = drawWorkspace($('ws'), S);
    hcView.fieldDrawn = drawCspace($('cs'), S);
    drawStrips($('strip'), S);
    hcView.draws++;
  } catch (e) {
    hcView.drawError = String(e);
    console.error(e);
  }
  if (lastSeq > lastDrawnSeq) { lastDrawnSeq = lastSeq; send({ type: 'ack', seq: lastSeq }); }
}

function updateText(f) {
  const st = f.status;
  setBadge(st.state, LABELS[st.state] || st.state, st.text);
  const problems = [];
  if (st.state === 'error') problems.push(st.text);
  const unknown = f.unknown || [];
  if (unknown.length) problems.push(`unknown channel(s), counted, not drawn: ${unknown.join(', ')}`);
  const bad = Object.entries(f.errors || {});
  if (bad.length) problems.push('messages that did not decode: ' + bad.map(([c, n]) => `${c} ${n}`).join(', '));
  if (st.warning) problems.push(st.warning);
  if (st.state === 'silent') problems.push(st.text);
  const bn = $('banner');
  bn.className = problems.length ? 'banner' + (st.state === 'error' || st.state === 'silent' ? '' : ' warn') : 'banner hidden';
  bn.textContent = problems.join(' \u2022 ');
  const g = S.geometry;
  $('scenario').textContent = g ? `scenario ${g.scenario} (${g.clock}), ${g.dir}` :
    'scenario: run folder not found';
  $('simt').textContent = f.state ? f.t.toFixed(3) : '-';
  const c = f.ctrl || {};
  const m = $('mode');
  m.textContent = f.mode_name || '-';
  m.style.color = MODE_COLORS[f.mode] || '#222';
  $('stop').textContent = c.stop_reason ? (c.stop_reason === 'NONE' ? 'none' :
    c.stop_reason + (c.stop_detail ? ` (${c.stop_detail})` : '')) : '-';
  if (S.field) $('fieldinfo').textContent = `(HARMONIC_FIELD ${S.field.rows} x ${S.field.cols}, k = ${(+S.field.k).toPrecision(3)}, ` +
    `residual ${(+S.field.residual).toPrecision(2)}, ${S.field.learned.length} learned cell(s), field ${S.fieldsReceived} of the run)`;
  const rows = Object.keys(f.counts).sort().map(ch =>
    `<tr class="${(f.unknown || []).includes(ch) ? 'unknown' : ''}"><td>${esc(ch)}</td><td>${f.counts[ch]}</td><td>${(f.errors || {})[ch] || 0}</td></tr>`);
  document.querySelector('#counts tbody').innerHTML = rows.join('');
  $('pagecounts').textContent = `page: ${hcView.frames} frames received, ${hcView.fields} fields, ` +
    `${f.dropped} frames the server skipped for this page (it was slow), ` +
    (hcView.fps ? `${hcView.fps.toFixed(1)} frames/s while live` : 'frame rate: not live');
  const s = f.sim || {};
  $('ctrlinfo').textContent = f.ctrl ? `firmware: tick ${c.tick}, ${c.deadline_misses} deadline miss(es), ` +
    `max tick ${c.max_tick_us} \u00b5s of ${c.tick_period_us} \u00b5s, ${c.safe_stops} safe stop(s)` +
    (c.field_mode ? `, field lookup ${c.field_status}, ${c.contacts} contact(s), ${c.learned_cells} learned cell(s)` : '') +
    (s.status ? `; sim ${s.status}${s.detail ? ' (' + s.detail + ')' : ''}, x${s.realtime_factor} real time` : '') : '';
  const src = f.source || {};
  if (src.kind === 'replay' && st.state !== 'error') {
    $('replaybar').className = '';
    $('play').textContent = src.playing ? 'pause' : 'play';
    const sl = $('slider');
    sl.min = src.t0; sl.max = src.t1;
    if (!sliding) sl.value = src.t;
    $('slidert').textContent = `${src.t.toFixed(2)} s of ${src.t0.toFixed(2)} .. ${src.t1.toFixed(2)} s`;
    if (document.activeElement !== $('speed')) $('speed').value = String(src.speed);
  }
}

function esc(s) { return String(s).replace(/[&<>"]/g, ch => ({ '&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;' }[ch])); }

let sliding = false;
$('play').onclick = () => send({ type: S.frame && S.frame.source.playing ? 'pause' : 'play' });
$('speed').onchange = (e) => send({ type: 'speed', value: parseFloat(e.target.value) });
$('slider').oninput = (e) => { sliding = true; $('slidert').textContent = `${(+e.target.value).toFixed(2)} s`; };
$('slider').onchange = (e) => { sliding = false; send({ type: 'seek', t: parseFloat(e.target.value) }); };
$('modelegend').innerHTML = 'mode: ' + MODES.map((m, i) =>
  `<i class="band" style="background:${MODE_COLORS[i]}">${m}</i>`).join(' ');
draw();
connect();
