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
  const key = $("key").value.trim();
  if (key) url.searchParams.set("access_token", key);  // browsers cannot set headers on a WebSocket
  return url.toString();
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

function draw() {
  if (!video.videoWidth) return;
  view.width = grab.width;
  view.height = grab.height;
  context.drawImage(video, 0, 0, view.width, view.height);
  const result = facing.lastResult;
  if (!result) return;
  const sx = view.width / result.image.width, sy = view.height / result.image.height;
  result.persons.forEach((person, index) => {
    const colour = COLOURS[(person.track_id ?? index) % COLOURS.length];
    const [x, y, w, h] = person.box.map((v, i) => v * (i % 2 === 0 ? sx : sy));
    context.strokeStyle = colour;
    context.lineWidth = 2;
    context.strokeRect(x, y, w, h);
    if (person.keypoints) drawSkeleton(person.keypoints, sx, sy, colour);
    const theta = person.fused ? person.fused.continuous_deg : person.orientation.continuous_deg;
    drawArrow(x + w / 2, y + h / 3, theta, Math.max(14, 0.6 * w + 8), colour);
    context.fillStyle = colour;
    context.font = "13px sans-serif";
    context.fillText(`#${person.track_id} ${Math.round(theta)}° c${person.orientation.class}`, x, Math.max(12, y - 4));
  });
  context.fillStyle = "#fff";
  context.font = "bold 16px sans-serif";
  context.fillText(`${Math.round(result.age_ms)} ms server · ${Math.round(result.round_trip_ms)} ms round trip`, 8, 20);
  facing.drawn += 1;
}

function sendFrame() {
  if (!socket || socket.readyState !== WebSocket.OPEN || !video.videoWidth || inFlight >= 2) return;
  const scale = Math.min(1, 640 / video.videoWidth);
  grab.width = Math.round(video.videoWidth * scale);
  grab.height = Math.round(video.videoHeight * scale);
  grab.getContext("2d").drawImage(video, 0, 0, grab.width, grab.height);
  const frameId = facing.sent;
  grab.toBlob((blob) => {
    if (!blob || !socket || socket.readyState !== WebSocket.OPEN) return;
    socket.send(JSON.stringify({ type: "frame", frame_id: frameId, timestamp: performance.now() / 1000 }));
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
    facing.answered += 1;
    facing.dropped = message.dropped;
    setStatus(`frame ${message.frame_id}: ${message.persons.length} persons · age ${message.age_ms.toFixed(0)} ms · ` +
      `sent ${facing.sent}, answered ${facing.answered}, dropped ${message.dropped}`);
  } else if (message.type === "error") {
    facing.lastError = message.error;
    if (message.error.code !== "rate_limited") setStatus(`error: ${message.error.message}`);
  }
}

async function start(event) {
  event.preventDefault();
  try {
    await openSource();
  } catch (error) {
    setStatus(`cannot open the source: ${error.message}`);
    return;
  }
  socket = new WebSocket(streamUrl());
  socket.onmessage = onMessage;
  socket.onclose = (e) => {
    facing.closed = `${e.code} ${e.reason}`;
    setStatus(e.code === 1000 ? "Stopped." : `the stream closed: ${e.code} ${e.reason || ""}`);
    stopLoop();
  };
  socket.onopen = () => {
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

$("controls").addEventListener("submit", start);
$("stop").addEventListener("click", stop);
$("source").addEventListener("change", () => { $("file").hidden = $("source").value !== "file"; });
