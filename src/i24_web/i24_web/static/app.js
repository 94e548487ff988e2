// i24 live: draws what i24-web sends on /ws (no other request leaves the page).
// The body's data attributes tell a test what is on screen: data-stamp (s) of the tracks
// drawn, data-drawn (how many footprints), data-frames (updates received).
"use strict";

const EB = "#1565c0", WB = "#ef6c00";
// follow: the road view fits the tracks at every update until the user pans or zooms
const state = { tracks: null, points: [], historyS: 120, frames: 0, view: null, drag: null,
                follow: true };
const road = document.getElementById("road");
const tip = document.getElementById("tooltip");

function connect() {
  const ws = new WebSocket(`ws://${location.host}/ws`);
  ws.onopen = () => { document.body.dataset.connected = "1"; setStatus("live"); };
  ws.onclose = () => {
    document.body.dataset.connected = "0";
    setStatus("disconnected: retrying");
    setTimeout(connect, 1000);
  };
  ws.onmessage = (event) => {
    const msg = JSON.parse(event.data);
    if (msg.type === "history") {
      state.historyS = msg.history_s;
      state.points = msg.points;
      document.getElementById("history-s").textContent = String(msg.history_s);
      for (const [id, d] of [["ts-eb", 1], ["ts-wb", -1]]) {
        drawTimeSpace(document.getElementById(id), d, state.points);
      }
    } else if (msg.type === "frame") {
      onFrame(msg);
    }
  };
}

function setStatus(text) { document.getElementById("status").textContent = text; }

function onFrame(msg) {
  state.frames += 1;
  if (msg.tracks) state.tracks = msg.tracks;
  for (const p of msg.points) state.points.push(p);
  if (state.points.length) {
    const newest = state.points[state.points.length - 1].t;
    while (state.points.length && state.points[0].t < newest - state.historyS) state.points.shift();
  }
  drawRoad();
  if (msg.points.length) {                          // new history points: every 0.5 s
    drawTimeSpace(document.getElementById("ts-eb"), 1, msg.points);
    drawTimeSpace(document.getElementById("ts-wb"), -1, msg.points);
  }
  if (state.frames % 5 === 1) drawHealth(msg.health, msg.homographies);   // 2 Hz
  if (msg.camera) drawCamera(msg.camera);
  const t = state.tracks;
  document.getElementById("summary").textContent = t
    ? `t = ${t.stamp.toFixed(1)} s, ${t.n} tracks, ${msg.clients} page(s)` : "no tracks yet";
  document.body.dataset.frames = String(state.frames);
}

// -- road view: x right, y up (EB, y > 0, above the median) ------------------------------
function fitView() {
  const t = state.tracks;
  let x0 = 0, x1 = 1000;
  if (t && t.n) {
    x0 = Math.min(...t.x) - 100;
    x1 = Math.max(...t.x) + 100;
  }
  state.view = { x0, x1, y0: -90, y1: 90 };
}

function toScreen(x, y) {
  const v = state.view;
  return [(x - v.x0) / (v.x1 - v.x0) * road.width, (v.y1 - y) / (v.y1 - v.y0) * road.height];
}

function toRoad(px, py) {
  const v = state.view;
  return [v.x0 + px / road.width * (v.x1 - v.x0), v.y1 - py / road.height * (v.y1 - v.y0)];
}

function footprint(t, k) {
  // back-bottom-centre x; the box spans x .. x + l * d along the road
  const a = t.x[k], b = t.x[k] + t.l[k] * t.d[k];
  return [Math.min(a, b), Math.max(a, b), t.y[k] - t.w[k] / 2, t.y[k] + t.w[k] / 2];
}

function drawRoad() {
  const ctx = road.getContext("2d");
  if (!state.view || state.follow) fitView();
  ctx.clearRect(0, 0, road.width, road.height);
  ctx.strokeStyle = "#bbb";
  for (const y of [0, 12, -12]) {            // the median and the yellow lines
    const [, py] = toScreen(0, y);
    ctx.setLineDash(y === 0 ? [] : [6, 6]);
    ctx.beginPath(); ctx.moveTo(0, py); ctx.lineTo(road.width, py); ctx.stroke();
  }
  ctx.setLineDash([]);
  const t = state.tracks;
  let drawn = 0;
  if (t) {
    // one path per colour: confirmed solid, tentative / lost faint
    for (const [direction, confirmed] of [[1, true], [1, false], [-1, true], [-1, false]]) {
      ctx.beginPath();
      for (let k = 0; k < t.n; k++) {
        if ((t.d[k] > 0) !== (direction > 0) || (t.s[k] === 1) !== confirmed) continue;
        const [xa, xb, ya, yb] = footprint(t, k);
        const [p0, q0] = toScreen(xa, yb), [p1, q1] = toScreen(xb, ya);
        ctx.rect(p0, q0, Math.max(p1 - p0, 1), Math.max(q1 - q0, 1));
        drawn += 1;
      }
      ctx.fillStyle = direction > 0 ? EB : WB;
      ctx.globalAlpha = confirmed ? 0.9 : 0.4;
      ctx.fill();
    }
    ctx.globalAlpha = 1;
    document.body.dataset.stamp = t.stamp.toFixed(3);
  }
  document.body.dataset.drawn = String(drawn);
}

function trackAt(px, py) {
  const t = state.tracks;
  if (!t || !state.view) return -1;
  const [x, y] = toRoad(px, py);
  for (let k = 0; k < t.n; k++) {
    const [xa, xb, ya, yb] = footprint(t, k);
    if (x >= xa && x <= xb && y >= ya && y <= yb) return k;
  }
  return -1;
}

function canvasPoint(event) {
  const r = road.getBoundingClientRect();
  return [(event.clientX - r.left) * road.width / r.width,
          (event.clientY - r.top) * road.height / r.height];
}

road.addEventListener("mousemove", (event) => {
  const [px, py] = canvasPoint(event);
  if (state.drag) {
    const [x, y] = toRoad(px, py), [x0, y0] = state.drag;
    const v = state.view;
    v.x0 -= x - x0; v.x1 -= x - x0; v.y0 -= y - y0; v.y1 -= y - y0;
    drawRoad();
    return;
  }
  const k = trackAt(px, py);
  if (k < 0) { tip.hidden = true; return; }
  const t = state.tracks;
  tip.textContent = `id ${t.id[k]} · ${(Math.abs(t.v[k]) * 0.6818).toFixed(0)} mph · ` +
    `${t.d[k] > 0 ? "EB" : "WB"}`;
  tip.style.left = `${event.offsetX + 12}px`;
  tip.style.top = `${event.offsetY + 40}px`;
  tip.hidden = false;
});
road.addEventListener("mousedown", (event) => {
  state.follow = false;
  state.drag = toRoad(...canvasPoint(event));
});
window.addEventListener("mouseup", () => { state.drag = null; });
road.addEventListener("dblclick", () => { state.follow = true; drawRoad(); });
road.addEventListener("wheel", (event) => {
  event.preventDefault();
  state.follow = false;
  const [x, y] = toRoad(...canvasPoint(event));
  const f = event.deltaY > 0 ? 1.25 : 0.8, v = state.view;
  state.view = { x0: x + (v.x0 - x) * f, x1: x + (v.x1 - x) * f,
                 y0: y + (v.y0 - y) * f, y1: y + (v.y1 - y) * f };
  drawRoad();
}, { passive: false });

// -- time-space: time right, x up ---------------------------------------------------------
// Drawn incrementally: at each update the canvas scrolls left by the time passed (whole
// pixels) and only the new points are drawn; it is redrawn whole only when a point falls
// outside its x range (or on the first points).
const timeSpace = { 1: null, [-1]: null };      // per direction: the canvas's x and t range

function timeSpaceRange(direction) {
  let x0 = Infinity, x1 = -Infinity;
  for (const p of state.points) {
    for (let k = 0; k < p.x.length; k++) {
      if (p.d[k] !== direction) continue;
      if (p.x[k] < x0) x0 = p.x[k];
      if (p.x[k] > x1) x1 = p.x[k];
    }
  }
  if (!(x1 > x0)) return null;
  const pad = 0.05 * (x1 - x0);
  return { x0: x0 - pad, x1: x1 + pad };
}

function plotPoints(canvas, view, points, direction) {
  const ctx = canvas.getContext("2d"), pxPerS = canvas.width / state.historyS;
  const sy = canvas.height / (view.x1 - view.x0);
  ctx.fillStyle = direction > 0 ? EB : WB;
  ctx.beginPath();
  let n = 0;
  for (const p of points) {
    const px = canvas.width - (view.t1 - p.t) * pxPerS;
    for (let k = 0; k < p.x.length; k++) {
      if (p.d[k] !== direction) continue;
      ctx.rect(px, canvas.height - (p.x[k] - view.x0) * sy, 2, 2);
      n += 1;
    }
  }
  ctx.fill();
  return n;
}

function labelTimeSpace(canvas, view) {
  document.getElementById(`${canvas.id}-range`).textContent =
    `x ${view.x0.toFixed(0)} to ${view.x1.toFixed(0)} ft`;
}

function drawTimeSpace(canvas, direction, fresh) {
  const pts = state.points;
  if (!pts.length) return;
  const t1 = pts[pts.length - 1].t;
  let view = timeSpace[direction];
  const outside = view && fresh.some((p) => p.x.some(
    (x, k) => p.d[k] === direction && (x < view.x0 || x > view.x1)));
  const ctx = canvas.getContext("2d");
  if (!view || outside || fresh === pts) {
    const range = timeSpaceRange(direction);
    if (!range) return;
    view = timeSpace[direction] = { ...range, t1, n: 0 };
    ctx.clearRect(0, 0, canvas.width, canvas.height);
    view.n = plotPoints(canvas, view, pts, direction);
    labelTimeSpace(canvas, view);
  } else {
    const pxPerS = canvas.width / state.historyS;
    const shift = Math.round((t1 - view.t1) * pxPerS);
    if (shift > 0) {
      ctx.globalCompositeOperation = "copy";       // scroll left by whole pixels
      ctx.drawImage(canvas, -shift, 0);
      ctx.globalCompositeOperation = "source-over";
      view.t1 += shift / pxPerS;
    }
    view.n += plotPoints(canvas, view, fresh, direction);
  }
  canvas.dataset.points = String(view.n);
}

// -- camera view: the frame, its boxes, the tracks projected back ---------------------------
// corner order fbr, fbl, bbr, bbl, ftr, ftl, btr, btl: bottom 0-3, top 4-7
const EDGES = [[0, 1], [1, 3], [3, 2], [2, 0], [4, 5], [5, 7], [7, 6], [6, 4],
               [0, 4], [1, 5], [2, 6], [3, 7]];

function wireframe(ctx, corners, color) {
  ctx.strokeStyle = color;
  ctx.beginPath();
  for (const [a, b] of EDGES) {
    ctx.moveTo(corners[a][0], corners[a][1]);
    ctx.lineTo(corners[b][0], corners[b][1]);
  }
  ctx.stroke();
}

function drawCamera(view) {
  const canvas = document.getElementById("camera");
  document.getElementById("camera-view").hidden = false;
  document.getElementById("camera-name").textContent = view.camera;
  const image = new Image();
  image.onload = () => {
    canvas.width = image.naturalWidth;
    canvas.height = image.naturalHeight;
    const ctx = canvas.getContext("2d");
    ctx.drawImage(image, 0, 0);
    ctx.lineWidth = Math.max(1, canvas.width / 640);
    for (const box of view.boxes) wireframe(ctx, box, "#43a047");
    const tracks = view.tracks || { corners: [], d: [] };
    tracks.corners.forEach((c, k) => wireframe(ctx, c, tracks.d[k] > 0 ? EB : WB));
    canvas.dataset.stamp = view.stamp.toFixed(3);
    canvas.dataset.boxes = String(view.boxes.length);
    canvas.dataset.tracks = String(tracks.corners.length);
    canvas.dataset.tracksStamp = view.tracks_stamp === null ? "" : view.tracks_stamp.toFixed(3);
  };
  image.src = `data:image/jpeg;base64,${view.jpeg}`;
}

// -- health -------------------------------------------------------------------------------
const WATCH = /^(dropped|late|malformed|lost|steps_incomplete|conflicts)/;

function drawHealth(health, homographies) {
  const rows = Object.entries(health || {}).map(([node, values]) => {
    const cells = Object.entries(values).map(([k, v]) =>
      `<span class="${WATCH.test(k) && v !== "0" ? "bad" : ""}">${escape(k)}=${escape(v)}</span>`);
    return `<tr><td>${escape(node)}</td><td>${cells.join(" ")}</td></tr>`;
  });
  document.querySelector("#nodes tbody").innerHTML = rows.join("");
  const sides = Object.entries(homographies || {}).map(([side, source]) =>
    `<tr><td>${escape(side)}</td><td>${escape(source)}</td></tr>`);
  document.querySelector("#homographies tbody").innerHTML = sides.join("");
  document.body.dataset.nodes = String(rows.length);
}

function escape(text) {
  return String(text).replace(/[&<>"]/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;",
                                                   '"': "&quot;" }[c]));
}

connect();
