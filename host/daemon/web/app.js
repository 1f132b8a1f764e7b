// legcald's dashboard: one card per suit, fed by /api/events (server-sent events carrying the control socket's
// status answer, as `legcal status --json` prints it). Write actions carry the token in an Authorization header,
// kept in this tab's sessionStorage. No library, no other origin; all text goes in as textContent.
'use strict';

const TOKEN_KEY = 'legcal-token';
const SPARK_POINTS = 1200;  // ten minutes (the longest window) at two updates a second
const SVG_NS = 'http://www.w3.org/2000/svg';
const VECTORS = ['l_mA', 'l_mB', 'l_nB', 'l_nC'];
const suits = new Map();  // serial -> {el, samples, at_ms, spark: [], history_op}

const $ = (root, sel) => root.querySelector(sel);
const fmt = (v, d = 1) => (typeof v === 'number' && isFinite(v) ? v.toFixed(d) : '-');
const norm = (v) => Math.hypot(v[0], v[1], v[2]);
const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];

function token() {
  return sessionStorage.getItem(TOKEN_KEY) || '';
}

function showTokenState() {
  const t = $(document, '#token-state');
  t.textContent = token() ? 'token set' : 'no token';
  t.className = 'badge ' + (token() ? 'on' : 'off');
}

function svg(tag, attrs, text) {
  const e = document.createElementNS(SVG_NS, tag);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  if (text !== undefined) e.textContent = text;
  return e;
}

function card(serial) {
  let s = suits.get(serial);
  if (s) return s;
  const el = $(document, '#suit-template').content.firstElementChild.cloneNode(true);
  el.dataset.serial = serial;
  $(el, '.serial').textContent = serial;
  for (const action of ['calibrate', 'push', 'cancel']) {
    $(el, '.' + action).addEventListener('click', () => act(serial, action));
  }
  $(el, '.history-box').addEventListener('toggle', () => loadHistory(serial));
  s = {el, samples: null, at_ms: 0, rate_hz: null, spark: [], history_op: -1, spark_op: -1};
  suits.set(serial, s);
  const main = $(document, '#suits');
  const after = [...suits.keys()].sort().find((k) => k > serial);
  main.insertBefore(el, after ? suits.get(after).el : null);
  $(document, '#empty').hidden = true;
  return s;
}

async function act(serial, action) {
  const s = suits.get(serial);
  const out = $(s.el, '.action-result');
  if (!token()) {
    out.textContent = 'Enter the token first (top right).';
    return;
  }
  out.textContent = action + ' ...';
  try {
    const r = await fetch('/api/devices/' + encodeURIComponent(serial) + '/' + action, {
      method: 'POST',
      headers: {'Authorization': 'Bearer ' + token()},
    });
    const j = await r.json();
    out.textContent = j.ok ? action + ': started' + (j.op ? ' (op ' + j.op + ')' : '')
                           : action + ' refused (' + r.status + '): ' + j.error.message;
    out.dataset.status = String(r.status);
  } catch (e) {
    out.textContent = action + ' failed: ' + e;
  }
}

function pushSpark(s, op) {
  if (op.op !== s.spark_op) {
    s.spark = [];
    s.spark_op = op.op;
  }
  const ex = op.excitation || {};
  if (!ex.available) return;
  s.spark.push({t: op.elapsed_s, hip: ex.hip ? ex.hip.score : 0, knee: ex.knee ? ex.knee.score : 0});
  if (s.spark.length > SPARK_POINTS) s.spark.shift();
}

// Excitation over the window: x is the window's time (0 to its length), y the meter's score (0 to 1).
function drawSpark(s, op) {
  const g = $(s.el, '.spark');
  g.replaceChildren();
  const y = (v) => 38 - 36 * Math.min(Math.max(v, 0), 1);
  const span = Math.max(op.window_s || 0, ...s.spark.map((p) => p.t), 1e-3);
  const target = (op.excitation || {}).target;
  if (typeof target === 'number') {
    g.append(svg('line', {x1: 0, x2: 240, y1: y(target), y2: y(target), class: 'spark-target'}));
  }
  for (const joint of ['hip', 'knee']) {
    const pts = s.spark.map((p) => (240 * p.t / span).toFixed(1) + ',' + y(p[joint]).toFixed(1));
    if (pts.length) g.append(svg('polyline', {points: pts.join(' '), class: 'spark-' + joint}));
  }
}

function resultOf(st) {
  const o = st.operation && st.operation.outcome;
  if (o && o.result) return o;
  return null;
}

function drawResult(el, outcome) {
  const body = $(el, '.result tbody');
  body.replaceChildren();
  if (!outcome) {
    $(el, '.outcome').textContent = 'No result in this window yet (the history has the earlier ones).';
    $(el, '.gate').textContent = '';
    return;
  }
  const r = outcome.result;
  const oc = $(el, '.outcome');
  oc.textContent = 'op ' + outcome.op + ': ' + outcome.outcome + (outcome.message ? ' - ' + outcome.message : '');
  oc.dataset.outcome = outcome.outcome;
  for (const name of VECTORS) {
    if (!r[name]) continue;
    const tr = document.createElement('tr');
    const sd = r.std && r.std[name] ? r.std[name] : null;
    const cells = [name, ...r[name].map((v) => fmt(1000 * v)), sd ? fmt(2000 * norm(sd)) : '-'];
    for (const c of cells) {
      const td = document.createElement('td');
      td.textContent = c;
      tr.append(td);
    }
    body.append(tr);
  }
  const gate = r.gate;
  const g = $(el, '.gate');
  g.replaceChildren();
  if (gate) {
    for (const joint of ['hip', 'knee']) {
      const j = gate[joint] || {};
      const span = document.createElement('span');
      span.className = 'verdict ' + (j.verdict === 'ok' ? 'good' : 'bad');
      span.dataset.joint = joint;
      span.textContent = joint + ': ' + (j.verdict || '?') + ' (2\u03c3 ' + fmt(1000 * j.accuracy_2sigma_m, 0) +
                         ' mm of ' + fmt(1000 * gate.max_2sigma_m, 0) + ')' +
                         (j.reason && j.reason !== 'none' ? ', ' + j.reason : '') + (j.hint ? ': ' + j.hint : '');
      g.append(span);
    }
  }
}

// The leg, to scale: hip centre at the top, the knee centre below it at the thigh's length (from l_mB and l_nB,
// both in IMU B's frame), IMU B at its place along and off the thigh line. A and C are drawn at their distances
// from their joint (their directions need the segments' orientations, which the result does not carry).
function drawLeg(el, r) {
  const g = $(el, '.leg');
  g.replaceChildren();
  if (!r || !r.l_mB || !r.l_nB) {
    g.append(svg('text', {x: 0, y: 100, class: 'leg-none', 'text-anchor': 'middle'}, 'no result yet'));
    return;
  }
  const thigh = sub(r.l_mB, r.l_nB);  // hip centre to knee centre
  const L = norm(thigh) || 1e-6;
  const k = 280 / L;  // px per m: the thigh is 280 px
  const along = dot(r.l_mB, thigh) / L;
  const off = Math.sqrt(Math.max(norm(r.l_mB) ** 2 - along ** 2, 0));
  const sd = (name) => (r.std && r.std[name] ? 2 * norm(r.std[name]) : 0);
  const hip = [0, 0];
  const knee = [0, L * k];
  const B = [off * k, along * k];
  const A = [0.6 * norm(r.l_mA) * k, -0.8 * norm(r.l_mA) * k];
  const C = [0.6 * norm(r.l_nC) * k, knee[1] + 0.8 * norm(r.l_nC) * k];
  g.append(svg('line', {x1: hip[0], y1: hip[1], x2: knee[0], y2: knee[1], class: 'bone'}));
  g.append(svg('line', {x1: knee[0], y1: knee[1], x2: 0, y2: knee[1] + 200, class: 'bone'}));
  for (const [p, q] of [[hip, A], [hip, B], [knee, C]]) {
    g.append(svg('line', {x1: p[0], y1: p[1], x2: q[0], y2: q[1], class: 'arm'}));
  }
  g.append(svg('circle', {cx: hip[0], cy: hip[1], r: Math.max(sd('l_mB') * k, 2), class: 'sigma'}));
  g.append(svg('circle', {cx: knee[0], cy: knee[1], r: Math.max(sd('l_nB') * k, 2), class: 'sigma'}));
  g.append(svg('circle', {cx: hip[0], cy: hip[1], r: 4, class: 'joint'}));
  g.append(svg('circle', {cx: knee[0], cy: knee[1], r: 4, class: 'joint'}));
  for (const [name, p] of [['A', A], ['B', B], ['C', C]]) {
    g.append(svg('rect', {x: p[0] - 9, y: p[1] - 9, width: 18, height: 18, rx: 3, class: 'imu'}));
    g.append(svg('text', {x: p[0], y: p[1] + 5, 'text-anchor': 'middle', class: 'imu-label'}, name));
  }
  g.append(svg('text', {x: -12, y: 5, 'text-anchor': 'end', class: 'label'}, 'hip'));
  g.append(svg('text', {x: -12, y: knee[1] + 5, 'text-anchor': 'end', class: 'label'}, 'knee'));
  g.append(svg('text', {x: -12, y: knee[1] / 2, 'text-anchor': 'end', class: 'label'}, fmt(L * 1000, 0) + ' mm'));
}

function update(st) {
  const s = card(st.serial);
  const el = s.el;
  const now = performance.now();
  const ing = st.ingest || {};
  if (s.samples !== null && now - s.at_ms > 900 && st.connected) {
    s.rate_hz = (ing.samples - s.samples) * 1000 / (now - s.at_ms);
  }
  if (s.samples === null || now - s.at_ms > 900) {
    s.samples = ing.samples;
    s.at_ms = now;
  }
  const conn = $(el, '.conn');
  conn.textContent = st.connected ? 'connected' : 'not connected';
  conn.className = 'conn badge ' + (st.connected ? 'on' : 'off');
  el.dataset.connected = String(!!st.connected);
  $(el, '.link').textContent = st.link || '-';
  const nominal = st.device ? st.device.sample_rate_hz : null;
  $(el, '.rate').textContent = (s.rate_hz === null ? '-' : fmt(s.rate_hz, 0)) + ' samples/s' +
                               (nominal ? ' (hub ' + nominal + ' Hz)' : '');
  $(el, '.samples').textContent = String(ing.samples);
  $(el, '.lost').textContent = ing.lost + ' (overrun ' + ing.lost_overrun + ', link ' + ing.lost_link + ', unsent ' +
                               ing.lost_unsent + ')';
  const ts = st.time_sync || {};
  $(el, '.sync').textContent = ts.valid ? 'valid, drift ' + fmt(ts.drift_ppm) + ' ppm, round trip ' + ts.min_rtt_us + ' us'
                                        : 'none';

  const op = st.operation || {};
  $(el, '.op').textContent = op.op ? '(op ' + op.op + ', ' + op.kind + ')' : '';
  const state = $(el, '.state');
  state.textContent = (op.state || '-') + (op.waiting_for_device ? ', waiting for the device' : '') +
                      (op.last_restart_reason ? ', restarted: ' + op.last_restart_reason : '');
  el.dataset.state = op.state || '';
  el.dataset.op = String(op.op || 0);
  const frac = op.window_s ? Math.min(op.elapsed_s / op.window_s, 1) : 0;
  $(el, '.progress-fill').style.width = (100 * frac).toFixed(1) + '%';
  $(el, '.progress-text').textContent = fmt(op.elapsed_s) + ' / ' + fmt(op.window_s) + ' s (at most ' +
                                        fmt(op.max_window_s) + ' s)';
  const ex = op.excitation || {};
  for (const joint of ['hip', 'knee']) {
    const m = $(el, '.meter[data-joint="' + joint + '"]');
    const j = ex.available ? ex[joint] : null;
    const score = j ? j.score : 0;
    $(m, '.fill').style.width = (100 * Math.min(score, 1)).toFixed(1) + '%';
    $(m, '.fill').className = 'fill ' + (j && j.sufficient ? 'good' : 'low');
    $(m, '.target').style.left = (100 * (ex.target || 0)).toFixed(1) + '%';
    $(m, '.score').textContent = j ? fmt(score, 2) : '-';
    m.dataset.score = j ? String(score) : '';
    $(m, '.advice').textContent = j ? (j.hint || (j.sufficient ? 'enough movement' : '')) : 'no data yet';
  }
  if (op.state === 'collecting') pushSpark(s, op);
  drawSpark(s, op);
  const outcome = resultOf(st);
  drawResult(el, outcome);
  drawLeg(el, outcome ? outcome.result : null);
  const done = op.outcome ? op.op : 0;
  if (done !== s.history_op && $(el, '.history-box').open) loadHistory(st.serial);
  s.history_op = done;
}

async function loadHistory(serial) {
  const s = suits.get(serial);
  if (!$(s.el, '.history-box').open) return;
  const r = await fetch('/api/devices/' + encodeURIComponent(serial) + '/history');
  const j = await r.json();
  if (!j.ok) return;
  const body = $(s.el, '.history tbody');
  body.replaceChildren();
  for (const h of [...j.show.history].reverse()) {
    const tr = document.createElement('tr');
    const v = h.verdict || {};
    const when = h.finished_unix_s ? new Date(1000 * h.finished_unix_s).toLocaleString() : '-';
    for (const c of [h.op, h.kind, when, h.outcome, v.hip || '-', v.knee || '-', h.message || '']) {
      const td = document.createElement('td');
      td.textContent = String(c);
      tr.append(td);
    }
    body.append(tr);
  }
}

function render(answer) {
  if (!answer.ok) return;
  for (const st of answer.status) update(st);
  $(document, '#count').textContent = answer.status.length + ' suit' + (answer.status.length === 1 ? '' : 's');
}

function connect() {
  const live = $(document, '#live');
  const es = new EventSource('/api/events');
  es.onopen = () => {
    live.textContent = 'live';
    live.className = 'badge on';
  };
  es.onmessage = (e) => render(JSON.parse(e.data));
  es.onerror = () => {
    live.textContent = 'reconnecting';
    live.className = 'badge off';
  };
}

function setupToken() {
  const form = $(document, '#token-form');
  $(document, '#token-button').addEventListener('click', () => {
    form.hidden = !form.hidden;
    if (!form.hidden) $(document, '#token-input').focus();
  });
  $(document, '#token-save').addEventListener('click', () => {
    const t = $(document, '#token-input').value.trim();
    if (t) sessionStorage.setItem(TOKEN_KEY, t);
    $(document, '#token-input').value = '';
    form.hidden = true;
    showTokenState();
  });
  $(document, '#token-clear').addEventListener('click', () => {
    sessionStorage.removeItem(TOKEN_KEY);
    showTokenState();
  });
  showTokenState();
}

setupToken();
connect();
