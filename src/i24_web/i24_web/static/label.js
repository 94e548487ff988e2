// i24 label: pairs of a frame pixel and a state plane point; the fit runs on the server.
// window.label tells a test where a point is drawn (toCanvas) and what was fitted / saved.
"use strict";

const imageCanvas = document.getElementById("image");
const stateCanvas = document.getElementById("state");
const frame = new Image();
const label = { pairs: [], pending: null, fit: null, saved: null, view: null, session: null };
window.label = label;

// CSS px of a point from the canvas element's top-left corner (its border included)
label.toCanvas = (which, a, b) => {
  const c = which === "image" ? imageCanvas : stateCanvas;
  let fx, fy;
  if (which === "image") {
    fx = a / imageCanvas.width; fy = b / imageCanvas.height;
  } else {
    const v = label.view;
    fx = (a - v.x0) / (v.x1 - v.x0); fy = (v.y1 - b) / (v.y1 - v.y0);
  }
  return [c.clientLeft + fx * c.clientWidth, c.clientTop + fy * c.clientHeight];
};

function fromCanvas(which, event) {
  const c = which === "image" ? imageCanvas : stateCanvas, r = c.getBoundingClientRect();
  const fx = (event.clientX - r.left - c.clientLeft) / c.clientWidth;
  const fy = (event.clientY - r.top - c.clientTop) / c.clientHeight;
  if (which === "image") return [fx * imageCanvas.width, fy * imageCanvas.height];
  const v = label.view;
  return [v.x0 + fx * (v.x1 - v.x0), v.y1 - fy * (v.y1 - v.y0)];
}

function fitView(lines) {
  let x0 = Infinity, x1 = -Infinity, y0 = Infinity, y1 = -Infinity;
  for (const line of lines) for (const [x, y] of line.points) {
    x0 = Math.min(x0, x); x1 = Math.max(x1, x); y0 = Math.min(y0, y); y1 = Math.max(y1, y);
  }
  // one scale on both axes (the state plane is metric)
  const cx = (x0 + x1) / 2, cy = (y0 + y1) / 2;
  const s = Math.max((x1 - x0) / stateCanvas.width, (y1 - y0) / stateCanvas.height) * 1.05;
  label.view = { x0: cx - s * stateCanvas.width / 2, x1: cx + s * stateCanvas.width / 2,
                 y0: cy - s * stateCanvas.height / 2, y1: cy + s * stateCanvas.height / 2 };
}

function dot(ctx, x, y, color, r = 4) {
  ctx.fillStyle = color;
  ctx.beginPath(); ctx.arc(x, y, r, 0, 2 * Math.PI); ctx.fill();
}

function draw() {
  const ic = imageCanvas.getContext("2d");
  ic.drawImage(frame, 0, 0);
  const sc = stateCanvas.getContext("2d");
  sc.clearRect(0, 0, stateCanvas.width, stateCanvas.height);
  const k = stateCanvas.width / stateCanvas.clientWidth;
  const toState = (x, y) => {
    const [cx, cy] = label.toCanvas("state", x, y);
    return [(cx - stateCanvas.clientLeft) * k, (cy - stateCanvas.clientTop) * k];
  };
  for (const line of label.session.lines) {
    sc.strokeStyle = line.offset_ft === 0 ? "#555" : "#bbb";
    sc.beginPath();
    line.points.forEach(([x, y], i) => {
      const [px, py] = toState(x, y);
      if (i === 0) sc.moveTo(px, py); else sc.lineTo(px, py);
    });
    sc.stroke();
  }
  for (const [x, y] of label.session.existing_state) dot(sc, ...toState(x, y), "#999", 3);
  const scale = imageCanvas.width / imageCanvas.clientWidth;
  label.pairs.forEach(([u, v, x, y], i) => {
    dot(ic, u, v, "#d81b60", 4 * scale);
    ic.fillStyle = "#fff"; ic.font = `${14 * scale}px sans-serif`;
    ic.fillText(String(i + 1), u + 6 * scale, v - 6 * scale);
    dot(sc, ...toState(x, y), "#d81b60");
    sc.fillStyle = "#222"; sc.fillText(String(i + 1), ...toState(x, y).map((c) => c + 6));
  });
  if (label.pending) dot(ic, label.pending[0], label.pending[1], "#fdd835", 5 * scale);
}

async function post(path) {
  const response = await fetch(path, { method: "POST", headers: { "Content-Type": "application/json" },
                                       body: JSON.stringify({ pairs: label.pairs }) });
  return response.json();
}

async function refit() {
  label.fit = await post("/fit");
  const f = label.fit;
  document.getElementById("fit").textContent = f.h
    ? `H from ${f.n} pairs: mean error ${f.mean_ft.toFixed(2)} ft` : (f.reason || f.error);
  const rows = label.pairs.map(([u, v, x, y], i) =>
    `<tr><td>${i + 1}</td><td>${u.toFixed(1)}, ${v.toFixed(1)}</td>` +
    `<td>${x.toFixed(2)}, ${y.toFixed(2)}</td>` +
    `<td>${f.h ? f.error_ft[i].toFixed(2) : ""}</td><td>${f.h ? f.error_px[i].toFixed(1) : ""}</td>` +
    `<td><button data-remove="${i}">remove</button></td></tr>`);
  document.querySelector("#pairs tbody").innerHTML = rows.join("");
  document.getElementById("save").disabled = !f.h;
  document.body.dataset.pairs = String(label.pairs.length);
  draw();
}

imageCanvas.addEventListener("click", (event) => {
  label.pending = fromCanvas("image", event);
  document.getElementById("status").textContent = "now the same point in the state plane";
  draw();
});
stateCanvas.addEventListener("click", (event) => {
  if (!label.pending) return;
  label.pairs.push([...label.pending, ...fromCanvas("state", event)]);
  label.pending = null;
  document.getElementById("status").textContent = "next pixel in the frame";
  refit();
});
stateCanvas.addEventListener("wheel", (event) => {
  event.preventDefault();
  const [x, y] = fromCanvas("state", event), f = event.deltaY > 0 ? 1.25 : 0.8, v = label.view;
  label.view = { x0: x + (v.x0 - x) * f, x1: x + (v.x1 - x) * f,
                 y0: y + (v.y0 - y) * f, y1: y + (v.y1 - y) * f };
  draw();
}, { passive: false });
document.querySelector("#pairs").addEventListener("click", (event) => {
  const i = event.target.dataset.remove;
  if (i === undefined) return;
  label.pairs.splice(Number(i), 1);
  refit();
});
document.getElementById("save").addEventListener("click", async () => {
  label.saved = await post("/save");
  document.getElementById("status").textContent = label.saved.error
    ? `not saved: ${label.saved.error}` : `saved ${label.saved.side} to ${label.saved.saved}`;
  document.body.dataset.saved = label.saved.error ? "error" : "1";
});

async function start() {
  label.session = await (await fetch("/session")).json();
  document.getElementById("side").textContent = label.session.side;
  fitView(label.session.lines);
  frame.onload = () => {
    imageCanvas.width = frame.naturalWidth;
    imageCanvas.height = frame.naturalHeight;
    draw();
    document.body.dataset.ready = "1";
  };
  frame.src = "/frame";
}

start();
