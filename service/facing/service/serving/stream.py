"""One WebSocket video stream, the socket's side: frames in, one JSON answer per processed frame out.

The session reads the socket, keeps the rate limit and the one waiting frame, and sends typed
answers; each frame goes to the stream's frames (``frames.stream.StreamFrames``: the scheduler's
plan, the perception path, the tracks and the stream's configuration, with no socket).

Latest frame wins: the stream holds at most one frame waiting to be processed, so when frames
come faster than the pipeline runs, the older waiting frame is dropped and counted; nothing
queues without bound, and a client that never reads only blocks its own answers.

The messages are typed in ``serving/protocol.py`` and described in ``docs/stream-protocol.md``.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import time
from dataclasses import dataclass

import anyio
from starlette.websockets import WebSocket, WebSocketDisconnect

from facing.core.errors import FacingError
from facing.service.frames.stream import FrameAnswer
from facing.service.serving.metrics import Metrics
from facing.service.serving.plan_schemas import RobotPoseIn
from facing.service.serving.protocol import ConfigAck, FrameHeaderMessage, StreamCounts, StreamError, StreamResult, parse_client_message
from facing.service.serving.rate_limit import FrameRateLimit
from facing.service.serving.runtime import Runtime
from facing.service.serving.schemas import ErrorBody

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
        self.websocket, self.runtime, self.metrics = websocket, runtime, metrics
        self.frames = runtime.stream_frames()
        self.pending: PendingFrame | None = None
        self.wake = asyncio.Event()
        self.send_lock = asyncio.Lock()
        self.header: FrameHeaderMessage | None = None  # checked, waiting for the binary frame it describes
        self.binary_count = 0
        self.counts = StreamCounts()
        self.rate_limit = FrameRateLimit(runtime.settings.stream.max_fps, runtime.settings.stream.max_burst)
        self.view = None if runtime.foxglove is None else runtime.foxglove.stream()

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
                        limit = self.runtime.settings.stream.max_fps
                        await self.send_error("rate_limited", f"frames come faster than {limit:g} per second; this one is dropped", refused)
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
        self.counts.received += 1
        self.metrics.frames.labels(outcome="received").inc()
        admitted = self.rate_limit.admit(now)
        if not admitted or self.pending is not None:  # refused, or the frame waiting is replaced: latest frame wins
            self.counts.dropped += 1
            self.metrics.frames.labels(outcome="dropped").inc()
        if not admitted:
            self.counts.rate_limited += 1
            return frame_id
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
            configuration = self.frames.configure(message.change())
        except FacingError as exc:
            await self.send_error(exc.code, str(exc))
            return
        await self.send(ConfigAck.of(configuration))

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
            self.counts.processed += 1
            self.metrics.observe_frame(answer.timings_ms, len(answer.persons), "processed")
            age_ms = (time.monotonic() - frame.received_s) * 1000
            await self.send(StreamResult.of(answer, frame.frame_id, frame.capture_timestamp, age_ms, self.counts))

    async def report_internal_error(self, frame_id: int | None) -> None:
        """A failure nobody expected: logged with its traceback, counted, answered; the stream goes on."""
        log.exception("stream: processing %s failed", "a control message" if frame_id is None else f"frame {frame_id}")
        self.metrics.internal_errors.labels(where="stream").inc()
        await self.send_error("internal_error", "the server failed to process this message; it has been logged", frame_id)

    def process(self, frame: PendingFrame) -> FrameAnswer:
        """One frame of the socket through the stream's frames, and onto the Foxglove view where there is one."""
        when = frame.capture_timestamp if frame.capture_timestamp is not None else frame.received_s
        robot = None if frame.robot is None else frame.robot.pose()
        answer = self.frames.process_encoded(frame.data, self.runtime.settings.limits.max_pixels, when, robot)
        if self.view is not None:
            try:  # a view that fails is logged and counted, never the frame's failure
                self.view.publish(when, answer, sent=frame.data)
            except Exception:
                log.exception("stream: the Foxglove view of frame %d failed", frame.frame_id)
                self.metrics.internal_errors.labels(where="foxglove").inc()
        return answer
