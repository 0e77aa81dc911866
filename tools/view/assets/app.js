// maploc view: draws the frames of /api/events (server-sent events) on a canvas. Plain script, no
// library, no request to any host but the one that served the page.
'use strict';

const STATES = ['NOT_INITIALIZED', 'INITIALIZING', 'OK', 'OFF_ROAD', 'REINIT'];
const K95 = Math.sqrt(5.991);  // chi-square 2 dof, 95 %: ellipse half-axes = K95 * sqrt(eigenvalue)

const view = { cx: 0, cy: 0, scale: 2, follow: true, zoomed: false };  // scale [px/m]
const data = { roads: [], bbox: null, frame: null, trails: { mcl: [], smoothed: [], truth: [] } };
// What the page has seen; a test reads #pose-updates (or window.maplocView) through the DOM.
const stats = { frames: 0, poseUpdates: 0, lastMclSeq: null };
window.maplocView = stats;

const canvas = document.getElementById('canvas');
const ctx = canvas.getContext('2d');
const $ = (id) => document.getElementById(id);
let seeking = false;
let drawPending = false;

function resize() {
  const r = canvas.parentElement.getBoundingClientRect();
  const dpr = window.devicePixelRatio || 1;
  canvas.width = Math.max(1, Math.round(r.width * dpr));
  canvas.height = Math.max(1, Math.round(r.height * dpr));
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  requestDraw();
}

function sx(x) { return (x - view.cx) * view.scale + canvas.clientWidth / 2; }
function sy(y) { return canvas.clientHeight / 2 - (y - view.cy) * view.scale; }

function fit() {
  const b = data.bbox;
  if (!b || b[2] <= b[0]) return;
  view.cx = (b[0] + b[2]) / 2;
  view.cy = (b[1] + b[3]) / 2;
  view.scale = 0.9 * Math.min(canvas.clientWidth / (b[2] - b[0]), canvas.clientHeight / (b[3] - b[1]));
}

function polyline(xy, color, width) {
  if (xy.length < 4) return;
  ctx.strokeStyle = color;
  ctx.lineWidth = width;
  ctx.beginPath();
  ctx.moveTo(sx(xy[0]), sy(xy[1]));
  for (let i = 2; i < xy.length; i += 2) ctx.lineTo(sx(xy[i]), sy(xy[i + 1]));
  ctx.stroke();
}

// Covariance (xx, xy, yy) [m^2] -> 95 % ellipse.
function ellipse(x, y, cxx, cxy, cyy, color, fill) {
  if (!(cxx >= 0 && cyy >= 0)) return;
  const m = (cxx + cyy) / 2, d = Math.sqrt(((cxx - cyy) / 2) ** 2 + cxy * cxy);
  const l1 = Math.max(m + d, 0), l2 = Math.max(m - d, 0);
  const ang = 0.5 * Math.atan2(2 * cxy, cxx - cyy);
  const a = Math.max(K95 * Math.sqrt(l1) * view.scale, 1), b = Math.max(K95 * Math.sqrt(l2) * view.scale, 1);
  ctx.beginPath();
  ctx.ellipse(sx(x), sy(y), a, b, -ang, 0, 2 * Math.PI);
  if (fill) { ctx.fillStyle = fill; ctx.fill(); }
  ctx.strokeStyle = color;
  ctx.lineWidth = 1.5;
  ctx.stroke();
}

function vehicle(p, color, size) {
  const x = sx(p.x), y = sy(p.y), c = Math.cos(p.h), s = Math.sin(p.h);
  const pt = (f, l) => [x + (f * c - l * s) * size, y - (f * s + l * c) * size];
  ctx.beginPath();
  ctx.moveTo(...pt(1.2, 0));
  ctx.lineTo(...pt(-0.7, 0.6));
  ctx.lineTo(...pt(-0.4, 0));
  ctx.lineTo(...pt(-0.7, -0.6));
  ctx.closePath();
  ctx.fillStyle = color;
  ctx.fill();
  ctx.strokeStyle = '#fff';
  ctx.lineWidth = 1;
  ctx.stroke();
}

function scaleBar() {
  const target = 120 / view.scale;  // metres in ~120 px
  const p = Math.pow(10, Math.floor(Math.log10(target)));
  const m = [1, 2, 5, 10].map((k) => k * p).filter((v) => v <= target).pop() || p;
  const w = m * view.scale, x = 12, y = canvas.clientHeight - 14;
  ctx.strokeStyle = '#222';
  ctx.lineWidth = 2;
  ctx.beginPath();
  ctx.moveTo(x, y - 5); ctx.lineTo(x, y); ctx.lineTo(x + w, y); ctx.lineTo(x + w, y - 5);
  ctx.stroke();
  ctx.fillStyle = '#222';
  ctx.font = '12px system-ui, sans-serif';
  ctx.fillText(m >= 1000 ? m / 1000 + ' km' : m + ' m', x + w + 6, y);
}

function draw() {
  drawPending = false;
  const f = data.frame;
  if (view.follow && f) {
    const p = f.mcl && f.mcl.state > 0 ? f.mcl : (f.smoothed || f.truth || f.mcl);
    if (p) {
      view.cx = p.x; view.cy = p.y;
      if (!view.zoomed) { view.scale = Math.max(view.scale, 2); view.zoomed = true; }  // street level once
    }
  }
  ctx.fillStyle = '#f4f4f1';
  ctx.fillRect(0, 0, canvas.clientWidth, canvas.clientHeight);
  ctx.lineCap = 'round';
  ctx.lineJoin = 'round';
  const roadWidth = Math.min(Math.max(6 * view.scale, 1.5), 40);  // ~6 m wide roads
  for (const r of data.roads) polyline(r, '#b9b9b0', roadWidth);
  for (const r of data.roads) polyline(r, '#ffffff', Math.max(roadWidth - 2, 1));
  polyline(data.trails.truth, '#2ca02c', 2);
  polyline(data.trails.smoothed, '#1f77b4', 2);
  polyline(data.trails.mcl, '#d62728', 1.5);
  if (!f) { scaleBar(); return; }
  const pr = f.particles;
  ctx.fillStyle = 'rgba(255,159,28,0.55)';
  for (let i = 0; i < pr.x.length; ++i) ctx.fillRect(sx(pr.x[i]) - 1.5, sy(pr.y[i]) - 1.5, 3, 3);
  for (const q of f.places) {  // [x, y, confidence, probability, confident, t_us]
    const r = 3 + 9 * Math.min(Math.max(q[2], 0), 1);
    ctx.beginPath();
    ctx.arc(sx(q[0]), sy(q[1]), r, 0, 2 * Math.PI);
    ctx.strokeStyle = '#9467bd';
    ctx.lineWidth = 1.5;
    if (q[4]) { ctx.fillStyle = 'rgba(148,103,189,0.35)'; ctx.fill(); }
    ctx.stroke();
  }
  for (const q of f.features) {  // [x, y, cxx, cxy, cyy, feature_id]
    ellipse(q[0], q[1], q[2], q[3], q[4], '#8c564b', null);
    ctx.fillStyle = '#8c564b';
    ctx.fillRect(sx(q[0]) - 3, sy(q[1]) - 3, 6, 6);
  }
  for (const q of f.landmarks) {  // [x, y, cxx, cxy, cyy, track_id]
    ellipse(q[0], q[1], q[2], q[3], q[4], '#17becf', null);
    const x = sx(q[0]), y = sy(q[1]);
    ctx.strokeStyle = '#17becf';
    ctx.lineWidth = 2;
    ctx.beginPath();
    ctx.moveTo(x - 4, y - 4); ctx.lineTo(x + 4, y + 4); ctx.moveTo(x - 4, y + 4); ctx.lineTo(x + 4, y - 4);
    ctx.stroke();
  }
  const size = Math.min(Math.max(2.5 * view.scale, 7), 30);
  if (f.truth) vehicle(f.truth, '#2ca02c', size);
  if (f.smoothed) {
    ellipse(f.smoothed.x, f.smoothed.y, f.smoothed.cov[0], f.smoothed.cov[1], f.smoothed.cov[2], '#1f77b4', null);
    vehicle(f.smoothed, '#1f77b4', size);
  }
  if (f.mcl) {
    ellipse(f.mcl.x, f.mcl.y, f.mcl.cov[0], f.mcl.cov[1], f.mcl.cov[2], '#d62728', 'rgba(214,39,40,0.12)');
    vehicle(f.mcl, '#d62728', size);
  }
  scaleBar();
}

function requestDraw() {
  if (!drawPending) { drawPending = true; requestAnimationFrame(draw); }
}

function fmtTime(f) {
  if (f.live) return 't = ' + new Date(f.t_us / 1000).toISOString().replace('T', ' ').slice(0, 21) + ' (live)';
  return 'log t = ' + f.t_rel_s.toFixed(1) + ' / ' + f.duration_s.toFixed(1) + ' s  (' +
         new Date(f.t_us / 1000).toISOString().replace('T', ' ').slice(0, 19) + ')';
}

function cell(v, bad) { return '<td' + (bad ? ' class="bad"' : '') + '>' + v + '</td>'; }
function esc(s) { return String(s).replace(/[&<>"]/g, (c) => ({ '&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;' }[c])); }

function panel(f) {
  const m = f.mcl, rows = [];
  if (m) {
    rows.push('<tr><td>MCL state</td>' + cell(STATES[m.state] || m.state, m.state !== 2) + '</tr>');
    rows.push('<tr><td>x, y [m]</td><td>' + m.x.toFixed(1) + ', ' + m.y.toFixed(1) + '</td></tr>');
    rows.push('<tr><td>heading [deg]</td><td>' + (m.h * 180 / Math.PI).toFixed(1) + '</td></tr>');
    rows.push('<tr><td>&sigma; x, y [m]</td><td>' + Math.sqrt(m.cov[0]).toFixed(2) + ', ' +
              Math.sqrt(m.cov[2]).toFixed(2) + '</td></tr>');
    rows.push('<tr><td>on road / ESS</td><td>' + (m.on_road ? 'yes' : 'no') + ' / ' + m.ess + '</td></tr>');
  }
  if (m && f.truth) {
    const e = Math.hypot(m.x - f.truth.x, m.y - f.truth.y);
    rows.push('<tr><td>error to truth [m]</td>' + cell(e.toFixed(2), e > 10) + '</tr>');
  }
  $('est').innerHTML = rows.join('') || '<tr><td class="dim">no POSE_MCL yet</td></tr>';
  $('particles').textContent = f.particles.x.length + ' / ' + f.particles.total;
  $('places').textContent = f.counts.place_match;
  $('lm').textContent = f.landmarks.length + ' / ' + f.features.length;
  if (f.health.length) {
    let h = '<tr><th>module</th><th>p99 ms</th><th>miss</th><th>drop</th><th>gap</th></tr>';
    for (const s of f.health) {
      const late = s.period_ms > 0 && s.step_p99_ms > s.period_ms;
      h += '<tr class="module' + (s.silent ? ' bad" title="no STATS for ' + s.since_report_s + ' s"' : '"') + '><td>' +
           esc(s.module) + (s.silent ? ' (silent)' : '') + '</td>' + cell(s.step_p99_ms.toFixed(2), late) +
           cell(s.misses, s.misses > 0) + cell(s.drops, s.drops > 0) + cell(s.gaps, s.gaps > 0) + '</tr>';
      if (s.stale) h += '<tr><td colspan="5" class="bad">stale: ' + esc(s.stale) + '</td></tr>';
    }
    $('health').innerHTML = h;
  }
}

function onFrame(f) {
  stats.frames += 1;
  if (f.mcl && f.mcl.seq !== stats.lastMclSeq) { stats.poseUpdates += 1; stats.lastMclSeq = f.mcl.seq; }
  for (const k of ['mcl', 'smoothed', 'truth']) {
    const t = f.trails[k];
    if (t.reset) data.trails[k] = t.xy.slice();
    else for (const v of t.xy) data.trails[k].push(v);
  }
  data.frame = f;
  document.body.classList.toggle('live', !!f.live);
  $('pose-updates').textContent = stats.poseUpdates;
  $('frames').textContent = stats.frames;
  $('time').textContent = fmtTime(f);
  $('play').innerHTML = f.playing ? '&#10074;&#10074;' : '&#9654;';
  if (!f.live && !seeking) { $('seek').max = f.duration_s; $('seek').value = f.t_rel_s; }
  if (!f.live) setSpeed(f.speed);
  panel(f);
  requestDraw();
}

function setSpeed(v) {
  const sel = $('speed');
  if (Number(sel.value) === v) return;
  if (![...sel.options].some((o) => Number(o.value) === v)) sel.add(new Option(v + '\u00d7', String(v)));
  sel.value = String(v);
}

function control(q) { fetch('/api/control?' + q, { method: 'POST' }); }

function connect() {
  const es = new EventSource('/api/events');
  es.onopen = () => { $('conn').className = 'ok'; $('conn').textContent = 'connected'; };
  es.onmessage = (e) => onFrame(JSON.parse(e.data));
  es.onerror = () => { $('conn').className = 'bad'; $('conn').textContent = 'disconnected'; };
}

function setupInput() {
  let drag = null;
  canvas.addEventListener('mousedown', (e) => { drag = [e.clientX, e.clientY]; canvas.style.cursor = 'grabbing'; });
  window.addEventListener('mouseup', () => { drag = null; canvas.style.cursor = 'grab'; });
  window.addEventListener('mousemove', (e) => {
    if (!drag) return;
    view.cx -= (e.clientX - drag[0]) / view.scale;
    view.cy += (e.clientY - drag[1]) / view.scale;
    drag = [e.clientX, e.clientY];
    view.follow = false;
    $('follow').checked = false;
    requestDraw();
  });
  canvas.addEventListener('wheel', (e) => {
    e.preventDefault();
    const r = canvas.getBoundingClientRect();
    const mx = e.clientX - r.left, my = e.clientY - r.top;
    const wx = view.cx + (mx - canvas.clientWidth / 2) / view.scale, wy = view.cy - (my - canvas.clientHeight / 2) / view.scale;
    view.scale = Math.min(Math.max(view.scale * Math.exp(-e.deltaY * 0.0015), 0.01), 200);
    view.zoomed = true;
    if (!view.follow) {  // zoom about the cursor; following keeps the vehicle centred
      view.cx = wx - (mx - canvas.clientWidth / 2) / view.scale;
      view.cy = wy + (my - canvas.clientHeight / 2) / view.scale;
    }
    requestDraw();
  }, { passive: false });
  $('follow').addEventListener('change', (e) => { view.follow = e.target.checked; requestDraw(); });
  $('fit').addEventListener('click', () => { view.follow = false; $('follow').checked = false; fit(); requestDraw(); });
  $('play').addEventListener('click', () => control(data.frame && data.frame.playing ? 'pause' : 'play'));
  $('speed').addEventListener('change', (e) => control('speed=' + e.target.value));
  $('seek').addEventListener('input', () => { seeking = true; });
  $('seek').addEventListener('change', (e) => { seeking = false; control('seek=' + e.target.value); });
  window.addEventListener('keydown', (e) => {
    if (e.code === 'Space' && e.target === document.body) { e.preventDefault(); $('play').click(); }
  });
  window.addEventListener('resize', resize);
}

setupInput();
resize();
fetch('/api/map').then((r) => r.json()).then((m) => {
  data.roads = m.roads;
  data.bbox = m.bbox;
  if (!data.frame) fit();
  requestDraw();
}).finally(connect);
