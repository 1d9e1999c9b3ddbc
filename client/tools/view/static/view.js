// aisc view: draws the world, robots, rays, blobs, camera and controller state sent over /ws,
// with plots of the immune network beside the map.
// window.aisView holds what was last drawn (world coordinates and canvas pixels per robot,
// the plots' point counts, the camera images), so a test (or a curious user in the console)
// can read the page back.
"use strict";
const view = (window.aisView = {
  world: null, frame: null, drawn: {}, frames: 0, trails: {}, history: {}, plots: {}, cameras: {},
  status: "connecting", zoom: 1, pan: [0, 0],
});
const canvas = document.getElementById("world");
const ctx = canvas.getContext("2d");
const $ = (id) => document.getElementById(id);
const ROBOT_COLORS = ["#3fa7ff", "#ff9f3f", "#b36bff", "#4fd18b", "#ff5f7a"];
const SET_COLORS = ["#4e9cff", "#ffb347", "#7bd88f", "#ff6b8b", "#c792ea", "#f7e26b", "#6bd6e0", "#bbbbbb"];
// Drawn in this order, so door signs (markers) and the block lie over walls and obstacles.
const KIND_ORDER = ["wall", "obstacle", "block", "marker"];
const KIND_STYLE = { wall: ["#1a1a1a", 3], obstacle: ["#4a4a4a", 3], block: [null, 4], marker: [null, 6] };
const TRAIL_FADE_S = 240; // [s] older trail fades to a ghost, so a long trial stays readable
const BEHAVIOURS = { 1: "wander one way", 2: "wander both ways", 3: "turn forwards", 4: "turn on the spot",
  5: "turn backwards", 6: "track the target" };
let ws = null, tf = null, drag = null;

const hex = (c) => "#" + (c >>> 0).toString(16).padStart(6, "0").slice(-6);
const fmt = (v, d = 2) => (v === null || v === undefined ? "-" : Number(v).toFixed(d));

function robotColor(name) {
  const names = Object.keys((view.world && view.world.robots) || {});
  const i = Math.max(0, names.indexOf(name));
  return ROBOT_COLORS[i % ROBOT_COLORS.length];
}

function connect() {
  ws = new WebSocket((location.protocol === "https:" ? "wss://" : "ws://") + location.host + "/ws");
  ws.onopen = () => setStatus("connected");
  ws.onmessage = (e) => handle(JSON.parse(e.data));
  ws.onclose = () => { setStatus("disconnected: retrying", true); setTimeout(connect, 1000); };
}

function setStatus(text, bad = false) {
  view.status = text;
  $("status").textContent = text;
  $("status").className = bad ? "bad" : "";
}

function send(obj) { if (ws && ws.readyState === 1) ws.send(JSON.stringify(obj)); }

function handle(msg) {
  if (msg.type === "world") {
    view.world = msg;
    view.trails = {};
    for (const [name, pts] of Object.entries(msg.trails || {})) view.trails[name] = pts.slice();
    view.history = {};
    for (const [name, pts] of Object.entries(msg.history || {})) view.history[name] = pts.slice();
    const info = msg.info;
    $("title").textContent = info && info.world ? `${info.world}` : "aisc view";
    $("mode").textContent = info ? `${info.mode}${info.mode === "realtime" ? " x" + info.speed : ""}, seed ${info.seed}, period ${info.period_s} s` : "";
    $("task").textContent = info && info.task ? info.task.description : "";
    if (msg.live === false) {
      $("controls").classList.add("on");
      $("slider").max = msg.duration;
      setStatus(`recording ${msg.recording}`);
    }
    tf = null;
  } else if (msg.type === "frame") {
    view.frame = msg;
    view.frames += 1;
    if (msg.trail) {
      for (const [name, pts] of Object.entries(msg.trail)) {
        const trail = (view.trails[name] = view.trails[name] || []);
        for (const p of pts) {
          if (trail.length && p[0] < trail[trail.length - 1][0]) trail.length = 0; // a reset
          trail.push(p);
        }
      }
    }
    if (view.world && view.world.live) {
      // Live: the newest controller state joins the history when it is a new one.
      for (const [name, r] of Object.entries(msg.robots)) {
        const c = r.ctl;
        if (!c) continue;
        const h = (view.history[name] = view.history[name] || []);
        const last = h[h.length - 1];
        if (last && c.time_s < last.t) h.length = 0;
        if (!last || c.time_s !== last.t || c.selections !== last.selections)
          h.push({ t: c.time_s, e: c.difference_rate, antigen: c.antigen, set: c.chosen_set, type: c.behaviour_type,
                   c: c.concentrations || [], stim: c.stimulation || [], supp: c.suppression || [], selections: c.selections });
      }
    }
    for (const [name, r] of Object.entries(msg.robots))
      for (const [dev, img] of Object.entries(r.camera || {})) loadCamera(name, dev, img);
    if (msg.play_t !== undefined) {
      $("play").textContent = msg.playing ? "Pause" : "Play";
      if (!drag || drag.kind !== "slider") $("slider").value = msg.play_t;
      $("playtime").textContent = `${fmt(msg.play_t, 1)} / ${fmt(view.world ? view.world.duration : 0, 1)} s`;
    }
  }
  draw();
  panel();
}

function loadCamera(name, dev, img) {
  const key = `${name}/${dev}`;
  const cam = (view.cameras[key] = view.cameras[key] || { image: new Image(), loaded: 0 });
  if (cam.src === img.png) return;
  cam.src = img.png; cam.width = img.width; cam.height = img.height; cam.t = img.t;
  cam.image.onload = () => { cam.loaded += 1; panelCameras(); };
  cam.image.src = img.png;
}

// ---- the map -----------------------------------------------------------------------------

function bounds() {
  const m = view.world && view.world.map;
  let x0 = Infinity, y0 = Infinity, x1 = -Infinity, y1 = -Infinity;
  if (m) {
    for (const [a, b, c, d] of m.segments_m) {
      x0 = Math.min(x0, a, c); y0 = Math.min(y0, b, d); x1 = Math.max(x1, a, c); y1 = Math.max(y1, b, d);
    }
  }
  for (const pts of Object.values(view.trails)) for (const [, x, y] of pts) {
    x0 = Math.min(x0, x - 0.5); y0 = Math.min(y0, y - 0.5); x1 = Math.max(x1, x + 0.5); y1 = Math.max(y1, y + 0.5);
  }
  if (!isFinite(x0)) return [0, 0, 1, 1];
  return [x0, y0, x1, y1];
}

function transform() {
  // Fit the world's walls (not its nominal size: a world's free margin wasted the canvas),
  // then the user's zoom about the canvas centre and pan.
  const W = canvas.width, H = canvas.height, margin = 24;
  const [x0, y0, x1, y1] = bounds();
  const fit = Math.min((W - 2 * margin) / Math.max(1e-6, x1 - x0), (H - 2 * margin) / Math.max(1e-6, y1 - y0));
  const s = fit * view.zoom;
  const cx = (x0 + x1) / 2, cy = (y0 + y1) / 2;
  const ox = W / 2 - cx * s + view.pan[0], oy = H / 2 + cy * s + view.pan[1];
  return { s, px: (x, y) => [ox + x * s, oy - y * s], world: (X, Y) => [(X - ox) / s, (oy - Y) / s] };
}

function resize() {
  const r = canvas.getBoundingClientRect();
  const w = Math.max(100, Math.round(r.width)), h = Math.max(100, Math.round(r.height));
  if (canvas.width !== w || canvas.height !== h) { canvas.width = w; canvas.height = h; tf = null; }
}

function line(pts, color, width, dash) {
  if (pts.length < 2) return;
  ctx.strokeStyle = color; ctx.lineWidth = width; ctx.setLineDash(dash || []);
  ctx.beginPath();
  ctx.moveTo(...pts[0]);
  for (const p of pts.slice(1)) ctx.lineTo(...p);
  ctx.stroke();
  ctx.setLineDash([]);
}

function drawWorld() {
  const m = view.world && view.world.map;
  ctx.fillStyle = "#2b2d30";
  ctx.fillRect(0, 0, canvas.width, canvas.height);
  if (!m) return;
  const [a0, b0] = tf.px(0, m.size_m[1]), [a1, b1] = tf.px(m.size_m[0], 0);
  ctx.fillStyle = hex(m.floor_color);
  ctx.fillRect(a0, b0, a1 - a0, b1 - b0);
  if (m.zone_m) {
    const [a, b, c, d] = m.zone_m;
    const [p, q] = tf.px(a, d), [r, t] = tf.px(c, b);
    ctx.fillStyle = "rgba(60, 220, 90, 0.28)"; ctx.fillRect(p, q, r - p, t - q);
    ctx.strokeStyle = "#3cdc5a"; ctx.lineWidth = 2; ctx.strokeRect(p, q, r - p, t - q);
  }
  if (m.block_center_m && m.block_reach_m > 0) {
    const [cx, cy] = tf.px(...m.block_center_m);
    ctx.strokeStyle = "rgba(255,255,255,0.5)"; ctx.setLineDash([4, 4]); ctx.lineWidth = 1;
    ctx.beginPath(); ctx.arc(cx, cy, m.block_reach_m * tf.s, 0, 2 * Math.PI); ctx.stroke(); ctx.setLineDash([]);
  }
  const info = view.world.info;
  if (info && info.task && info.task.route_m && info.task.route_m.length > 1)
    line(info.task.route_m.map(([x, y]) => tf.px(x, y)), "rgba(255,255,255,0.35)", 1, [2, 6]);
  for (const s of m.starts || []) {
    const [x, y] = tf.px(s.x, s.y);
    ctx.strokeStyle = "rgba(255,255,255,0.45)"; ctx.lineWidth = 1;
    ctx.beginPath(); ctx.moveTo(x - 4, y - 4); ctx.lineTo(x + 4, y + 4); ctx.moveTo(x + 4, y - 4); ctx.lineTo(x - 4, y + 4); ctx.stroke();
  }
  for (const kind of KIND_ORDER.concat(Object.keys(KIND_STYLE).filter((k) => !KIND_ORDER.includes(k)))) {
    m.segments_m.forEach(([a, b, c, d], i) => {
      if (m.kinds[i] !== kind) return;
      const [style, w] = KIND_STYLE[kind] || ["#000", 2];
      line([tf.px(a, b), tf.px(c, d)], style || hex(m.colors[i]), w);
    });
  }
}

function toWorld(X, Y, A, x, y) { return [X + Math.cos(A) * x - Math.sin(A) * y, Y + Math.sin(A) * x + Math.cos(A) * y]; }

function drawTrail(pts, color, now) {
  // Buckets of points by age, each stroked once with its own opacity: the newest is solid,
  // what is older than TRAIL_FADE_S fades to 12 %.
  if (pts.length < 2) return;
  const buckets = 12;
  const alphaOf = (t) => Math.max(0.12, 1 - (now - t) / TRAIL_FADE_S);
  let start = 0;
  while (start < pts.length - 1) {
    const a = alphaOf(pts[start][0]);
    const level = Math.round(a * buckets);
    let end = start + 1;
    while (end < pts.length - 1 && Math.round(alphaOf(pts[end][0]) * buckets) === level) end += 1;
    ctx.globalAlpha = level / buckets;
    line(pts.slice(start, end + 1).map((p) => tf.px(p[1], p[2])), color, 1.5);
    start = end;
  }
  ctx.globalAlpha = 1;
}

function drawRobot(name, r, geom) {
  if (!r.pose) return;
  const [X, Y, A] = r.pose;
  const color = robotColor(name);
  const upTo = view.frame && view.frame.play_t !== undefined ? view.frame.play_t + 1e-6 : Infinity;
  const trail = (view.trails[name] || []).filter((p) => p[0] <= upTo);
  drawTrail(trail.concat([[view.frame.t, X, Y]]), color, view.frame.t);
  for (const [dev, ranges] of Object.entries(r.rangers || {})) {
    const g = geom && geom.rangers[dev];
    if (!g) continue;
    g.poses.forEach(([sx, sy, sa], i) => {
      const range = ranges[i];
      if (range === undefined) return;
      const [ax, ay] = toWorld(X, Y, A, sx, sy);
      const hit = range < g.max_range_m - 1e-6;
      const ex = ax + Math.cos(A + sa) * range, ey = ay + Math.sin(A + sa) * range;
      line([tf.px(ax, ay), tf.px(ex, ey)], hit ? "rgba(255,170,40,0.85)" : "rgba(220,220,220,0.25)", 1);
      if (hit) {
        const [hx, hy] = tf.px(ex, ey);
        ctx.fillStyle = "#ffaa28"; ctx.fillRect(hx - 1.5, hy - 1.5, 3, 3);
      }
    });
  }
  const body = geom && geom.body ? geom.body : { size_x: 0.3, size_y: 0.3, pose: [0, 0, 0] };
  const hx = body.size_x / 2, hy = body.size_y / 2, [bx, by] = body.pose;
  const corners = [[hx, hy], [hx, -hy], [-hx, -hy], [-hx, hy]].map(([x, y]) => tf.px(...toWorld(X, Y, A, bx + x, by + y)));
  ctx.fillStyle = color + "99"; ctx.strokeStyle = color; ctx.lineWidth = 2;
  ctx.beginPath(); ctx.moveTo(...corners[0]); for (const c of corners.slice(1)) ctx.lineTo(...c); ctx.closePath(); ctx.fill(); ctx.stroke();
  const [cx, cy] = tf.px(X, Y), [fx, fy] = tf.px(...toWorld(X, Y, A, bx + hx * 1.3, by));
  line([[cx, cy], [fx, fy]], "#fff", 2);
  label(name, cx + 8, cy - 8, "#fff");
  view.drawn[name] = { x: X, y: Y, yaw: A, cx, cy, scale: tf.s, t: view.frame.t, seq: view.frame.seq };
}

function label(text, x, y, color) {
  ctx.font = "12px system-ui";
  const w = ctx.measureText(text).width;
  ctx.fillStyle = "rgba(0,0,0,0.6)"; ctx.fillRect(x - 2, y - 11, w + 4, 14);
  ctx.fillStyle = color; ctx.fillText(text, x, y);
}

function niceLength(metres) {
  const steps = [0.05, 0.1, 0.2, 0.25, 0.5, 1, 2, 2.5, 5, 10, 20, 50, 100];
  return steps.reduce((best, s) => (Math.abs(s - metres) < Math.abs(best - metres) ? s : best), steps[0]);
}

function drawScaleBar() {
  const len = niceLength(120 / tf.s);
  const px = len * tf.s, x = 16, y = canvas.height - 18;
  ctx.fillStyle = "rgba(0,0,0,0.55)"; ctx.fillRect(x - 6, y - 20, px + 60, 30);
  ctx.strokeStyle = "#fff"; ctx.lineWidth = 2;
  ctx.beginPath(); ctx.moveTo(x, y - 5); ctx.lineTo(x, y); ctx.lineTo(x + px, y); ctx.lineTo(x + px, y - 5); ctx.stroke();
  ctx.fillStyle = "#fff"; ctx.font = "12px system-ui";
  ctx.fillText(`${len} m`, x + px + 6, y + 1);
  view.scalebar = { metres: len, px };
}

function drawLegend() {
  const m = view.world && view.world.map;
  const items = [];
  if (m) {
    const has = (k) => m.kinds.includes(k);
    const color = (k) => { const i = m.kinds.indexOf(k); return i >= 0 ? hex(m.colors[i]) : "#888"; };
    if (has("wall")) items.push(["line", KIND_STYLE.wall[0], "wall"]);
    if (has("obstacle")) items.push(["line", KIND_STYLE.obstacle[0], "obstacle"]);
    if (has("marker")) items.push(["line", color("marker"), "door sign"]);
    if (has("block")) items.push(["line", color("block"), "target block"]);
    if (m.zone_m) items.push(["box", "rgba(60,220,90,0.6)", "goal zone"]);
    if ((m.starts || []).length) items.push(["cross", "rgba(255,255,255,0.7)", "start"]);
  }
  for (const name of Object.keys((view.frame && view.frame.robots) || {})) items.push(["line", robotColor(name), `${name} trail (fades)`]);
  items.push(["line", "rgba(255,170,40,0.9)", "sonar/IR: echo"], ["line", "rgba(220,220,220,0.5)", "no echo"]);
  const x = 12, y = 12, row = 16;
  ctx.font = "12px system-ui";
  const w = Math.max(...items.map((it) => ctx.measureText(it[2]).width)) + 44;
  // A mid-grey plate, so the dark wall swatch shows as well as the light ones.
  ctx.fillStyle = "rgba(96,98,102,0.92)"; ctx.fillRect(x, y, w, items.length * row + 10);
  items.forEach(([kind, color, text], i) => {
    const yy = y + 14 + i * row;
    ctx.strokeStyle = color; ctx.fillStyle = color; ctx.lineWidth = 3;
    if (kind === "line") { ctx.beginPath(); ctx.moveTo(x + 8, yy - 4); ctx.lineTo(x + 28, yy - 4); ctx.stroke(); }
    else if (kind === "box") ctx.fillRect(x + 10, yy - 10, 16, 10);
    else { ctx.lineWidth = 1; ctx.beginPath(); ctx.moveTo(x + 14, yy - 9); ctx.lineTo(x + 22, yy - 1); ctx.moveTo(x + 22, yy - 9); ctx.lineTo(x + 14, yy - 1); ctx.stroke(); }
    ctx.fillStyle = "#fff"; ctx.fillText(text, x + 36, yy);
  });
  view.legend = items.map((it) => it[2]);
}

function limitS() {
  const info = view.world && view.world.info;
  return info && info.task ? info.task.time_limit_s : null;
}

function draw() {
  resize();
  if (!tf) tf = transform();
  drawWorld();
  const f = view.frame;
  if (f) {
    const geoms = (view.world && view.world.robots) || {};
    for (const [name, r] of Object.entries(f.robots)) drawRobot(name, r, geoms[name]);
    const lim = limitS();
    $("clock").textContent = `t = ${fmt(f.t, 1)}${lim ? " / " + fmt(lim, 0) : ""} s, step ${f.seq}`;
    const bar = $("limitbar");
    if (lim) { bar.style.display = "inline-block"; bar.firstElementChild.style.width = `${Math.min(100, (100 * f.t) / lim)}%`; }
    canvas.dataset.frames = view.frames;
    canvas.dataset.t = f.t;
  }
  drawLegend();
  drawScaleBar();
}

// ---- the side panel ----------------------------------------------------------------------

function cell(k, v) { return `<tr><td>${k}</td><td>${v}</td></tr>`; }

function rangesGrid(ranges) {
  // One cell per reading, never broken inside a number.
  return `<div class="ranges">${ranges.map((v, i) => `<span title="#${i}">${fmt(v)}</span>`).join("")}</div>`;
}

function panel() {
  const f = view.frame;
  if (!f) return;
  const out = [];
  for (const [name, r] of Object.entries(f.robots)) {
    const rows = [];
    if (r.pose) rows.push(cell("pose", `${fmt(r.pose[0])} m, ${fmt(r.pose[1])} m, ${fmt((r.pose[2] * 180) / Math.PI, 0)}&deg;`));
    if (r.vel) rows.push(cell("speed", `${fmt(r.vel[0])} m/s, ${fmt(r.vel[1])} rad/s${r.stall ? ", STALL" : ""}`));
    if (r.task) rows.push(cell("task", `${r.task.complete ? "complete at " + fmt(r.task.complete_time_s, 1) + " s" : "running"}, ${r.task.contacts} contacts, ${fmt(r.task.distance_m)} m`));
    const c = r.ctl;
    if (c) {
      const type = c.behaviour_type ? `type ${c.behaviour_type} ${c.behaviour_name || BEHAVIOURS[c.behaviour_type] || ""}` : "-";
      rows.push(cell("antigen", `${c.antigen} ${c.antigen_name.replace(/_/g, " ")}`));
      rows.push(cell("behaviour", `set ${c.chosen_set ?? "-"} (antigenic ${c.antigenic_set ?? "-"}): ${type}${c.idiotypic_difference ? ", idiotypic difference" : ""}`));
      rows.push(cell("network", `${c.controller}, e = ${fmt(c.difference_rate * 100, 1)} % over ${c.selections} selections, ${c.collisions} collisions`));
    }
    out.push(`<h3 style="color:${robotColor(name)}">${name}</h3><table>${rows.join("")}</table>`);
    for (const [dev, ranges] of Object.entries(r.rangers || {})) out.push(`<div class="dev">${dev} (m)</div>${rangesGrid(ranges)}`);
    if ((view.history[name] || []).length || c) {
      out.push(`<div class="dev" id="plot-c-title-${name}">concentration c per set</div><canvas class="plot" id="plot-c-${name}" width="340" height="120"></canvas>`);
      out.push(`<div class="dev" id="plot-s-title-${name}">stimulation and suppression per set</div><canvas class="plot" id="plot-s-${name}" width="340" height="100"></canvas>`);
      out.push(`<div class="dev">idiotypic difference rate e</div><canvas class="plot" id="plot-e-${name}" width="340" height="80"></canvas>`);
    }
    const cams = new Set([...Object.keys(r.blobs || {}).map((d) => d.split("/")[1]), ...Object.keys(view.cameras).filter((k) => k.startsWith(name + "/")).map((k) => k.split("/")[2])]);
    for (const idx of cams) {
      const b = (r.blobs || {})[`blobfinder/${idx}`];
      const cam = view.cameras[`${name}/camera/${idx}`];
      const w = (cam && cam.width) || (b && b.width) || 80, h = (cam && cam.height) || (b && b.height) || 60;
      const what = `${cam ? "camera " + idx : "blobfinder " + idx + " (no image: aisd serve --image-hz)"}${b ? ", " + b.blobs.length + " blobs" : ""}`;
      out.push(`<div class="dev">${what}</div><canvas class="camera" data-robot="${name}" data-idx="${idx}" data-w="${w}" data-h="${h}" width="330" height="${Math.round((330 * h) / w)}"></canvas>`);
    }
  }
  $("panel").innerHTML = out.join("");
  panelCameras();
  for (const name of Object.keys(f.robots)) plots(name);
}

function panelCameras() {
  const f = view.frame;
  if (!f) return;
  for (const el of document.querySelectorAll("canvas.camera")) {
    const name = el.dataset.robot, idx = el.dataset.idx;
    const r = f.robots[name];
    const b = r && r.blobs ? r.blobs[`blobfinder/${idx}`] : null;
    const cam = view.cameras[`${name}/camera/${idx}`];
    const g = el.getContext("2d");
    const k = el.width / Number(el.dataset.w);
    g.fillStyle = "#111"; g.fillRect(0, 0, el.width, el.height);
    let drawn = false;
    if (cam && cam.loaded) { g.imageSmoothingEnabled = false; g.drawImage(cam.image, 0, 0, el.width, el.height); drawn = true; }
    const kb = b ? el.width / b.width : k;
    for (const blob of b ? b.blobs : []) {
      // A white-and-colour box and a label on a dark plate: legible on any image.
      const x = blob.left * kb, y = blob.top * kb, w = (blob.right - blob.left + 1) * kb, h = (blob.bottom - blob.top + 1) * kb;
      g.strokeStyle = "#fff"; g.lineWidth = 3; g.strokeRect(x, y, w, h);
      g.strokeStyle = hex(blob.color); g.lineWidth = 1.5; g.strokeRect(x, y, w, h);
      const text = `${blob.area} px${blob.range ? ", " + fmt(blob.range) + " m" : ""}`;
      g.font = "11px system-ui";
      const tw = g.measureText(text).width, ty = Math.max(12, y - 3);
      g.fillStyle = "rgba(0,0,0,0.75)"; g.fillRect(x, ty - 11, tw + 6, 14);
      g.fillStyle = "#fff"; g.fillText(text, x + 3, ty);
    }
    view.drawn[`${name}/camera/${idx}`] = { image: drawn, blobs: b ? b.blobs.length : 0, width: el.width, height: el.height };
  }
}

function historyUpTo(name) {
  const h = view.history[name] || [];
  const f = view.frame;
  if (f && f.play_t !== undefined) return h.filter((p) => (p.play_t === undefined ? p.t : p.play_t) <= f.play_t + 1e-6);
  return h;
}

function plot(el, series, { xmax, ymin, ymax, yfmt = (v) => fmt(v, 2), limit = null, top = 6 }) {
  const g = el.getContext("2d");
  const W = el.width, H = el.height, L = 38, R = 6, T = top, B = 16;
  g.fillStyle = "#1b1c1e"; g.fillRect(0, 0, W, H);
  if (!(ymax > ymin)) { ymax = ymin + 1; }
  const X = (t) => L + ((W - L - R) * t) / Math.max(1e-9, xmax), Y = (v) => H - B - ((H - T - B) * (v - ymin)) / (ymax - ymin);
  g.strokeStyle = "#555"; g.lineWidth = 1; g.strokeRect(L, T, W - L - R, H - T - B);
  g.fillStyle = "#aaa"; g.font = "10px system-ui";
  g.fillText(yfmt(ymax), 2, T + 8); g.fillText(yfmt(ymin), 2, H - B);
  g.fillText("0", L, H - 4); const xl = `${fmt(xmax, 0)} s`; g.fillText(xl, W - R - g.measureText(xl).width, H - 4);
  if (limit !== null && limit <= xmax) { g.strokeStyle = "#a44"; g.setLineDash([3, 3]); g.beginPath(); g.moveTo(X(limit), T); g.lineTo(X(limit), H - B); g.stroke(); g.setLineDash([]); }
  let n = 0;
  for (const s of series) {
    if (s.pts.length === 0) continue;
    g.strokeStyle = s.color; g.lineWidth = 1.5; g.setLineDash(s.dash || []);
    g.beginPath();
    s.pts.forEach(([t, v], i) => { const x = X(t), y = Y(v); if (i === 0) g.moveTo(x, y); else { g.lineTo(x, Y(s.pts[i - 1][1])); g.lineTo(x, y); } });
    const [tl] = s.pts[s.pts.length - 1];
    const now = view.frame ? Math.max(tl, view.frame.t) : tl;
    g.lineTo(X(Math.min(now, xmax)), Y(s.pts[s.pts.length - 1][1])); // the value holds until the next selection
    g.stroke(); g.setLineDash([]);
    if (s.pts.length < 400) { g.fillStyle = s.color; for (const [t, v] of s.pts) g.fillRect(X(t) - 1, Y(v) - 1, 2, 2); }
    n += s.pts.length;
  }
  return n;
}

function plots(name) {
  const h = historyUpTo(name);
  const lim = limitS();
  const tNow = h.length ? h[h.length - 1].t : 0;
  const xmax = Math.max(10, tNow, view.frame ? view.frame.t : 0) * 1.02;
  // c, alpha and delta are per antigen: follow the antigen presented now through the trial
  // (mixing antigens would jump at every presentation).
  const antigen = h.length ? h[h.length - 1].antigen : null;
  const ha = h.filter((p) => p.antigen === antigen);
  const sets = Math.max(0, ...ha.map((p) => p.c.length));
  const series = (key, dash) => Array.from({ length: sets }, (_, i) => ({
    color: SET_COLORS[i % SET_COLORS.length], dash, label: `set ${i + 1}`,
    pts: ha.filter((p) => p[key].length > i).map((p) => [p.t, p[key][i]]) }));
  const out = { c: 0, s: 0, e: 0, sets, antigen };
  const title = $(`plot-c-title-${name}`), stitle = $(`plot-s-title-${name}`);
  const an = antigen !== null ? `antigen ${antigen}` : "the presented antigen";
  if (title) title.textContent = `concentration c per set for ${an}, at each of its presentations`;
  if (stitle) stitle.innerHTML = `stimulation &alpha; (solid) and suppression &delta; (dashed) per set for ${an}`;
  const pc = $(`plot-c-${name}`), ps = $(`plot-s-${name}`), pe = $(`plot-e-${name}`);
  if (pc) {
    const cs = series("c");
    const vals = cs.flatMap((s) => s.pts.map((p) => p[1]));
    out.c = plot(pc, cs, { xmax, ymin: Math.min(0, ...vals), ymax: Math.max(1e-3, ...vals), limit: lim, top: 18 });
    const g = pc.getContext("2d"); g.font = "10px system-ui";
    cs.forEach((s, i) => { g.fillStyle = s.color; g.fillText(`set ${i + 1}`, 44 + i * 44, 12); });
    if (!sets) { g.fillStyle = "#888"; g.fillText(h.length ? "RL-only: no concentrations" : "no selection yet", 60, 60); }
  }
  if (ps) {
    const ss = series("stim").concat(series("supp", [4, 3]));
    const vals = ss.flatMap((s) => s.pts.map((p) => p[1]));
    out.s = plot(ps, ss, { xmax, ymin: Math.min(0, ...vals), ymax: Math.max(1e-6, ...vals), yfmt: (v) => Number(v).toExponential(0), limit: lim });
  }
  if (pe) out.e = plot(pe, [{ color: "#ddd", pts: h.map((p) => [p.t, p.e * 100]) }], { xmax, ymin: 0, ymax: 100, yfmt: (v) => `${fmt(v, 0)}%`, limit: lim });
  view.plots[name] = out;
}

// ---- controls ----------------------------------------------------------------------------

$("play").onclick = () => send({ cmd: $("play").textContent === "Pause" ? "pause" : "play" });
$("slider").oninput = () => { drag = { kind: "slider" }; send({ cmd: "seek", t: Number($("slider").value) }); };
$("slider").onchange = () => { drag = null; };
$("speed").onchange = () => send({ cmd: "speed", x: Number($("speed").value) });
window.addEventListener("resize", () => { tf = null; draw(); });

// Zoom about the cursor with the wheel, pan by dragging, double-click to fit again.
canvas.addEventListener("wheel", (e) => {
  e.preventDefault();
  if (!tf) return;
  const r = canvas.getBoundingClientRect();
  const X = e.clientX - r.left, Y = e.clientY - r.top;
  const [wx, wy] = tf.world(X, Y);
  view.zoom = Math.min(50, Math.max(0.2, view.zoom * Math.pow(1.2, -e.deltaY / 100)));
  tf = null; tf = transform();
  const [nx, ny] = tf.px(wx, wy);
  view.pan = [view.pan[0] + X - nx, view.pan[1] + Y - ny];
  tf = null; draw();
}, { passive: false });
canvas.addEventListener("mousedown", (e) => { drag = { kind: "pan", x: e.clientX, y: e.clientY, pan: view.pan.slice() }; });
window.addEventListener("mousemove", (e) => {
  if (!drag || drag.kind !== "pan") return;
  view.pan = [drag.pan[0] + e.clientX - drag.x, drag.pan[1] + e.clientY - drag.y];
  tf = null; draw();
});
window.addEventListener("mouseup", () => { if (drag && drag.kind === "pan") drag = null; });
canvas.addEventListener("dblclick", () => { view.zoom = 1; view.pan = [0, 0]; tf = null; draw(); });
connect();
