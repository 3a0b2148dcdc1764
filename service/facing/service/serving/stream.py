"""One WebSocket video stream: frames in, one JSON answer per processed frame out.

The session reads the socket, hands each frame to the stream's frames (``stream_frames.py``: the
scheduler's plan, the perception path and the tracks, with no socket) and sends a typed answer.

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

import anyio
import numpy as np
from numpy.typing import NDArray
from starlette.websockets import WebSocket, WebSocketDisconnect

from facing.core.errors import FacingError
from facing.service.perception.imaging import decode_image
from facing.service.serving.foxglove_view import StreamView
from facing.service.serving.metrics import Metrics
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
from facing.service.serving.scheduling import Detection
from facing.service.serving.schemas import ErrorBody, rounded_timings
from facing.service.serving.stream_frames import FrameAnswer, StreamFrames
from facing.service.tracking.tracking import WALKING_WEIGHT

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
        self.frames = StreamFrames(runtime, metrics)
        self.pending: PendingFrame | None = None
        self.wake = asyncio.Event()
        self.send_lock = asyncio.Lock()
        self.header: FrameHeaderMessage | None = None  # checked, waiting for the binary frame it describes
        self.binary_count = 0
        self.received = self.processed = self.dropped = self.rate_limited = 0
        self.rate_limit = FrameRateLimit(self.settings.stream.max_fps, self.settings.stream.max_burst)
        self.view: StreamView | None = None if runtime.foxglove is None else runtime.foxglove.stream()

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
        finally:
            if self.view is not None:
                self.view.close()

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
                            f"frames come faster than {self.settings.stream.max_fps:g} per second; this one is dropped",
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
        frames = self.frames
        if config.budget_ms is not None:
            frames.scheduler.budget_ms = config.budget_ms
        if config.detector is not None:
            frames.detector = self.runtime.detectors[config.detector]
            frames.scheduler.cost_follows_area = frames.detector.cost_follows_area
        if config.detect_every is not None:
            frames.scheduler.detect_every = None if config.detect_every == "auto" else config.detect_every
        if config.walking_fusion is not None:
            frames.tracker.walking_weight = WALKING_WEIGHT if config.walking_fusion else 0.0
        if "camera" in given:
            frames.camera = config.camera
        if "robot" in given:
            frames.robot = config.robot
        if "map_id" in given:
            frames.map_id = config.map_id

    def configuration(self) -> ConfigAck:
        frames = self.frames
        return ConfigAck(
            budget_ms=frames.scheduler.budget_ms,
            detector=frames.detector.name,
            detect_every=frames.scheduler.detect_every or "auto",
            camera=frames.camera,
            walking_fusion=frames.tracker.walking_weight > 0,
            robot=frames.robot,
            map_id=frames.map_id,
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
            await self.send(self.result(answer, frame))

    async def report_internal_error(self, frame_id: int | None) -> None:
        """A failure nobody expected: logged with its traceback, counted, answered; the stream goes on."""
        log.exception("stream: processing %s failed", "a control message" if frame_id is None else f"frame {frame_id}")
        self.metrics.internal_errors.labels(where="stream").inc()
        await self.send_error("internal_error", "the server failed to process this message; it has been logged", frame_id)

    def result(self, answer: FrameAnswer, frame: PendingFrame) -> StreamResult:
        """The answer with the stream's counters as it is sent."""
        age_ms = (time.monotonic() - frame.received_s) * 1000
        return StreamResult(
            frame_id=frame.frame_id,
            capture_timestamp=frame.capture_timestamp,
            detected=answer.plan.detection is not Detection.TRACKS,
            detection=answer.plan.label,
            persons=answer.persons,
            image=answer.image,
            timings_ms=rounded_timings(answer.timings_ms),
            age_ms=round(age_ms, 2),
            late=age_ms > self.frames.scheduler.budget_ms,
            budget_ms=self.frames.scheduler.budget_ms,
            received=self.received,
            processed=self.processed,
            dropped=self.dropped,
            rate_limited=self.rate_limited,
        )

    def process(self, frame: PendingFrame) -> FrameAnswer:
        """One frame of the socket, decoded, through the stream's frames."""
        started = time.perf_counter()
        image = decode_image(frame.data, self.settings.limits.max_pixels)
        decode_ms = (time.perf_counter() - started) * 1000
        when = frame.capture_timestamp if frame.capture_timestamp is not None else frame.received_s
        answer = self.frames.process(image, when, frame.robot, started, decode_ms)
        if self.view is not None:
            self.show(answer, image, when, frame)
        return answer

    def show(self, answer: FrameAnswer, image: NDArray[np.uint8], when: float, frame: PendingFrame) -> None:
        """The answer on the Foxglove view; a view that fails is logged and counted, never the frame's failure."""
        assert self.view is not None
        try:
            self.view.publish(when, answer.persons, image, self.frames.camera, frame.robot or self.frames.robot, sent=frame.data)
        except Exception:
            log.exception("stream: the Foxglove view of frame %d failed", frame.frame_id)
            self.metrics.internal_errors.labels(where="foxglove").inc()
