// The observer's page: polls state.json, lists the classes, draws the pointer UI over the video
// (calibration points, stopped robots, the waypoint drag) and posts the user's actions.
// The HTTP API is in observer/web/__init__.py. A classic script: the browser test reads `state`.
"use strict";

const video = document.getElementById("video");
const ui = document.getElementById("ui");
const ctx = ui.getContext("2d");
const tip = document.getElementById("tip");
const ack = document.getElementById("ack");
const classesDiv = document.getElementById("classes");
const calTable = document.getElementById("calTable");
const calPick = document.getElementById("calPick");
const calFit = document.getElementById("calFit");
const calOrigin = document.getElementById("calOrigin");

const PICK = 18;  // px on the page: how near a press must be to a robot to pick it
let state = {robots: [], classes: {}, width: 0, height: 0};
const stopped = new Set();
let drag = null;  // {robot, from, to, origin?} while the mouse is down
let calMode = null;  // null, "points" or "origin"
const calPts = [];  // [{u, v, x, y}]: clicked pixels and the world point typed for each

// --- calibration ---------------------------------------------------------------------------------

function setCalMode(m) {
  calMode = calMode === m ? null : m;
  calPick.classList.toggle("on", calMode === "points");
  calOrigin.classList.toggle("on", calMode === "origin");
}

function renderCal() {
  calTable.innerHTML = "";
  calPts.forEach((c, i) => {
    const tr = document.createElement("tr");
    tr.innerHTML = "<td>" + (i + 1) + "</td><td>(" + c.u.toFixed(0) + ", " + c.v.toFixed(0) + ") px</td>" +
      '<td>x <input class="calx" type="number" step="0.01"></td><td>y <input class="caly" type="number" step="0.01"></td>';
    const [x, y] = tr.querySelectorAll("input");
    x.value = c.x;
    y.value = c.y;
    x.oninput = () => { c.x = x.value };
    y.oninput = () => { c.y = y.value };
    calTable.appendChild(tr);
  });
  calFit.disabled = calPts.length < 4;
}

calPick.onclick = () => setCalMode("points");
calOrigin.onclick = () => setCalMode("origin");
document.getElementById("calClear").onclick = () => { calPts.length = 0; renderCal() };
calFit.onclick = async () => {
  const pts = calPts.map(c => ({u: c.u, v: c.v, x: parseFloat(c.x), y: parseFloat(c.y)}));
  const doc = await post("calibrate", {points: pts});
  if (doc.ok) {
    calPts.length = 0;
    renderCal();
    if (calMode) setCalMode(calMode);
  }
};

// --- pixels, picking, posting --------------------------------------------------------------------

function scale() {  // image pixels per page pixel
  return state.width && video.clientWidth ? state.width / video.clientWidth : 1;
}

function toPx(ev) {  // the image pixel under the mouse
  const r = ui.getBoundingClientRect(), s = scale();
  return {u: (ev.clientX - r.left) * s, v: (ev.clientY - r.top) * s};
}

function pick(p) {  // the robot nearest to image pixel p, within PICK page pixels
  let best = null, bd = PICK * scale();
  for (const r of state.robots) {
    const d = Math.hypot(r.u - p.u, r.v - p.v);
    if (d < bd) { bd = d; best = r }
  }
  return best;
}

async function post(path, body) {  // the answer is shown in #ack, red if refused
  const res = await fetch(path, {method: "POST", headers: {"Content-Type": "application/json"},
                                 body: JSON.stringify(body)});
  const doc = await res.json();
  ack.className = doc.ok ? "" : "err";
  ack.textContent = path + " " + JSON.stringify(doc, null, 1);
  return doc;
}

// --- classes and state ---------------------------------------------------------------------------

function renderClasses() {
  for (const [name, c] of Object.entries(state.classes)) {
    let row = document.getElementById("c_" + name);
    if (!row) {
      row = document.createElement("div");
      row.className = "cls";
      row.id = "c_" + name;
      row.innerHTML = '<input type="checkbox"><label></label><input type="color" title="colour override">' +
        '<input type="range" min="0" max="1" step="0.05" title="opacity" style="width:70px">';
      row.querySelector("label").textContent = name;
      const [cb, , col, al] = row.children;
      cb.onchange = () => post("classes", {layer: name, visible: cb.checked});
      col.oninput = () => post("classes", {layer: name, color: col.value});
      al.onchange = () => post("classes", {layer: name, alpha: parseFloat(al.value)});
      row.ondblclick = () => post("classes", {layer: name, color: ""});
      classesDiv.appendChild(row);
    }
    const [cb, , col, al] = row.children;  // leave alone what the user is changing
    if (document.activeElement !== cb) cb.checked = c.visible;
    if (c.color && document.activeElement !== col) {
      col.value = c.color.length === 4 ? "#" + [...c.color.slice(1)].map(x => x + x).join("") : c.color;
    }
    if (document.activeElement !== al) al.value = c.alpha;
  }
}

async function poll() {
  try {
    const res = await fetch("state.json", {cache: "no-store"});
    state = await res.json();
    renderClasses();
  } catch (e) {}
  setTimeout(poll, 250);
}

// --- the pointer UI over the video ---------------------------------------------------------------

function drawUi() {
  ui.width = video.clientWidth;
  ui.height = video.clientHeight;
  ctx.clearRect(0, 0, ui.width, ui.height);
  const s = scale();
  ctx.fillStyle = "#0ff";
  ctx.strokeStyle = "#0ff";
  ctx.lineWidth = 1;
  ctx.font = "12px monospace";
  calPts.forEach((c, i) => {
    const x = c.u / s, y = c.v / s;
    ctx.beginPath();
    ctx.moveTo(x - 6, y);
    ctx.lineTo(x + 6, y);
    ctx.moveTo(x, y - 6);
    ctx.lineTo(x, y + 6);
    ctx.stroke();
    ctx.fillText(String(i + 1), x + 5, y - 5);
  });
  for (const r of state.robots) {
    if (stopped.has(r.id)) {
      ctx.strokeStyle = "#f44";
      ctx.lineWidth = 2;
      ctx.strokeRect(r.u / s - 14, r.v / s - 14, 28, 28);
    }
  }
  if (drag && drag.to) {
    ctx.strokeStyle = "#ff0";
    ctx.lineWidth = 2;
    ctx.setLineDash([6, 4]);
    ctx.beginPath();
    ctx.moveTo(drag.robot.u / s, drag.robot.v / s);
    ctx.lineTo(drag.to.u / s, drag.to.v / s);
    ctx.stroke();
    ctx.setLineDash([]);
  }
  requestAnimationFrame(drawUi);
}

ui.addEventListener("mousemove", ev => {  // hover: the robot's tooltip with its recent messages
  const p = toPx(ev);
  if (drag) { drag.to = p; tip.style.display = "none"; return }
  const r = pick(p);
  if (!r) { tip.style.display = "none"; return }
  const th = r.theta === null ? "?" : (r.theta * 180 / Math.PI).toFixed(0) + " deg";
  tip.textContent = r.id + "  (" + (r.x * 100).toFixed(0) + ", " + (r.y * 100).toFixed(0) + ") cm  heading " + th +
    (stopped.has(r.id) ? "  [stopped]" : "") + "\n" +
    (r.log.slice(-10).map(l => l.level + ": " + l.text).join("\n") || "(no messages)");
  tip.style.left = (ev.clientX + 16) + "px";
  tip.style.top = (ev.clientY + 16) + "px";
  tip.style.display = "block";
});

ui.addEventListener("mouseleave", () => { tip.style.display = "none" });

ui.addEventListener("mousedown", ev => {
  const p = toPx(ev);
  if (calMode === "points") {
    calPts.push({u: p.u, v: p.v, x: "", y: ""});
    renderCal();
    ev.preventDefault();
    return;
  }
  if (calMode === "origin") {
    drag = {origin: true, robot: {u: p.u, v: p.v}, from: p, to: null};
    ev.preventDefault();
    return;
  }
  const r = pick(p);
  if (r) { drag = {robot: r, from: p, to: null}; ev.preventDefault() }
});

window.addEventListener("mouseup", async ev => {  // a click stops or resumes, a drag sends a waypoint
  if (!drag) return;
  const d = drag;
  drag = null;
  const p = toPx(ev);
  if (d.origin) {
    const moved = Math.hypot(p.u - d.from.u, p.v - d.from.v) >= 6 * scale();
    const o = {u: d.from.u, v: d.from.v};
    const doc = await post("adjust", moved ? {origin: o, direction: {u: p.u, v: p.v}} : {origin: o});
    if (doc.ok) setCalMode("origin");
    return;
  }
  if (Math.hypot(p.u - d.from.u, p.v - d.from.v) < 6 * scale()) {
    const kind = stopped.has(d.robot.id) ? "resume" : "stop";
    const doc = await post("command", {id: d.robot.id, kind});
    if (doc.ok) {
      if (kind === "stop") stopped.add(d.robot.id);
      else stopped.delete(d.robot.id);
    }
  } else {
    await post("waypoint", {id: d.robot.id, u: p.u, v: p.v});
  }
});

poll();
drawUi();
