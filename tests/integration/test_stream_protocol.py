"""The WebSocket protocol as a state machine: hypothesis sends any sequence of config messages,
frame headers, frames of real video at several resolutions, garbage and oversize messages to a real
server on loopback, and checks after every step that the stream is open and has answered as the
protocol says (frame ids included), in strict JSON."""

from __future__ import annotations

import json
from collections.abc import Iterator
from typing import Any, ClassVar

import pytest
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st
from hypothesis.stateful import RuleBasedStateMachine, invariant, rule, run_state_machine_as_test
from websockets.exceptions import ConnectionClosed
from websockets.protocol import State
from websockets.sync.client import ClientConnection, connect

from facing.service.serving.protocol import MAX_TIMESTAMP_S
from tests.frames import video_jpegs
from tests.integration.conftest import start_server, stop, wait_ready
from tests.strategies import JSON_VALUES, STREAM_CONTROL

pytestmark = pytest.mark.slow
MAX_MESSAGE_BYTES = 600_000  # this server's limit: a 1280 × 720 JPEG fits, the oversize rule does not
SIZES = [(320, 240), (640, 480), None, (1280, 720)]  # None: vtest.avi's native 768 × 576
FRAME_ERRORS = {"rate_limited", "unsupported_media_type", "empty_body", "invalid_image", "image_too_large", "internal_error"}


def strict_json(text: str | bytes) -> dict[str, Any]:
    """A message parsed as JSON proper: NaN and Infinity are not JSON, and a client's parser refuses them."""

    def refuse(constant: str) -> None:
        raise AssertionError(f"the server sent {constant}, which is not JSON: {text[:300]!r}")

    message = json.loads(text, parse_constant=refuse)
    assert isinstance(message, dict)
    return message


VALID_CONFIG = st.fixed_dictionaries(
    {"type": st.just("config")},
    optional={
        "budget_ms": st.floats(1, 1000),
        "detector": st.sampled_from(["hog", "haar", "movenet", "centernet"]),
        "detect_every": st.sampled_from(["auto", 1, 2, 5, 30]),
        "walking_fusion": st.booleans(),
        "camera": st.just({"fx": 500.0, "fy": 500.0, "cx": 320.0, "cy": 240.0, "height_m": 1.2, "pitch_rad": 0.1}) | st.none(),
        "robot": st.just({"x": 0.0, "y": 0.0, "yaw": 0.0}) | st.none(),
    },
)
HEADERS = st.fixed_dictionaries(
    {"type": st.just("frame")},
    optional={
        "frame_id": st.integers(-(2**53), 2**53) | JSON_VALUES,
        "timestamp": st.floats(allow_nan=False, allow_infinity=False) | JSON_VALUES,
        "robot": st.just({"x": 1.0, "y": -2.0, "yaw": 0.5}) | JSON_VALUES,
    },
)


class StreamProtocol(RuleBasedStateMachine):
    url: ClassVar[str]

    def __init__(self) -> None:
        super().__init__()
        self.ws = self.open_stream()

    def open_stream(self) -> ClientConnection:
        self.binaries = 0  # the server numbers header-less frames by binary messages seen
        self.header_id: int | None = None  # the frame id a pending header gives the next frame
        return connect(self.url.replace("http", "ws") + "/v1/stream", max_size=None, open_timeout=30)

    def teardown(self) -> None:
        self.ws.close()

    def receive(self) -> dict[str, Any]:
        return strict_json(self.ws.recv(timeout=60))

    def next_frame_id(self) -> int:
        frame_id = self.header_id if self.header_id is not None else self.binaries
        self.binaries += 1
        self.header_id = None
        return frame_id

    @rule(control=VALID_CONFIG | STREAM_CONTROL.filter(lambda c: c["type"] != "frame"))
    def configure(self, control: dict[str, Any]) -> None:
        self.ws.send(json.dumps(control))
        answer = self.receive()
        assert answer["type"] in ("config", "error"), answer
        if answer["type"] == "error":
            assert answer["error"]["code"] in ("invalid_control", "internal_error") and answer["error"]["message"]

    @rule(header=HEADERS)
    def frame_header(self, header: dict[str, Any]) -> None:
        self.ws.send(json.dumps(header))
        frame_id = header.get("frame_id")
        timestamp = header.get("timestamp")
        robot = header.get("robot")
        valid = (
            (frame_id is None or (isinstance(frame_id, int) and not isinstance(frame_id, bool)))
            and (
                timestamp is None
                or (isinstance(timestamp, (int, float)) and not isinstance(timestamp, bool) and abs(timestamp) <= MAX_TIMESTAMP_S)
            )
            and (robot is None or robot == {"x": 1.0, "y": -2.0, "yaw": 0.5})
        )
        if valid:  # a valid header waits silently for its frame
            self.header_id = frame_id
            return
        answer = self.receive()  # an invalid one is refused and the pending header stays as it was
        assert answer["type"] == "error" and answer["error"]["code"] == "invalid_control", answer

    @rule(
        size=st.sampled_from(SIZES),
        index=st.integers(0, 3),
        # Capture times as clients send them: steady, repeated, backwards, far apart, extreme.
        timestamp=st.none() | st.floats(0, 100) | st.floats(allow_nan=False, allow_infinity=False),
    )
    def frame(self, size: tuple[int, int] | None, index: int, timestamp: float | None) -> None:
        if timestamp is not None:  # a header of its own, replacing any pending one
            self.ws.send(json.dumps({"type": "frame", "timestamp": timestamp}))
            if abs(timestamp) <= MAX_TIMESTAMP_S:
                self.header_id = None
        expected = self.next_frame_id()
        self.ws.send(video_jpegs(100, 103, size)[index])
        answer = self.receive()
        if answer["type"] == "error" and answer["frame_id"] is None:  # the header was refused: a frame of no header
            assert answer["error"]["code"] == "invalid_control" and abs(timestamp or 0) > MAX_TIMESTAMP_S, answer
            answer = self.receive()
        assert answer["frame_id"] == expected, answer
        if answer["type"] == "result":
            width, height = size or (768, 576)
            assert (answer["image"]["width"], answer["image"]["height"]) == (width, height)
            assert all(isinstance(p["track_id"], int) for p in answer["persons"])
        else:
            assert answer["type"] == "error" and answer["error"]["code"] == "rate_limited", answer

    @rule(data=st.binary(max_size=2048))
    def garbage_frame(self, data: bytes) -> None:
        expected = self.next_frame_id()
        self.ws.send(data)
        answer = self.receive()
        assert answer["type"] == "error" and answer["frame_id"] == expected, answer
        assert answer["error"]["code"] in FRAME_ERRORS - {"internal_error"}, answer

    @rule(text=st.text(max_size=60).filter(lambda t: not t.strip().startswith("{")))
    def garbage_text(self, text: str) -> None:
        self.ws.send(text)
        answer = self.receive()
        assert answer["type"] == "error" and answer["error"]["code"] == "invalid_control", answer

    @rule()
    def oversize(self) -> None:
        """A protocol violation: the one message that ends a stream, with 1009, and only that stream."""
        code = None
        try:
            self.ws.send(b"\xff\xd8\xff" + b"\0" * MAX_MESSAGE_BYTES)
            while True:
                self.receive()
        except ConnectionClosed as closed:
            code = closed.rcvd.code if closed.rcvd else None
        except OSError:
            pass
        # The server closes while the message is still arriving, so TCP may reset the socket before
        # the client reads the close frame: no server can prevent that. Any close frame read is 1009.
        assert code in (1009, None)
        self.ws = self.open_stream()

    @invariant()
    def still_open(self) -> None:
        assert self.ws.protocol.state is State.OPEN


@pytest.fixture(scope="module")
def protocol_server() -> Iterator[str]:
    # Every step waits for its answer, so even 25 refused messages in a row are no flood; the limits
    # that close a flood with 1008 are tested in test_attacks_stream.py.
    env = {"FACING_LIMITS__MAX_REQUEST_BYTES": str(MAX_MESSAGE_BYTES), "FACING_LIMITS__WS_MAX_PROTOCOL_ERRORS": "1000"}
    process, url = start_server([], env=env)
    try:
        wait_ready(process, url)
        yield url
    finally:
        stop(process)


def test_any_sequence_of_messages_keeps_the_stream_open_and_answered(protocol_server: str) -> None:
    StreamProtocol.url = protocol_server
    run_state_machine_as_test(
        StreamProtocol,
        settings=settings(max_examples=150, stateful_step_count=25, deadline=None, suppress_health_check=list(HealthCheck)),
    )
