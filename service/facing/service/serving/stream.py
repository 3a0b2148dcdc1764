"""One WebSocket video stream, the socket's side: frames in, one JSON answer per processed frame out.

The session reads the socket, keeps the rate limit and the one waiting frame, and sends typed
answers; each frame goes to the stream's frames (``frames.stream.StreamFrames``: the scheduler's
plan, the perception path, the tracks and the stream's configuration, with no socket).

Latest frame wins: the stream holds at most one frame waiting to be processed, so when frames
come faster than the pipeline runs, the older waiting frame is dropped and counted; nothing
queues without bound, and a client that never reads only blocks its own answers.

Every message is counted against ``limits.ws_max_messages_per_s`` before it is read any further,
and replies to refused messages go out at most a few a second (the rest counted, and said in the
next): a client sending tiny messages in a loop no longer holds the event loop that every other
request shares. A client that keeps sending refused messages (over the message rate, or control
messages that do not parse) is closed with 1008 once it has sent ``limits.ws_max_protocol_errors``.

Only the client's close, the server's shutdown (uvicorn closes with 1012) or a protocol violation
(a message over the size limit: 1009; too many refused messages: 1008) end a stream; a client that vanishes mid-send ends it
quietly. A failure on one message is answered and the stream goes on; one that leaves the session
itself broken is logged, counted, and closes the stream with 1011, never by dropping the
connection. The messages are typed in ``serving/protocol.py`` and described in ``docs/stream-protocol.md``.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import time
from collections.abc import Awaitable, Callable
from dataclasses import dataclass, field

import anyio
import numpy as np
from numpy.typing import NDArray
from starlette.websockets import WebSocket, WebSocketDisconnect

from facing.core.errors import FacingError
from facing.service.config.settings import LimitSettings, StreamSettings
from facing.service.foxglove.view import StreamView
from facing.service.frames.stream import DetectedFrame, FrameAnswer
from facing.service.perception.imaging import decode_image
from facing.service.serving.http.decoding import Decoder
from facing.service.serving.metrics import Metrics
from facing.service.serving.plan_schemas import RobotPoseIn
from facing.service.serving.protocol import ConfigAck, FrameHeaderMessage, StreamCounts, StreamError, StreamResult, parse_client_message
from facing.service.serving.rate_limit import FrameRateLimit
from facing.service.serving.runtime import Runtime

log = logging.getLogger("facing")
# A server fault ends a stream with this close code only where the stream itself cannot go on;
# a frame that fails is answered with an error and the next frame is processed.
INTERNAL_ERROR_CLOSE = 1011
POLICY_CLOSE = 1008  # too many refused messages
# Replies to refused messages, after the first ws_max_protocol_errors at once: enough for a client
# to learn what it does wrong, too few for a flood of refusals to cost the server its event loop.
REFUSAL_REPLIES_PER_S = 4.0
# A client's refused messages are forgiven over a minute: a long stream with the odd bad config
# message stays open; one that keeps breaking the protocol does not.
PROTOCOL_ERRORS_FORGIVEN_PER_S_PER_LIMIT = 1 / 60


@dataclass
class MessageGuard:
    """The limits in front of everything a socket sends, plain state tested without a socket
    (``tests/service/serving/test_message_guard.py``): the message rate, the replies to refusals, and
    how many refusals a client may earn before it is closed. Each is a token bucket."""

    messages: FrameRateLimit
    replies: FrameRateLimit
    errors: FrameRateLimit
    most_errors: int
    unanswered: int = 0  # refusals not replied to since the last reply

    @classmethod
    def of(cls, limits: LimitSettings, stream: StreamSettings) -> MessageGuard:
        # At least a header and a frame for each frame stream.max_fps allows: a client keeping to the
        # frame rate the operator set is never refused, or closed, for the message rate.
        rate, most_errors = max(limits.ws_max_messages_per_s, 2 * stream.max_fps), limits.ws_max_protocol_errors
        return cls(
            messages=FrameRateLimit(rate, max(1, int(rate))),  # a second's messages at once
            replies=FrameRateLimit(REFUSAL_REPLIES_PER_S, most_errors),
            errors=FrameRateLimit(most_errors * PROTOCOL_ERRORS_FORGIVEN_PER_S_PER_LIMIT, most_errors),
            most_errors=most_errors,
        )

    def judge(self, refusal: StreamError, protocol_error: bool, now: float) -> tuple[str | None, StreamError | None]:
        """What a refused message earns: (the reason to close with 1008, else None; the reply to send, else None)."""
        if protocol_error and not self.errors.admit(now):
            return f"more than {self.most_errors} refused messages (limits.ws_max_protocol_errors)", None
        text = self.reply(refusal.error.message, now)
        return None, None if text is None else StreamError.of(refusal.error.code, text, refusal.frame_id)

    def too_many(self) -> StreamError:
        return StreamError.of(
            "too_many_messages", f"messages come faster than {self.messages.fps:g} per second; this one is dropped unread"
        )

    def reply(self, message: str, now: float) -> str | None:
        """The text of a refusal's reply, saying how many went unanswered before it; None when
        replies to refusals are over their rate (this one is counted instead)."""
        if not self.replies.admit(now):
            self.unanswered += 1
            return None
        if self.unanswered:
            message, self.unanswered = f"{message} ({self.unanswered} refusals before this one were not answered)", 0
        return message


@dataclass
class PendingFrame:
    data: bytes
    frame_id: int
    received_s: float  # monotonic clock
    capture_timestamp: float | None
    robot: RobotPoseIn | None = None  # the robot's pose when this frame was taken, from its header
    # The wall clock (ns) when the frame arrived: the Foxglove view's log time, beside ``received_s``
    # (monotonic) that measures its age. Taken as the slot takes the frame, just after the socket gave it.
    received_ns: int = field(default_factory=time.time_ns)

    @property
    def when(self) -> float:
        """The frame's time on the stream's clock: its capture time where the header gave one, else its arrival."""
        return self.capture_timestamp if self.capture_timestamp is not None else self.received_s

    @property
    def stamp_s(self) -> float:
        """The time its Foxglove messages carry: its capture time where the header gave one, else its
        arrival on the wall clock (the monotonic clock's seconds since boot would mean nothing there)."""
        return self.capture_timestamp if self.capture_timestamp is not None else self.received_ns / 1e9


@dataclass
class FrameSlot:
    """The one frame waiting to be processed, the rate limit in front of it, and the stream's
    counters: plain state, tested without a socket (``tests/service/serving/test_frame_slot.py``)."""

    rate_limit: FrameRateLimit
    counts: StreamCounts = field(default_factory=StreamCounts)
    pending: PendingFrame | None = None
    header: FrameHeaderMessage | None = None  # checked, waiting for the binary frame it describes
    binary_count: int = 0

    def offer(self, data: bytes, now: float) -> tuple[int, bool]:
        """A binary frame, as the header before it describes it, arriving at ``now`` (monotonic): its
        id, and whether it was taken into the slot (else refused for the rate limit). A frame taken
        replaces the one waiting, which is dropped: the latest frame wins."""
        header, self.header = self.header or FrameHeaderMessage(type="frame"), None
        frame_id = header.frame_id if header.frame_id is not None else self.binary_count
        self.binary_count += 1
        self.counts.received += 1
        admitted = self.rate_limit.admit(now)
        if not admitted or self.pending is not None:
            self.counts.dropped += 1
        if not admitted:
            self.counts.rate_limited += 1
            return frame_id, False
        self.pending = PendingFrame(data, frame_id, now, header.timestamp, header.robot)
        return frame_id, True

    def take(self) -> PendingFrame | None:
        frame, self.pending = self.pending, None
        return frame


class StreamSession:
    def __init__(self, websocket: WebSocket, runtime: Runtime, metrics: Metrics, decoder: Decoder) -> None:
        self.websocket, self.runtime, self.metrics = websocket, runtime, metrics
        self.work = FrameWork(runtime, metrics, decoder)
        self.slot = FrameSlot(FrameRateLimit(runtime.settings.stream.max_fps, runtime.settings.stream.max_burst))
        self.guard = MessageGuard.of(runtime.settings.limits, runtime.settings.stream)
        self.wake = asyncio.Event()
        self.send_lock = asyncio.Lock()
        stream = runtime.settings.stream
        self.stages = FrameStages(self.work, self.slot, self.wake, stream.pipeline, self.answer, stream.handoff == "late")

    async def run(self) -> None:
        """Serve until the client goes (the module's docstring says how a stream ends)."""
        try:
            async with anyio.create_task_group() as tasks:
                tasks.start_soon(self.stages.detect_frames)
                tasks.start_soon(self.stages.finish_frames)
                try:
                    await self.receive_messages()
                finally:
                    tasks.cancel_scope.cancel()
        except* (WebSocketDisconnect, ConnectionError, RuntimeError) as gone:
            # Starlette raises RuntimeError for a send after the close; nothing is left to tell.
            for exc in gone.exceptions:
                if isinstance(exc, RuntimeError) and "close" not in str(exc).lower() and "disconnect" not in str(exc).lower():
                    await close_on_fault(self.websocket, self.metrics, exc)
        except* Exception as broken:
            await close_on_fault(self.websocket, self.metrics, broken)
        finally:
            self.work.close()

    async def send(self, message: ConfigAck | StreamError | StreamResult) -> None:
        text = message.model_dump_json(by_alias=True)
        async with self.send_lock:
            await self.websocket.send_text(text)

    async def receive_messages(self) -> None:
        while True:
            try:
                message = await self.websocket.receive()
            except WebSocketDisconnect:
                return
            if message["type"] == "websocket.disconnect":
                return
            try:
                if not self.guard.messages.admit(time.monotonic()):
                    closed = await self.refuse(self.guard.too_many(), protocol_error=True)
                elif message.get("bytes") is not None:
                    closed = await self.take_frame(message["bytes"])
                elif message.get("text") is not None:
                    closed = await self.handle_control(message["text"])
                else:
                    closed = False
            except (WebSocketDisconnect, ConnectionError):
                raise
            except Exception:
                await self.send(internal_error(self.metrics, None))
                closed = False
            if closed:
                return

    async def refuse(self, refusal: StreamError, protocol_error: bool) -> bool:
        """A refused message answered (unless refusals come faster than they are replied to) and, as a
        protocol error, counted: the stream is closed with 1008 once there were too many. True when closed."""
        close, reply = self.guard.judge(refusal, protocol_error, time.monotonic())
        if close is not None:
            log.warning("stream closed with %d: %s", POLICY_CLOSE, close)
            await self.websocket.close(code=POLICY_CLOSE, reason=close)
            return True
        if reply is not None:
            await self.send(reply)
        return False

    async def take_frame(self, data: bytes) -> bool:
        """A frame into the waiting slot, or refused for the rate limit, with an error saying so
        (a frame rate limit is flow control, not a protocol error: it never closes the stream)."""
        dropped_before = self.slot.counts.dropped
        frame_id, taken = self.slot.offer(data, time.monotonic())
        self.metrics.frames.labels(outcome="received").inc()
        self.metrics.frames.labels(outcome="dropped").inc(self.slot.counts.dropped - dropped_before)
        if taken:
            self.wake.set()
            return False
        fps = self.runtime.settings.stream.max_fps
        return await self.refuse(
            StreamError.of("rate_limited", f"frames come faster than {fps:g} per second; this one is dropped", frame_id), False
        )

    async def handle_control(self, text: str) -> bool:
        """A frame header waits for its frame, silently; a config message is applied and answered
        with the whole configuration. A message refused changes nothing and is answered with an
        error, and counts as a protocol error. True when that closed the stream."""
        try:
            message = parse_client_message(text)
            if isinstance(message, FrameHeaderMessage):
                self.slot.header = message
                return False
            configuration = self.work.frames.configure(message.change())
        except FacingError as exc:
            return await self.refuse(StreamError.of(exc.code, str(exc)), protocol_error=True)
        await self.send(ConfigAck.of(configuration))
        return False

    async def answer(self, frame: PendingFrame, outcome: FrameAnswer | Exception) -> None:
        """A frame's answer sent, or its failure: an error the client can act on, or one logged."""
        if isinstance(outcome, FacingError):
            await self.send(StreamError.of(outcome.code, str(outcome), frame.frame_id))
        elif isinstance(outcome, Exception):
            await self.send(internal_error(self.metrics, frame.frame_id, outcome))
        else:
            self.slot.counts.processed += 1
            age_ms = (time.monotonic() - frame.received_s) * 1000
            await self.send(StreamResult.of(outcome, frame.frame_id, frame.capture_timestamp, age_ms, self.slot.counts))


class FrameStages:
    """A stream's frames through its ``FrameWork`` as two tasks, each answer handed to ``deliver``
    in the frames' order: the first stage takes the latest waiting frame and detects it, the second
    finishes it while the first detects the next (``pipelined``; else one frame at a time, both
    stages in the first task). The hand-off holds one frame, so that at most four are held
    (waiting, detecting, handed off, finishing); with ``take_late`` the first stage takes its next
    frame only once the second has taken the one before, so at most three are, and the frame
    detected is the newest there is (``stream.handoff``, P2 in docs/variants.md). A failure is
    handed on too, answered in its turn."""

    def __init__(
        self,
        work: FrameWork,
        slot: FrameSlot,
        wake: asyncio.Event,
        pipelined: bool,
        deliver: Callable[[PendingFrame, FrameAnswer | Exception], Awaitable[None]],
        take_late: bool = False,
    ) -> None:
        self.work, self.slot, self.wake, self.pipelined, self.deliver = work, slot, wake, pipelined, deliver
        self.take_late = take_late
        self.detected: asyncio.Queue[tuple[PendingFrame, DetectedFrame | Exception]] = asyncio.Queue(maxsize=1)

    async def detect_frames(self) -> None:
        while True:
            await self.wake.wait()
            self.wake.clear()
            if (frame := self.slot.take()) is None:
                continue
            if not self.pipelined:
                await self.deliver(frame, await caught(self.work.whole(frame)))
                continue
            detected: DetectedFrame | Exception
            try:
                detected = await self.work.detect(frame)
            except Exception as exc:
                detected = exc
            await self.detected.put((frame, detected))
            if self.take_late:
                await self.detected.join()  # until the second stage has taken it

    async def finish_frames(self) -> None:
        while True:
            taken = await self.detected.get()
            self.detected.task_done()  # taken: a first stage that takes late may take its next frame
            await self.finish(*taken)

    async def finish(self, frame: PendingFrame, detected: DetectedFrame | Exception) -> None:
        if isinstance(detected, Exception):
            await self.deliver(frame, detected)
        else:
            await self.deliver(frame, await caught(self.work.finish(frame, detected)))


async def caught(work: Awaitable[FrameAnswer]) -> FrameAnswer | Exception:
    """The answer ``work`` gives, or the exception it raised: a frame's failure is answered, not raised."""
    try:
        return await work
    except Exception as exc:
        return exc


def internal_error(metrics: Metrics, frame_id: int | None, exc: BaseException | None = None) -> StreamError:
    """A failure nobody expected (``exc``, else the one being handled): logged with its traceback,
    counted, and answered; the stream goes on."""
    log.error("stream: processing %s failed", "a control message" if frame_id is None else f"frame {frame_id}", exc_info=exc or True)
    metrics.internal_errors.labels(where="stream").inc()
    return StreamError.of("internal_error", "the server failed to process this message; it has been logged", frame_id)


async def close_on_fault(websocket: WebSocket, metrics: Metrics, exc: BaseException) -> None:
    log.error("stream failed; closing it with %d", INTERNAL_ERROR_CLOSE, exc_info=exc)
    metrics.internal_errors.labels(where="stream").inc()
    with contextlib.suppress(RuntimeError, ConnectionError, WebSocketDisconnect):  # the socket may be gone already
        await websocket.close(code=INTERNAL_ERROR_CLOSE, reason="the server failed; it has been logged")


class FrameWork:
    """A stream's frames from bytes to answers, away from the socket, in two stages: ``detect``
    decodes a frame in the decoder's threads with its deadline (limits.decode_timeout_s, so a frame
    that takes too long to decode is refused and frees its slot) and runs its detection; ``finish``
    reads its people and tracks and shows it on the Foxglove view. Each stage holds one of the
    server's frame slots, as a REST frame does, so the next frame's detection runs beside the frame
    before's landmarks."""

    def __init__(self, runtime: Runtime, metrics: Metrics, decoder: Decoder) -> None:
        self.runtime, self.metrics, self.decoder = runtime, metrics, decoder
        self.frames = runtime.stream_frames()
        self.view = None if runtime.foxglove is None else runtime.foxglove.stream()

    async def detect(self, frame: PendingFrame) -> DetectedFrame:
        async with self.runtime.frame_slots:
            image, started, decode_ms = await self.decoded(frame)
            robot = None if frame.robot is None else frame.robot.pose()
            return await anyio.to_thread.run_sync(self.frames.detect, image, frame.when, robot, started, decode_ms)

    async def whole(self, frame: PendingFrame) -> FrameAnswer:
        """Both stages in one frame slot, one after the other (``stream.pipeline`` false)."""
        async with self.runtime.frame_slots:
            image, started, decode_ms = await self.decoded(frame)
            answer = await anyio.to_thread.run_sync(self.process, frame, image, started, decode_ms)
        self.metrics.observe_frame(answer.timings_ms, len(answer.persons), "processed")
        return answer

    async def decoded(self, frame: PendingFrame) -> tuple[NDArray[np.uint8], float, float]:
        """The frame's image, decoded in the decoder's threads; when that began (``perf_counter``) and its milliseconds."""
        limits = self.runtime.settings.limits
        started = time.perf_counter()
        image = await self.decoder.run(lambda: decode_image(frame.data, limits.max_pixels, limits.max_side, limits.max_jpeg_scans))
        return image, started, (time.perf_counter() - started) * 1000

    async def finish(self, frame: PendingFrame, detected: DetectedFrame) -> FrameAnswer:
        async with self.runtime.frame_slots:
            answer = await anyio.to_thread.run_sync(self.finish_and_show, frame, detected)
        self.metrics.observe_frame(answer.timings_ms, len(answer.persons), "processed")
        return answer

    def process(self, frame: PendingFrame, image: NDArray[np.uint8], started: float, decode_ms: float) -> FrameAnswer:
        """A decoded frame's both stages, one after the other, in this thread."""
        robot = None if frame.robot is None else frame.robot.pose()
        answer = self.frames.process(image, frame.when, robot, started, decode_ms)
        if self.view is not None:
            show(self.view, answer, frame, self.metrics)
        return answer

    def finish_and_show(self, frame: PendingFrame, detected: DetectedFrame) -> FrameAnswer:
        answer = self.frames.finish(detected)
        if self.view is not None:
            show(self.view, answer, frame, self.metrics)
        return answer

    def close(self) -> None:
        if self.view is not None:
            self.view.close()


def show(view: StreamView, answer: FrameAnswer, frame: PendingFrame, metrics: Metrics) -> None:
    """The answer on the Foxglove view; a view that fails is logged and counted, never the frame's failure."""
    try:
        view.publish(frame.stamp_s, answer, sent=frame.data, received_ns=frame.received_ns)
    except Exception:
        log.exception("stream: the Foxglove view of frame %d failed", frame.frame_id)
        metrics.internal_errors.labels(where="foxglove").inc()
