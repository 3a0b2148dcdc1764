"""One WebSocket video stream: frames in, one JSON answer per processed frame out.

Latest frame wins: the stream holds at most one frame waiting to be processed, so when frames
come faster than the pipeline runs, the older waiting frame is dropped and counted; nothing
queues without bound, and a client that never reads only blocks its own answers.

The messages (binary frames, frame headers and config messages in; config acknowledgements,
results and errors out) are typed in ``service/facing/service/serving/protocol.py`` and described in
``docs/stream-protocol.md``; this module holds the session: the waiting slot, the tracks, and the
checks of a config message that need the server's state (its detectors, its stored maps).
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import time
from dataclasses import dataclass
from typing import Any

import anyio
import numpy as np
from numpy.typing import NDArray
from starlette.websockets import WebSocket, WebSocketDisconnect

from facing.core.errors import FacingError
from facing.core.geometry import CameraModel
from facing.service.perception import strips
from facing.service.perception.imaging import decode_image
from facing.service.perception.landmark_orientation import elevated_view, track_weight
from facing.service.perception.pipeline import KnownBoxes
from facing.service.serving.metrics import Metrics
from facing.service.serving.perceiver import Surroundings
from facing.service.serving.plan_schemas import RobotPoseIn
from facing.service.serving.protocol import (
    ConfigAck,
    ConfigMessage,
    FrameHeaderMessage,
    InvalidMessage,
    StreamError,
    StreamResult,
    parse_client_message,
)
from facing.service.serving.rate_limit import FrameRateLimit
from facing.service.serving.runtime import Runtime
from facing.service.serving.schemas import ErrorBody, ImageOut, TrackedPersonOut, rounded_timings
from facing.service.serving.stream_budget import LandmarkBudget
from facing.service.tracking.tracking import WALKING_WEIGHT, Tracker

log = logging.getLogger("facing")
# A server fault ends a stream with this close code only where the stream itself cannot go on;
# a frame that fails is answered with an error and the next frame is processed.
INTERNAL_ERROR_CLOSE = 1011


@dataclass
class PendingFrame:
    data: bytes
    frame_id: int
    received_s: float  # monotonic clock
    capture_timestamp: float | None
    robot: RobotPoseIn | None = None  # the robot's pose when this frame was taken, from its header


class StreamSession:
    def __init__(self, websocket: WebSocket, runtime: Runtime, metrics: Metrics) -> None:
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
        self.header: FrameHeaderMessage | None = None  # checked, waiting for the binary frame it describes
        self.binary_count = 0
        self.received = self.processed = self.dropped = self.rate_limited = 0
        self.landmark_budget = LandmarkBudget(runtime.perceiver.landmarks.people if runtime.perceiver.landmarks else 0)
        self.rate_limit = FrameRateLimit(self.settings.max_stream_fps, self.settings.max_stream_burst)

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

    async def send(self, message: ConfigAck | StreamError | StreamResult) -> None:
        text = message.model_dump_json(by_alias=True)
        async with self.send_lock:
            await self.websocket.send_text(text)

    async def send_error(self, code: str, message: str, frame_id: int | None = None) -> None:
        await self.send(StreamError(frame_id=frame_id, error=ErrorBody(code=code, message=message)))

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
        header, self.header = self.header or FrameHeaderMessage(type="frame"), None
        frame_id = header.frame_id if header.frame_id is not None else self.binary_count
        self.binary_count += 1
        self.received += 1
        self.metrics.frames.labels(outcome="received").inc()
        if not self.rate_limit.admit(now):
            self.rate_limited += 1
            self.dropped += 1
            self.metrics.frames.labels(outcome="dropped").inc()
            return frame_id
        if self.pending is not None:  # latest frame wins
            self.dropped += 1
            self.metrics.frames.labels(outcome="dropped").inc()
        self.pending = PendingFrame(data, frame_id, now, header.timestamp, header.robot)
        self.wake.set()
        return None

    async def handle_control(self, text: str) -> None:
        """A frame header waits for its frame, silently; a config message is applied and answered
        with the whole configuration. A message refused changes nothing and is answered with an error."""
        try:
            message = parse_client_message(text)
            if isinstance(message, FrameHeaderMessage):
                self.header = message
                return
            self.configure(message)
        except InvalidMessage as exc:
            await self.send_error(exc.code, str(exc))
            return
        await self.send(self.configuration())

    def configure(self, config: ConfigMessage) -> None:
        """The fields given, checked against the server's state first, then applied all together.

        ``budget_ms``, ``detector``, ``detect_every`` and ``walking_fusion`` are None exactly when
        left out; ``camera``, ``robot`` and ``map_id`` may be given as null (none), so for them the
        fields given (``model_fields_set``) tell."""
        given = config.model_fields_set
        if config.detector is not None and config.detector not in self.runtime.detectors:
            raise InvalidMessage(f"detector must be one of {sorted(self.runtime.detectors)}")
        if config.map_id is not None and config.map_id not in self.runtime.maps.maps:
            raise InvalidMessage(f"no stored map {config.map_id!r}: store it with PUT /v1/maps/{{id}}")
        if config.budget_ms is not None:
            self.budget_ms = config.budget_ms
        if config.detector is not None:
            self.detector = self.runtime.detectors[config.detector]
        if config.detect_every is not None:
            self.detect_every = None if config.detect_every == "auto" else config.detect_every
        if config.walking_fusion is not None:
            self.tracker.walking_weight = WALKING_WEIGHT if config.walking_fusion else 0.0
        if "camera" in given:
            self.camera = config.camera
        if "robot" in given:
            self.robot = config.robot
        if "map_id" in given:
            self.map_id = config.map_id

    def configuration(self) -> ConfigAck:
        return ConfigAck(
            budget_ms=self.budget_ms,
            detector=self.detector.name,
            detect_every=self.detect_every or "auto",
            camera=self.camera,
            walking_fusion=self.tracker.walking_weight > 0,
            robot=self.robot,
            map_id=self.map_id,
        )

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
            await self.send(StreamResult(**answer, **self.counters(frame)))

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
        """A frame's ``StreamResult`` but for the counters, which are taken as it is sent."""
        started = time.perf_counter()
        image = decode_image(frame.data, self.settings.max_pixels)
        decode_ms = (time.perf_counter() - started) * 1000
        when = frame.capture_timestamp if frame.capture_timestamp is not None else frame.received_s
        self.tracker.advance_clock(when)
        mode = self.detection_mode()
        perceiver = self.runtime.perceiver.with_detector(self.detector)
        if perceiver.landmarks is not None:
            share = self.landmark_budget.share(self.budget_ms, self.expected_detect_ms(mode))
            perceiver = perceiver.with_landmark_share(share, self.processed)
        robot = frame.robot or self.robot
        surroundings = Surroundings(
            self.camera, None if robot is None else robot.pose(), None if self.map_id is None else self.runtime.maps.get(self.map_id)
        )
        if mode == "full":
            perception = perceiver.perceive(image, surroundings)
            self.full_frame_ms = perception.timings_ms["detect"]
            self.frames_since_detection = 0
        elif mode == "strips":
            known, detect_ms = self.detect_in_strip(image, when)
            perception = perceiver.perceive(image, surroundings, known)
            perception.timings_ms["detect"] = detect_ms
            self.frames_since_detection = 0
        else:
            carried = self.tracker.predicted_boxes(when, image.shape[1], image.shape[0])
            perception = perceiver.perceive(image, surroundings, KnownBoxes(carried))
            self.frames_since_detection += 1
        perception.timings_ms = {"decode": decode_ms, **perception.timings_ms, "total": (time.perf_counter() - started) * 1000}
        read = sum(seen.person.orientation.landmark_confidence is not None for seen in perception.persons)
        self.landmark_budget.note(perception.timings_ms, read)
        self.metrics.observe_timings(perception.timings_ms)
        self.metrics.persons.inc(len(perception.persons))
        boxes = np.array([seen.person.box for seen in perception.persons], dtype=np.float64).reshape(-1, 4)
        angles = np.array([seen.person.orientation.continuous_deg for seen in perception.persons], dtype=np.float64)
        landmarks_on, elevated = perceiver.landmarks is not None, elevated_view(surroundings.camera)
        weights = np.array(
            [track_weight(seen.person.orientation.sources, seen.person.box[3], landmarks_on, elevated) for seen in perception.persons],
            dtype=np.float64,
        )
        tracks = self.tracker.update(boxes, angles, when, self.camera, weights)
        return {
            "frame_id": frame.frame_id,
            "capture_timestamp": frame.capture_timestamp,
            "detected": mode != "none",
            "detection": self.last_detection if mode != "none" else "none",
            "persons": [TrackedPersonOut.from_track(seen, tracked) for seen, tracked in zip(perception.persons, tracks)],
            "image": ImageOut(width=perception.width, height=perception.height),
            "timings_ms": rounded_timings(perception.timings_ms),
        }

    def expected_detect_ms(self, mode: str) -> float:
        """What this frame's detection will cost: a whole frame, a strip, or none."""
        if mode == "full":
            return self.full_frame_ms
        if mode == "strips":
            return self.full_frame_ms / strips.strip_count(self.full_frame_ms, self.budget_ms)
        return 0.0

    def detection_mode(self) -> str:
        """'full' (detect on the whole frame), 'strips' (on one strip of it) or 'none' (classify the
        tracks' predicted boxes). With ``detect_every`` N: the whole frame every N-th frame. With
        'auto': every frame, on the whole of it while that costs at most half the budget, else on
        one of 2 or 3 strips in turn (``service.strips``), so no answer waits for a whole frame;
        for a detector whose cost does not follow the area, the whole frame every 2nd or 3rd frame."""
        if not self.tracker.tracks:
            self.last_detection = "full"
            return "full"
        if self.detect_every is not None:
            if self.frames_since_detection + 1 >= self.detect_every:
                self.last_detection = "full"
                return "full"
            return "none"
        count = strips.strip_count(self.full_frame_ms, self.budget_ms)
        if count == 1:
            self.last_detection = "full"
            return "full"
        if not self.detector.cost_follows_area:
            # A strip costs a network that scales every input to its own size what the whole frame
            # does: detect the whole frame every count-th frame instead, the tracks carrying the rest.
            if self.frames_since_detection + 1 >= count:
                self.last_detection = "full"
                return "full"
            return "none"
        return "strips"

    def detect_in_strip(self, image: NDArray[np.uint8], when: float) -> tuple[KnownBoxes, float]:
        """Detect in the next strip; carry the tracks elsewhere over on their predicted boxes. The
        boxes to classify, and what detecting cost (ms)."""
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
        self.last_detection = region.label
        return KnownBoxes(boxes, scores, keypoints), detect_ms
