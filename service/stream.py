"""One WebSocket video stream: frames in, one JSON answer per processed frame out.

Latest frame wins: the stream holds at most one frame waiting to be processed, so when frames
come faster than the pipeline runs, the older waiting frame is dropped and counted; nothing
queues without bound, and a client that never reads only blocks its own answers.

Messages from the client: a binary message is a frame (JPEG or PNG), numbered from 0 in arrival
order unless a text header ``{"type": "frame", "frame_id": N, "timestamp": T}`` just before it
gave its id and capture time (seconds); ``{"type": "config", "budget_ms": B, "detector": "hog"|"haar"|"movenet"|"yolo", "camera": {...},
"walking_fusion": true|false}`` sets the latency budget that answers are judged against, the detector, the camera model
that gives floor positions (and walking speeds in m/s), whether the fused orientation leans toward the walking direction, and ``detect_every`` (N: detect on the whole of every N-th frame and classify the tracks' predicted
boxes in between; "auto", the default: detect on every frame, in one of 2 or 3 vertical strips in
turn when a whole frame would cost more than half the budget, see ``service.strips``; each answer
says ``detected`` and ``detection``: "full", "strip k/n" or "none"); the server answers with the
stream's whole configuration. Every answer is a JSON text message with at least
``frame_id``, ``persons`` (as in ``/v1/frames``, plus ``track_id``), ``age_ms`` (receipt to
answer) and ``dropped``; errors are ``{"type": "error", "error": {"code", "message"}, ...}``,
among them a ``rate_limited`` refusal for each frame above the stream's frame-rate limit.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
import time
from dataclasses import dataclass
from typing import Any

import anyio
import numpy as np
from numpy.typing import NDArray
from pydantic import ValidationError
from starlette.websockets import WebSocket, WebSocketDisconnect

from model.orientation import angle_to_class
from service import strips
from service.errors import FacingError, validation_message
from service.geometry import CameraModel
from service.imaging import decode_image
from service.metrics import Metrics
from service.pipeline import FrameAnalysis, analyse_frame
from service.plan_routes import add_goals
from service.plan_schemas import RobotPoseIn
from service.schemas import FrameOut
from service.tracking import WALKING_WEIGHT, Tracker

log = logging.getLogger("facing")
# A server fault ends a stream with this close code only where the stream itself cannot go on;
# a frame that fails is answered with an error and the next frame is processed.
INTERNAL_ERROR_CLOSE = 1011
# Capture times are seconds on the client's clock (Unix time is about 1.8e9 now): larger ones are a
# client's mistake, and they lose the precision that a frame's spacing needs.
MAX_TIMESTAMP_S = 1e10


@dataclass(frozen=True)
class FrameHeader:
    """A checked ``{"type": "frame", ...}`` message, waiting for the binary frame it describes."""

    frame_id: int | None = None  # None: numbered by arrival
    timestamp: float | None = None
    robot: RobotPoseIn | None = None


@dataclass
class PendingFrame:
    data: bytes
    frame_id: int
    received_s: float  # monotonic clock
    capture_timestamp: float | None
    robot: RobotPoseIn | None = None  # the robot's pose when this frame was taken, from its header


class StreamSession:
    def __init__(self, websocket: WebSocket, runtime: Any, metrics: Metrics) -> None:
        self.websocket = websocket
        self.runtime = runtime
        self.metrics = metrics
        self.settings = runtime.settings
        self.budget_ms: float = self.settings.stream_budget_ms
        self.camera: CameraModel | None = self.settings.camera
        self.robot: RobotPoseIn | None = None  # the robot's pose in the map frame: with a camera, answers carry goals
        self.map_id: str | None = None
        self.detector = runtime.detector
        self.detect_every: int | None = None  # None: as the budget asks
        self.frames_since_detection = 0
        self.full_frame_ms = 0.0  # the last whole-frame detection's cost (or a strip's, scaled up)
        self.strip_turn = 0
        self.last_detection = "full"
        self.tracker = Tracker()
        self.pending: PendingFrame | None = None
        self.wake = asyncio.Event()
        self.send_lock = asyncio.Lock()
        self.header: FrameHeader | None = None
        self.binary_count = 0
        self.received = self.processed = self.dropped = self.rate_limited = 0
        self.last_accepted_s = -np.inf

    async def run(self) -> None:
        """Serve until the client goes; a client that vanishes mid-send ends the stream quietly.

        Only the client's close, the server's shutdown (uvicorn closes with 1012) or a protocol
        violation (a message over the size limit: 1009) end a stream. A failure on one message
        is answered and the stream goes on; one that leaves the session itself broken is logged,
        counted, and closes the stream with 1011, never by dropping the connection."""
        try:
            async with anyio.create_task_group() as tasks:
                tasks.start_soon(self.process_frames)
                try:
                    await self.receive_messages()
                finally:
                    tasks.cancel_scope.cancel()
        except* (WebSocketDisconnect, ConnectionError, RuntimeError) as gone:
            # Starlette raises RuntimeError for a send after the close; nothing is left to tell.
            for exc in gone.exceptions:
                if isinstance(exc, RuntimeError) and "close" not in str(exc).lower() and "disconnect" not in str(exc).lower():
                    await self.close_on_fault(exc)
        except* Exception as broken:
            await self.close_on_fault(broken)

    async def close_on_fault(self, exc: BaseException) -> None:
        log.error("stream failed; closing it with %d", INTERNAL_ERROR_CLOSE, exc_info=exc)
        self.metrics.internal_errors.labels(where="stream").inc()
        with contextlib.suppress(RuntimeError, ConnectionError, WebSocketDisconnect):  # the socket may be gone already
            await self.websocket.close(code=INTERNAL_ERROR_CLOSE, reason="the server failed; it has been logged")

    async def send(self, message: dict[str, Any]) -> None:
        async with self.send_lock:
            await self.websocket.send_text(json.dumps(message))

    async def send_error(self, code: str, message: str, frame_id: int | None = None) -> None:
        await self.send({"type": "error", "frame_id": frame_id, "error": {"code": code, "message": message}})

    async def receive_messages(self) -> None:
        while True:
            try:
                message = await self.websocket.receive()
            except WebSocketDisconnect:
                return
            if message["type"] == "websocket.disconnect":
                return
            try:
                if message.get("bytes") is not None:
                    refused = self.accept_frame(message["bytes"])
                    if refused is not None:
                        await self.send_error(
                            "rate_limited",
                            f"frames come faster than {self.settings.max_stream_fps:g} per second; this one is dropped",
                            refused,
                        )
                elif message.get("text") is not None:
                    await self.handle_control(message["text"])
            except (WebSocketDisconnect, ConnectionError):
                raise
            except Exception:
                await self.report_internal_error(None)

    def accept_frame(self, data: bytes) -> int | None:
        """Take a frame into the waiting slot; the id of a frame refused for the rate limit, else None."""
        now = time.monotonic()
        header, self.header = self.header or FrameHeader(), None
        frame_id = header.frame_id if header.frame_id is not None else self.binary_count
        self.binary_count += 1
        self.received += 1
        self.metrics.frames.labels(outcome="received").inc()
        if now - self.last_accepted_s < 1.0 / self.settings.max_stream_fps:
            self.rate_limited += 1
            self.dropped += 1
            self.metrics.frames.labels(outcome="dropped").inc()
            return frame_id
        self.last_accepted_s = now
        if self.pending is not None:  # latest frame wins
            self.dropped += 1
            self.metrics.frames.labels(outcome="dropped").inc()
        self.pending = PendingFrame(data, frame_id, now, header.timestamp, header.robot)
        self.wake.set()
        return None

    async def handle_control(self, text: str) -> None:
        try:
            control = json.loads(text)
        except json.JSONDecodeError as exc:
            await self.send_error("invalid_control", f"a text message must be a JSON object: {exc}")
            return
        if not isinstance(control, dict):
            await self.send_error("invalid_control", "a text message must be a JSON object")
            return
        kind = control.get("type")
        if kind == "frame":
            frame_id, timestamp = control.get("frame_id"), control.get("timestamp")
            if frame_id is not None and (not isinstance(frame_id, int) or isinstance(frame_id, bool)):
                await self.send_error("invalid_control", "frame_id must be an integer")
                return
            if timestamp is not None and (
                not isinstance(timestamp, (int, float)) or isinstance(timestamp, bool) or not abs(timestamp) <= MAX_TIMESTAMP_S
            ):
                await self.send_error("invalid_control", f"timestamp must be a number of seconds within ±{MAX_TIMESTAMP_S:g}")
                return
            robot = None
            if control.get("robot") is not None:
                try:
                    robot = RobotPoseIn.model_validate(control["robot"])
                except ValidationError as exc:
                    await self.send_error(
                        "invalid_control", f"robot must be {{x, y, yaw}} in the map frame: {validation_message(exc.errors(), 'robot')}"
                    )
                    return
            self.header = FrameHeader(frame_id, None if timestamp is None else float(timestamp), robot)
        elif kind == "config":
            if "detect_every" in control:
                every = control["detect_every"]
                if every != "auto" and (not isinstance(every, int) or isinstance(every, bool) or not 1 <= every <= 100):
                    await self.send_error("invalid_control", "detect_every must be 'auto' or an integer from 1 to 100")
                    return
                self.detect_every = None if every == "auto" else every
            if "detector" in control:
                if not isinstance(control["detector"], str) or control["detector"] not in self.runtime.detectors:
                    await self.send_error("invalid_control", f"detector must be one of {sorted(self.runtime.detectors)}")
                    return
                self.detector = self.runtime.detectors[control["detector"]]
            if "camera" in control:
                try:
                    self.camera = None if control["camera"] is None else CameraModel.model_validate(control["camera"])
                except ValidationError as exc:
                    await self.send_error("invalid_control", f"camera: {validation_message(exc.errors(), 'camera')}")
                    return
            if "walking_fusion" in control:
                if not isinstance(control["walking_fusion"], bool):
                    await self.send_error("invalid_control", "walking_fusion must be true or false")
                    return
                self.tracker.walking_weight = WALKING_WEIGHT if control["walking_fusion"] else 0.0
            if "robot" in control:
                try:
                    self.robot = None if control["robot"] is None else RobotPoseIn.model_validate(control["robot"])
                except ValidationError as exc:
                    await self.send_error(
                        "invalid_control", f"robot must be {{x, y, yaw}} in the map frame: {validation_message(exc.errors(), 'robot')}"
                    )
                    return
            if "map_id" in control:
                map_id = control["map_id"]
                if map_id is not None and (not isinstance(map_id, str) or map_id not in self.runtime.maps.maps):
                    await self.send_error("invalid_control", f"no stored map {map_id!r}: store it with PUT /v1/maps/{{id}}")
                    return
                self.map_id = map_id
            budget = control.get("budget_ms")
            if budget is not None:
                if not isinstance(budget, (int, float)) or isinstance(budget, bool) or not 0 < budget <= 60_000:
                    await self.send_error("invalid_control", "budget_ms must be a number of milliseconds in (0, 60000]")
                    return
                self.budget_ms = float(budget)
            await self.send(
                {
                    "type": "config",
                    "budget_ms": self.budget_ms,
                    "detector": self.detector.name,
                    "detect_every": self.detect_every or "auto",
                    "camera": self.camera.model_dump() if self.camera else None,
                    "walking_fusion": self.tracker.walking_weight > 0,
                    "robot": self.robot.model_dump() if self.robot else None,
                    "map_id": self.map_id,
                }
            )
        else:
            await self.send_error("invalid_control", f"unknown message type {kind!r}: use 'frame' or 'config'")

    async def process_frames(self) -> None:
        while True:
            await self.wake.wait()
            self.wake.clear()
            frame, self.pending = self.pending, None
            if frame is None:
                continue
            try:
                answer = await anyio.to_thread.run_sync(self.process, frame, limiter=self.runtime.frame_slots)
            except FacingError as exc:
                await self.send_error(exc.code, str(exc), frame.frame_id)
                continue
            except Exception:
                await self.report_internal_error(frame.frame_id)
                continue
            self.processed += 1
            self.metrics.frames.labels(outcome="processed").inc()
            answer.update(self.counters(frame))
            await self.send(answer)

    async def report_internal_error(self, frame_id: int | None) -> None:
        """A failure nobody expected: logged with its traceback, counted, answered; the stream goes on."""
        log.exception("stream: processing %s failed", "a control message" if frame_id is None else f"frame {frame_id}")
        self.metrics.internal_errors.labels(where="stream").inc()
        await self.send_error("internal_error", "the server failed to process this message; it has been logged", frame_id)

    def counters(self, frame: PendingFrame) -> dict[str, Any]:
        age_ms = (time.monotonic() - frame.received_s) * 1000
        return {
            "age_ms": round(age_ms, 2),
            "late": age_ms > self.budget_ms,
            "budget_ms": self.budget_ms,
            "received": self.received,
            "processed": self.processed,
            "dropped": self.dropped,
            "rate_limited": self.rate_limited,
        }

    def process(self, frame: PendingFrame) -> dict[str, Any]:
        started = time.perf_counter()
        image = decode_image(frame.data, self.settings.max_pixels)
        decode_ms = (time.perf_counter() - started) * 1000
        when = frame.capture_timestamp if frame.capture_timestamp is not None else frame.received_s
        self.tracker.advance_clock(when)
        mode = self.detection_mode()
        if mode == "full":
            analysis = analyse_frame(image, self.runtime.classifier, self.detector, keypoint_kappa=self.runtime.settings.keypoint_kappa)
            self.full_frame_ms = analysis.timings_ms["detect"]
            self.frames_since_detection = 0
        elif mode == "strips":
            analysis = self.analyse_strip(image, when)
            self.frames_since_detection = 0
        else:
            carried = self.tracker.predicted_boxes(when, image.shape[1], image.shape[0])
            analysis = analyse_frame(image, self.runtime.classifier, self.detector, carried)
            self.frames_since_detection += 1
        analysis.timings_ms = {"decode": decode_ms, **analysis.timings_ms, "total": (time.perf_counter() - started) * 1000}
        self.metrics.observe_timings(analysis.timings_ms)
        self.metrics.persons.inc(len(analysis.persons))
        frame_out = FrameOut.from_analysis(analysis, self.camera)
        robot = frame.robot or self.robot
        if robot is not None:
            add_goals(frame_out, robot, self.map_id, self.runtime.maps, self.settings.robot_radius_m)
        body = frame_out.model_dump(by_alias=True)
        boxes = np.array([p.box for p in analysis.persons], dtype=np.float64).reshape(-1, 4)
        angles = np.array([p.orientation.continuous_deg for p in analysis.persons], dtype=np.float64)
        for person, tracked in zip(body["persons"], self.tracker.update(boxes, angles, when, self.camera)):
            person["track_id"] = tracked.track_id
            person["smoothed"] = {"continuous_deg": tracked.smoothed_deg, "class": int(angle_to_class(tracked.smoothed_deg))}
            person["walking"] = (
                None
                if tracked.walking_deg is None
                else {"continuous_deg": tracked.walking_deg, "speed": tracked.speed, "speed_unit": tracked.speed_unit}
            )
            person["fused"] = {"continuous_deg": tracked.fused_deg, "class": int(angle_to_class(tracked.fused_deg))}
            person["still_s"] = tracked.still_s
        return {
            "type": "result",
            "frame_id": frame.frame_id,
            "capture_timestamp": frame.capture_timestamp,
            "detected": mode != "none",
            "detection": self.last_detection if mode != "none" else "none",
            **body,
        }

    def detection_mode(self) -> str:
        """'full' (detect on the whole frame), 'strips' (on one strip of it) or 'none' (classify the
        tracks' predicted boxes). With ``detect_every`` N: the whole frame every N-th frame. With
        'auto': every frame, on the whole of it while that costs at most half the budget, else on
        one of 2 or 3 strips in turn (``service.strips``), so no answer waits for a whole frame."""
        if not self.tracker.tracks:
            self.last_detection = "full"
            return "full"
        if self.detect_every is not None:
            if self.frames_since_detection + 1 >= self.detect_every:
                self.last_detection = "full"
                return "full"
            return "none"
        if strips.strip_count(self.full_frame_ms, self.budget_ms) == 1:
            self.last_detection = "full"
            return "full"
        return "strips"

    def analyse_strip(self, image: NDArray[np.uint8], when: float) -> FrameAnalysis:
        """Detect in the next strip; carry the tracks elsewhere over on their predicted boxes."""
        started = time.perf_counter()
        predicted = self.tracker.predicted_boxes(when, image.shape[1], image.shape[0])
        count = strips.strip_count(self.full_frame_ms, self.budget_ms)
        region = strips.strip(image.shape[1], self.strip_turn % count, count, strips.overlap_for(image.shape[1], predicted))
        self.strip_turn += 1
        found = strips.detect_in_strip(self.detector, image, region)
        detect_ms = (time.perf_counter() - started) * 1000
        # What a whole frame would cost, from what this strip cost: keeps the strip count honest.
        self.full_frame_ms = detect_ms * image.shape[1] / max(region.x1 - region.x0, 1)
        carried = predicted[strips.carried_over(region, predicted, found.boxes)]
        boxes = np.concatenate([found.boxes, carried]) if len(carried) else found.boxes
        scores: list[float | None] = [round(float(v), 4) for v in found.scores] + [None] * len(carried)
        keypoints = None if found.keypoints is None else [*found.keypoints, *[None] * len(carried)]
        analysis = analyse_frame(
            image, self.runtime.classifier, self.detector, boxes, scores, self.runtime.settings.keypoint_kappa, keypoints
        )
        analysis.timings_ms["detect"] = detect_ms
        self.last_detection = region.label
        return analysis
