"""What a hostile or careless WebSocket client can do, and that the server shrugs it off."""

from __future__ import annotations

import json
import time

import httpx
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from tests.frames import encode, frame_rgb
from tests.integration.conftest import start_server, stop, wait_ready
from tests.strategies import STREAM_CONTROL

pytestmark = pytest.mark.slow


def ws_url(server_url: str) -> str:
    return server_url.replace("http", "ws") + "/v1/stream"


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(messages=st.lists(STREAM_CONTROL, min_size=1, max_size=5))
def test_any_control_message_is_answered_and_the_stream_goes_on(server_url: str, messages: list[dict[str, object]]) -> None:
    with connect(ws_url(server_url), max_size=None) as ws:
        for message in messages:
            ws.send(json.dumps(message))
            if message["type"] != "frame":  # a valid frame header waits for its frame, silently
                answer = json.loads(ws.recv(timeout=10))
                assert answer["type"] in ("config", "error"), answer
        ws.send(json.dumps({"type": "config", "budget_ms": 500}))
        while json.loads(ws.recv(timeout=10))["type"] != "config":
            pass


def test_a_message_over_the_size_limit_closes_only_that_stream() -> None:
    process, url = start_server([], env={"FACING_LIMITS__MAX_REQUEST_BYTES": "100000"})
    try:
        wait_ready(process, url)
        code = None
        try:
            with connect(ws_url(url), max_size=None) as ws:
                try:  # the close comes while the client is still sending, or right after
                    ws.send(b"\xff" * 150_000)
                    ws.recv(timeout=30)
                except ConnectionClosed as closed:
                    code = closed.rcvd.code if closed.rcvd else None
        except OSError:  # the server may reset the socket under the client's closing handshake
            pass
        assert code == 1009
        with connect(ws_url(url), max_size=None) as ws:  # the next stream is served
            ws.send(encode(frame_rgb()[::2, ::2]))  # a half-size frame, under this server's limit
            assert json.loads(ws.recv(timeout=30))["type"] == "result"
    finally:
        stop(process)


def test_a_client_that_never_reads_does_not_hold_up_others(server_url: str) -> None:
    jpeg = encode(frame_rgb())
    with connect(ws_url(server_url), max_size=None) as lazy:
        for _ in range(40):  # answers pile up unread on its socket; its frames are dropped, latest wins
            lazy.send(jpeg)
            time.sleep(0.03)
        started = time.monotonic()
        response = httpx.post(f"{server_url}/v1/frames", content=jpeg, headers={"Content-Type": "image/jpeg"}, timeout=30)
        assert response.status_code == 200 and time.monotonic() - started < 10
        with connect(ws_url(server_url), max_size=None) as other:
            other.send(jpeg)
            assert json.loads(other.recv(timeout=30))["type"] == "result"
