// aisc view: draws the world, robots, rays, blobs and controller state sent over /ws.
// window.aisView holds what was last drawn (world coordinates and canvas pixels per robot),
// so a test (or a curious user in the console) can read the page back.
"use strict";
const view = (window.aisView = { world: null, frame: null, drawn: {}, frames: 0, trails: {}, status: "connecting" });
const canvas = document.getElementById("world");
const ctx = canvas.getContext("2d");
const $ = (id) => document.getElementById(id);
const ROBOT_COLORS = ["#3fa7ff", "#ff9f3f", "#b36bff", "#4fd18b", "#ff5f7a"];
const KIND_STYLE = { wall: ["#1a1a1a", 3], obstacle: ["#3b3b3b", 3], block: [null, 4], marker: [null, 6] };
let ws = null, tf = null, dragging = false;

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
    if (msg.play_t !== undefined) {
      $("play").textContent = msg.playing ? "Pause" : "Play";
      if (!dragging) $("slider").value = msg.play_t;
      $("playtime").textContent = `${fmt(msg.play_t, 1)} / ${fmt(view.world ? view.world.duration : 0, 1)} s`;
    }
  }
  draw();
  panel();
}

function bounds() {
  const m = view.world && view.world.map;
  let x0 = 0, y0 = 0, x1 = 1, y1 = 1;
  if (m) {
    [x1, y1] = m.size_m;
    for (const [a, b, c, d] of m.segments_m) {
      x0 = Math.min(x0, a, c); y0 = Math.min(y0, b, d); x1 = Math.max(x1, a, c); y1 = Math.max(y1, b, d);
    }
  } else {
    for (const pts of Object.values(view.trails)) for (const [, x, y] of pts) {
      x0 = Math.min(x0, x - 1); y0 = Math.min(y0, y - 1); x1 = Math.max(x1, x + 1); y1 = Math.max(y1, y + 1);
    }
  }
  return [x0, y0, x1, y1];
}

function transform() {
  const W = canvas.width, H = canvas.height, margin = 16;
  const [x0, y0, x1, y1] = bounds();
  const s = Math.min((W - 2 * margin) / (x1 - x0), (H - 2 * margin) / (y1 - y0));
  const ox = (W - (x1 - x0) * s) / 2 - x0 * s, oy = (H + (y1 - y0) * s) / 2 + y0 * s;
  return { s, px: (x, y) => [ox + x * s, oy - y * s] };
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
  ctx.fillStyle = m ? hex(m.floor_color) : "#606060";
  ctx.fillRect(0, 0, canvas.width, canvas.height);
  if (!m) return;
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
  m.segments_m.forEach(([a, b, c, d], i) => {
    const [style, w] = KIND_STYLE[m.kinds[i]] || ["#000", 2];
    line([tf.px(a, b), tf.px(c, d)], style || hex(m.colors[i]), w);
  });
  for (const s of m.starts || []) {
    const [x, y] = tf.px(s.x, s.y);
    ctx.strokeStyle = "rgba(255,255,255,0.6)"; ctx.lineWidth = 1;
    ctx.beginPath(); ctx.moveTo(x - 4, y - 4); ctx.lineTo(x + 4, y + 4); ctx.moveTo(x + 4, y - 4); ctx.lineTo(x - 4, y + 4); ctx.stroke();
  }
}

function toWorld(X, Y, A, x, y) { return [X + Math.cos(A) * x - Math.sin(A) * y, Y + Math.sin(A) * x + Math.cos(A) * y]; }

function drawRobot(name, r, geom) {
  if (!r.pose) return;
  const [X, Y, A] = r.pose;
  const color = robotColor(name);
  const upTo = view.frame && view.frame.play_t !== undefined ? view.frame.play_t + 1e-6 : Infinity;
  const trail = (view.trails[name] || []).filter((p) => p[0] <= upTo).map(([, x, y]) => tf.px(x, y));
  line(trail.concat([tf.px(X, Y)]), color, 1.5);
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
  ctx.fillStyle = "#fff"; ctx.font = "12px system-ui"; ctx.fillText(name, cx + 8, cy - 8);
  view.drawn[name] = { x: X, y: Y, yaw: A, cx, cy, scale: tf.s, t: view.frame.t, seq: view.frame.seq };
}

function draw() {
  resize();
  if (!tf) tf = transform();
  drawWorld();
  const f = view.frame;
  if (!f) return;
  const geoms = (view.world && view.world.robots) || {};
  for (const [name, r] of Object.entries(f.robots)) drawRobot(name, r, geoms[name]);
  $("clock").textContent = `t = ${fmt(f.t, 1)} s, step ${f.seq}`;
  canvas.dataset.frames = view.frames;
  canvas.dataset.t = f.t;
}

function cell(k, v) { return `<tr><td>${k}</td><td>${v}</td></tr>`; }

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
      rows.push(cell("antigen", `${c.antigen} ${c.antigen_name.replace(/_/g, " ")}`));
      rows.push(cell("behaviour", `set ${c.chosen_set ?? "-"} (antigenic ${c.antigenic_set ?? "-"}), type ${c.behaviour_type ?? "-"}${c.idiotypic_difference ? ", idiotypic difference" : ""}`));
      rows.push(cell("network", `${c.controller}, e = ${fmt(c.difference_rate * 100, 1)} % over ${c.selections} selections, ${c.collisions} collisions`));
    }
    for (const [dev, ranges] of Object.entries(r.rangers || {}))
      rows.push(cell(dev, `<span class="ranges">${ranges.map((v) => fmt(v)).join(" ")}</span>`));
    out.push(`<h3 style="color:${robotColor(name)}">${name}</h3><table>${rows.join("")}</table>`);
    for (const [dev, b] of Object.entries(r.blobs || {}))
      out.push(`<div>${dev}: ${b.blobs.length} blobs</div><canvas class="camera" data-robot="${name}" data-dev="${dev}" width="${b.width * 3}" height="${b.height * 3}"></canvas>`);
  }
  $("panel").innerHTML = out.join("");
  for (const cam of document.querySelectorAll("canvas.camera")) {
    const b = f.robots[cam.dataset.robot].blobs[cam.dataset.dev];
    const g = cam.getContext("2d");
    g.fillStyle = "#111"; g.fillRect(0, 0, cam.width, cam.height);
    for (const blob of b.blobs) {
      g.strokeStyle = hex(blob.color); g.lineWidth = 2;
      g.strokeRect(blob.left * 3, blob.top * 3, (blob.right - blob.left + 1) * 3, (blob.bottom - blob.top + 1) * 3);
      g.fillStyle = hex(blob.color); g.font = "11px system-ui";
      g.fillText(`${blob.area} px${blob.range ? ", " + fmt(blob.range) + " m" : ""}`, blob.left * 3 + 2, Math.max(11, blob.top * 3 - 3));
    }
  }
}

$("play").onclick = () => send({ cmd: $("play").textContent === "Pause" ? "pause" : "play" });
$("slider").oninput = () => { dragging = true; send({ cmd: "seek", t: Number($("slider").value) }); };
$("slider").onchange = () => { dragging = false; };
$("speed").onchange = () => send({ cmd: "speed", x: Number($("speed").value) });
window.addEventListener("resize", () => { tf = null; draw(); });
connect();
