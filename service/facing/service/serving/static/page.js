// The live page: camera or video file → WebSocket /v1/stream → boxes, arrows, ids, angles and latency on a canvas.
// No build step; state a test can read is on window.facing.
"use strict";

const COLOURS = ["#4287f5", "#f58230", "#3cb44b", "#e6194b", "#911eb4", "#46f0f0", "#f032e6", "#d2f53c"];
const facing = (window.facing = { sent: 0, answered: 0, dropped: 0, drawn: 0, lastResult: null, lastError: null, closed: null });

const $ = (id) => document.getElementById(id);
const view = $("view");
const context = view.getContext("2d");
const video = $("video");
const grab = document.createElement("canvas");
let socket = null;
let timer = null;
let inFlight = 0;
const sentAt = new Map();

function streamUrl() {
  const url = new URL("v1/stream", window.location.href);
  url.protocol = url.protocol === "https:" ? "wss:" : "ws:";
  return url.toString();
}

// Browsers cannot set headers on a WebSocket, and a key in the URL ends up in logs: the key goes as a
// subprotocol, "bearer." + base64url of its UTF-8 (a subprotocol must be an HTTP token; a key may hold
// any character). The server answers "facing.v1", never the key's (docs/serving.md).
function streamProtocols() {
  const key = $("key").value.trim();
  if (!key) return ["facing.v1"];
  const binary = Array.from(new TextEncoder().encode(key), (b) => String.fromCharCode(b)).join("");
  return ["facing.v1", "bearer." + btoa(binary).replace(/\+/g, "-").replace(/\//g, "_").replace(/=+$/, "")];
}

function setStatus(text) {
  $("status").textContent = text;
}

async function openSource() {
  if ($("source").value === "camera") {
    video.srcObject = await navigator.mediaDevices.getUserMedia({ video: { width: 640, height: 480 }, audio: false });
  } else {
    const file = $("file").files[0];
    if (!file) throw new Error("choose a video file first");
    video.srcObject = null;
    video.src = URL.createObjectURL(file);
    video.loop = true;
  }
  await video.play();
}

function drawArrow(x, y, thetaDeg, length, colour) {
  const theta = (thetaDeg * Math.PI) / 180;
  const dx = Math.sin(theta), dy = Math.cos(theta);  // orientation.md, floor seen from above, camera at the bottom
  const ex = x + length * dx, ey = y + length * dy;
  context.strokeStyle = colour;
  context.lineWidth = 3;
  context.beginPath();
  context.moveTo(x, y);
  context.lineTo(ex, ey);
  const head = Math.max(6, length * 0.3), angle = Math.atan2(ey - y, ex - x);
  context.lineTo(ex - head * Math.cos(angle - 0.5), ey - head * Math.sin(angle - 0.5));
  context.moveTo(ex, ey);
  context.lineTo(ex - head * Math.cos(angle + 0.5), ey - head * Math.sin(angle + 0.5));
  context.stroke();
}

const BONES = [
  ["left_shoulder", "right_shoulder"], ["left_hip", "right_hip"],
  ...["left", "right"].flatMap((side) =>
    [["shoulder", "elbow"], ["elbow", "wrist"], ["shoulder", "hip"], ["hip", "knee"], ["knee", "ankle"]].map(([a, b]) => [`${side}_${a}`, `${side}_${b}`])),
];

function drawSkeleton(keypoints, sx, sy, colour) {
  // Detector 'movenet' only; joints it is unsure of are left out.
  context.strokeStyle = colour;
  context.lineWidth = 1;
  context.beginPath();
  for (const [a, b] of BONES) {
    const p = keypoints[a], q = keypoints[b];
    if (!p || !q || Math.min(p[2], q[2]) < 0.3) continue;
    context.moveTo(p[0] * sx, p[1] * sy);
    context.lineTo(q[0] * sx, q[1] * sy);
  }
  context.stroke();
}

// Labels: above each box where that row is free, else the nearest free row above or below, so that
// neighbours' labels never print over each other; the tallest (nearest) keep the place above their box.
// The one layout: facing.client.labels.place_labels is the same in Python, for the client's drawings and the
// Foxglove view (tests/e2e/test_page.py keeps the two equal).
function placeLabels(boxes, widths, height, line) {
  const order = boxes.map((_, i) => i).sort((a, b) => boxes[b][3] - boxes[a][3]);
  const placed = new Array(boxes.length);
  const overlaps = (a, b) => a.x < b.x + b.w && b.x < a.x + a.w && a.y - line < b.y && b.y - line < a.y;
  for (const i of order) {
    const [x, y] = boxes[i];
    const home = Math.max(line, y - 4);
    let chosen = { x, y: home, w: widths[i] };
    for (let step = 0; step <= 4 * boxes.length; step++) {  // 2n rows each way: each label placed blocks at most two
      const shift = Math.ceil(step / 2) * (step % 2 ? -1 : 1);
      const candidate = { x, y: home + shift * line, w: widths[i] };
      if (candidate.y < line || candidate.y > Math.max(height, line)) continue;
      if (!placed.some((other) => other && overlaps(candidate, other))) { chosen = candidate; break; }
    }
    placed[i] = chosen;
  }
  return placed;
}

function draw() {
  if (!video.videoWidth) return;
  view.width = grab.width;
  view.height = grab.height;
  context.drawImage(video, 0, 0, view.width, view.height);
  const result = facing.lastResult;
  if (!result) return;
  const sx = view.width / result.image.width, sy = view.height / result.image.height;
  context.font = "13px sans-serif";
  const texts = result.persons.map((person) => {
    const theta = person.fused ? person.fused.continuous_deg : person.orientation.continuous_deg;
    return `#${person.track_id} ${Math.round(theta)}° c${person.orientation.class}`;
  });
  const labels = placeLabels(
    result.persons.map((p) => p.box.map((v, i) => v * (i % 2 === 0 ? sx : sy))),
    texts.map((text) => context.measureText(text).width + 4), view.height, 16);
  facing.labels = labels;
  result.persons.forEach((person, index) => {
    const colour = COLOURS[(person.track_id ?? index) % COLOURS.length];
    const [x, y, w, h] = person.box.map((v, i) => v * (i % 2 === 0 ? sx : sy));
    context.strokeStyle = colour;
    context.lineWidth = 2;
    context.strokeRect(x, y, w, h);
    if (person.keypoints) drawSkeleton(person.keypoints, sx, sy, colour);
    const theta = person.fused ? person.fused.continuous_deg : person.orientation.continuous_deg;
    drawArrow(x + w / 2, y + h / 3, theta, Math.max(14, 0.6 * w + 8), colour);
    const where = labels[index];
    context.fillStyle = "rgba(0, 0, 0, 0.6)";
    context.fillRect(where.x, where.y - 13, where.w, 16);
    context.fillStyle = colour;
    context.font = "13px sans-serif";
    context.fillText(texts[index], where.x + 2, where.y);
  });
  context.fillStyle = "#fff";
  context.font = "bold 16px sans-serif";
  context.fillText(`${Math.round(result.age_ms)} ms server · ${Math.round(result.round_trip_ms)} ms round trip`, 8, 20);
  facing.drawn += 1;
  drawFloor(result);
}

// The bird's-eye view: the floor around the robot, seen from above, the robot at the bottom facing up
// (base_link, REP-103: x forward is up the canvas, y left is left). People are arrows where they stand,
// pointing where they face (position.facing_yaw), with their track's trail; the nearest person's goal
// is a gold star and arrow, their second look a hollow one; a stored map is drawn underneath.
// Positions need a camera model (the stream's config or the server's default); goals a robot pose too.
const TRAIL_POINTS = 60;
const GOAL = "#ffd700";
const floor = { trails: new Map(), extent: 6, map: null, mapId: null, robot: null };
facing.floor = { arrows: 0, trails: 0, goal: false, secondLook: false, map: false };

// 2-D affine maps as [a, b, c, d, e, f]: (x, y) → (a x + c y + e, b x + d y + f), as the canvas takes them.
const compose = (m, n) => [m[0] * n[0] + m[2] * n[1], m[1] * n[0] + m[3] * n[1], m[0] * n[2] + m[2] * n[3],
  m[1] * n[2] + m[3] * n[3], m[0] * n[4] + m[2] * n[5] + m[4], m[1] * n[4] + m[3] * n[5] + m[5]];
const apply = (m, x, y) => [m[0] * x + m[2] * y + m[4], m[1] * x + m[3] * y + m[5]];
const pose = (x, y, yaw) => [Math.cos(yaw), Math.sin(yaw), -Math.sin(yaw), Math.cos(yaw), x, y];
const inverse = (m) => {
  const det = m[0] * m[3] - m[1] * m[2];
  const a = m[3] / det, b = -m[1] / det, c = -m[2] / det, d = m[0] / det;
  return [a, b, c, d, -(a * m[4] + c * m[5]), -(b * m[4] + d * m[5])];
};

function floorToCanvas(canvas) {
  // base_link metres → canvas pixels: x forward up, y left to the left, the robot near the bottom.
  const scale = (canvas.height - 40) / floor.extent;
  return [0, -scale, -scale, 0, canvas.width / 2, canvas.height - 24];
}

function floorArrow(ctx, m, x, y, yaw, length, colour, width) {
  const [sx, sy] = apply(m, x, y), [ex, ey] = apply(m, x + length * Math.cos(yaw), y + length * Math.sin(yaw));
  const angle = Math.atan2(ey - sy, ex - sx), head = Math.max(6, Math.hypot(ex - sx, ey - sy) * 0.35);
  ctx.strokeStyle = colour;
  ctx.lineWidth = width;
  ctx.beginPath();
  ctx.moveTo(sx, sy);
  ctx.lineTo(ex, ey);
  ctx.lineTo(ex - head * Math.cos(angle - 0.5), ey - head * Math.sin(angle - 0.5));
  ctx.moveTo(ex, ey);
  ctx.lineTo(ex - head * Math.cos(angle + 0.5), ey - head * Math.sin(angle + 0.5));
  ctx.stroke();
}

function star(ctx, x, y, radius, colour, filled) {
  ctx.beginPath();
  for (let i = 0; i < 10; i++) {
    const r = i % 2 ? radius * 0.45 : radius, a = -Math.PI / 2 + (i * Math.PI) / 5;
    ctx[i ? "lineTo" : "moveTo"](x + r * Math.cos(a), y + r * Math.sin(a));
  }
  ctx.closePath();
  ctx.strokeStyle = ctx.fillStyle = colour;
  ctx.lineWidth = 2;
  if (filled) ctx.fill(); else ctx.stroke();
}

function followTrails(result) {
  // Once per answer: trails in the map frame where the robot's pose is known (it may move), else in base_link.
  const alive = new Set(result.persons.map((p) => p.track_id));
  for (const id of floor.trails.keys()) if (!alive.has(id)) floor.trails.delete(id);
  const robot = floor.robot;
  for (const p of result.persons.filter((person) => person.position)) {
    const [x, y] = robot ? apply(pose(robot.x, robot.y, robot.yaw), p.position.x, p.position.y) : [p.position.x, p.position.y];
    const trail = floor.trails.get(p.track_id) || [];
    trail.push([x, y]);
    if (trail.length > TRAIL_POINTS) trail.shift();
    floor.trails.set(p.track_id, trail);
  }
}

function drawFloor(result) {
  const canvas = $("floor"), ctx = canvas.getContext("2d");
  ctx.setTransform(1, 0, 0, 1, 0, 0);
  ctx.fillStyle = "#181818";
  ctx.fillRect(0, 0, canvas.width, canvas.height);
  const robot = floor.robot;  // the stream's robot pose (map frame) as the server acknowledged it, where one is set
  const mapToBase = robot ? inverse(pose(robot.x, robot.y, robot.yaw)) : null;
  const placed = result.persons.filter((p) => p.position);
  // The view grows to hold everyone placed, and never shrinks back, so that it does not jitter.
  for (const p of placed) floor.extent = Math.max(floor.extent, Math.min(60, p.position.range_m * 1.25 + 1));
  const toCanvas = floorToCanvas(canvas);
  const drawn = { arrows: 0, trails: 0, goal: false, secondLook: false, map: false };
  if (floor.map && floor.map.image.complete && floor.map.image.naturalWidth && mapToBase) {
    // Map image pixel (u, v) → map metres: v grows down from the far +y edge; the origin's corner and yaw.
    const { resolution, origin, height } = floor.map.meta;
    const pixelToMap = compose(pose(origin[0], origin[1], origin[2]), [resolution, 0, 0, -resolution, 0, height * resolution]);
    ctx.save();
    ctx.globalAlpha = 0.45;
    ctx.imageSmoothingEnabled = false;
    ctx.setTransform(...compose(toCanvas, compose(mapToBase, pixelToMap)));
    ctx.drawImage(floor.map.image, 0, 0);
    ctx.restore();
    drawn.map = true;
  }
  // Rings every metre around the robot, and the robot itself.
  ctx.strokeStyle = "#333";
  ctx.lineWidth = 1;
  const [rx, ry] = apply(toCanvas, 0, 0), metre = -toCanvas[1];
  for (let r = 1; r <= floor.extent; r++) {
    ctx.beginPath();
    ctx.arc(rx, ry, r * metre, Math.PI, 2 * Math.PI);
    ctx.stroke();
  }
  ctx.fillStyle = "#eee";
  ctx.beginPath();
  ctx.moveTo(rx, ry - 12); ctx.lineTo(rx - 8, ry + 8); ctx.lineTo(rx + 8, ry + 8);
  ctx.closePath();
  ctx.fill();
  const toBase = mapToBase ? (x, y) => apply(mapToBase, x, y) : (x, y) => [x, y];
  ctx.font = "12px sans-serif";
  for (const p of placed) {
    const colour = COLOURS[p.track_id % COLOURS.length];
    const trail = floor.trails.get(p.track_id) || [];
    if (trail.length > 1) {
      ctx.strokeStyle = colour;
      ctx.globalAlpha = 0.6;
      ctx.lineWidth = 2;
      ctx.beginPath();
      trail.forEach(([x, y], i) => { const [cx, cy] = apply(toCanvas, ...toBase(x, y)); ctx[i ? "lineTo" : "moveTo"](cx, cy); });
      ctx.stroke();
      ctx.globalAlpha = 1;
      drawn.trails += 1;
    }
    floorArrow(ctx, toCanvas, p.position.x, p.position.y, p.position.facing_yaw, 0.6 * floor.extent / 8, colour, 3);
    const [px, py] = apply(toCanvas, p.position.x, p.position.y);
    ctx.fillStyle = colour;
    ctx.beginPath();
    ctx.arc(px, py, 4, 0, 2 * Math.PI);
    ctx.fill();
    ctx.fillText(`#${p.track_id}`, px + 6, py - 6);
    drawn.arrows += 1;
  }
  // The nearest placed person's goal and second look: where the robot is sent (map frame).
  const planned = placed.filter((p) => p.goal).sort((a, b) => a.position.range_m - b.position.range_m)[0];
  if (planned && mapToBase) {
    for (const [target, filled] of [[planned.goal, true], [planned.second_look, false]]) {
      if (!target) continue;
      const [bx, by] = apply(mapToBase, target.x, target.y), [gx, gy] = apply(toCanvas, bx, by);
      star(ctx, gx, gy, 9, GOAL, filled);
      floorArrow(ctx, toCanvas, bx, by, target.yaw - robot.yaw, 0.5 * floor.extent / 8, GOAL, filled ? 3 : 1.5);
      drawn[filled ? "goal" : "secondLook"] = true;
    }
  }
  facing.floor = drawn;
}

async function loadMap(mapId) {
  // The map under the bird's-eye view: its description (resolution, origin) and its picture.
  floor.map = null;
  floor.mapId = mapId || null;
  if (!mapId) return;
  const headers = {};
  const key = $("key").value.trim();
  if (key) headers.Authorization = `Bearer ${key}`;
  const base = new URL(`v1/maps/${encodeURIComponent(mapId)}`, window.location.href);
  const described = await fetch(base, { headers });
  if (!described.ok) throw new Error(`map ${mapId}: ${described.status}`);
  const meta = await described.json();
  const picture = await fetch(`${base}/image`, { headers });
  if (!picture.ok) throw new Error(`map ${mapId}'s image: ${picture.status}`);
  const image = new Image();
  image.src = URL.createObjectURL(await picture.blob());
  await image.decode();
  floor.map = { meta, image };
}

function streamConfig() {
  // What the stream's first message says: the camera model, the robot's pose and the map, where given.
  const config = { type: "config" };
  const camera = $("camera").value.trim();
  if (camera) config.camera = JSON.parse(camera);
  const robot = $("robot").value.trim();
  if (robot) {
    const [x, y, yaw] = robot.split(",").map(Number);
    if ([x, y, yaw].some((v) => !Number.isFinite(v))) throw new Error("the robot pose is x,y,yaw in the map frame");
    config.robot = { x, y, yaw };
  }
  const mapId = $("map").value.trim();
  if (mapId) config.map_id = mapId;
  return Object.keys(config).length > 1 ? config : null;
}

function sendFrame() {
  if (!socket || socket.readyState !== WebSocket.OPEN || !video.videoWidth || inFlight >= 2) return;
  const scale = Math.min(1, 640 / video.videoWidth);
  grab.width = Math.round(video.videoWidth * scale);
  grab.height = Math.round(video.videoHeight * scale);
  grab.getContext("2d").drawImage(video, 0, 0, grab.width, grab.height);
  // The frame's capture time: the wall clock in seconds since 1970, as a robot's stamps are, taken as
  // the frame is grabbed; timeOrigin + now() never steps back, as Date.now() can. The round trip
  // below is measured on performance.now() alone.
  const timestamp = (performance.timeOrigin + performance.now()) / 1000;
  const frameId = facing.sent;
  grab.toBlob((blob) => {
    if (!blob || !socket || socket.readyState !== WebSocket.OPEN) return;
    socket.send(JSON.stringify({ type: "frame", frame_id: frameId, timestamp }));
    socket.send(blob);
    sentAt.set(frameId, performance.now());
    facing.sent += 1;
    inFlight += 1;
  }, "image/jpeg", 0.8);
}

function onMessage(event) {
  const message = JSON.parse(event.data);
  if (message.type === "result") {
    inFlight = 0;  // the server keeps only the latest frame: once one is answered, the rest are answered or dropped
    message.round_trip_ms = performance.now() - (sentAt.get(message.frame_id) ?? performance.now());
    for (const id of sentAt.keys()) if (id <= message.frame_id) sentAt.delete(id);
    facing.lastResult = message;
    followTrails(message);
    facing.answered += 1;
    facing.dropped = message.dropped;
    setStatus(`frame ${message.frame_id}: ${message.persons.length} persons · age ${message.age_ms.toFixed(0)} ms · ` +
      `sent ${facing.sent}, answered ${facing.answered}, dropped ${message.dropped}`);
  } else if (message.type === "config") {
    floor.robot = message.robot;
  } else if (message.type === "error") {
    facing.lastError = message.error;
    if (message.error.code !== "rate_limited") setStatus(`error: ${message.error.message}`);
  }
}

async function start(event) {
  event.preventDefault();
  let config;
  try {
    config = streamConfig();
    await loadMap($("map").value.trim());
  } catch (error) {
    setStatus(`bad stream settings: ${error.message}`);
    return;
  }
  try {
    await openSource();
  } catch (error) {
    setStatus(`cannot open the source: ${error.message}`);
    return;
  }
  floor.trails.clear();
  socket = new WebSocket(streamUrl(), streamProtocols());
  socket.onmessage = onMessage;
  socket.onclose = (e) => {
    facing.closed = `${e.code} ${e.reason}`;
    setStatus(e.code === 1000 ? "Stopped." : `the stream closed: ${e.code} ${e.reason || ""}`);
    stopLoop();
  };
  socket.onopen = () => {
    if (config) socket.send(JSON.stringify(config));
    const fps = Math.min(30, Math.max(1, Number($("fps").value) || 7));
    timer = setInterval(sendFrame, 1000 / fps);
    setStatus("streaming…");
  };
  $("start").disabled = true;
  $("stop").disabled = false;
  requestAnimationFrame(function loop() {
    draw();
    if (socket) requestAnimationFrame(loop);
  });
}

function stopLoop() {
  clearInterval(timer);
  timer = null;
  $("start").disabled = false;
  $("stop").disabled = true;
}

function stop() {
  if (socket) socket.close(1000, "stopped by the user");
  socket = null;
  stopLoop();
  if (video.srcObject) video.srcObject.getTracks().forEach((track) => track.stop());
}

async function listMaps() {
  // The stored maps, offered in the map field; a server that needs a key lists them once it is typed.
  const headers = {};
  const key = $("key").value.trim();
  if (key) headers.Authorization = `Bearer ${key}`;
  try {
    const answer = await fetch(new URL("v1/maps", window.location.href), { headers });
    if (!answer.ok) return;
    $("maps").replaceChildren(...(await answer.json()).map((m) => Object.assign(document.createElement("option"), { value: m.id })));
  } catch (error) {
    // No list: the field still takes a map id typed in.
  }
}

$("controls").addEventListener("submit", start);
$("map").addEventListener("focus", listMaps);
listMaps();
$("stop").addEventListener("click", stop);
$("source").addEventListener("change", () => { $("file").hidden = $("source").value !== "file"; });
