"""One WebSocket client flooding the server must not slow everyone: every message counts against
``limits.ws_max_messages_per_s`` before it is parsed, refusals are answered a few a second, and a
client that keeps breaking the protocol is closed with 1008. On a real server, over loopback."""

from __future__ import annotations

import json
import re
import threading
import time
from collections.abc import Iterator

import pytest
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from facing.bench.probe import HealthProbes
from tests.frames import encode, frame_rgb
from tests.integration.conftest import start_server, stop, wait_ready

pytestmark = pytest.mark.slow

FLOOD_S = 3.0  # each flood's length: bounded, and long enough that a flood never closed would show
# /healthz's p99 beside a flood: 50 ms is the goal (docs/limits.md records what was measured); this
# shared 2-core machine runs the flooder, the server and the poller at once, so the test allows more.
HEALTHZ_P99_MS = 100.0  # measured 10 to 12 ms (probed from a process of its own); seconds before the message-rate limits


@pytest.fixture(scope="module")
def server() -> Iterator[str]:
    process, url = start_server([])
    try:
        wait_ready(process, url)
        yield url
    finally:
        stop(process)


def ws_url(url: str) -> str:
    return url.replace("http", "ws") + "/v1/stream"


def stream_well(url: str, stop_at: float, answers: list[str]) -> None:
    """A client that keeps to the rules: one frame, waits for its answer, again."""
    jpeg = encode(frame_rgb()[::2, ::2])
    with connect(ws_url(url), max_size=None, open_timeout=30) as ws:
        while time.monotonic() < stop_at:
            ws.send(jpeg)
            answers.append(json.loads(ws.recv(timeout=30))["type"])
            time.sleep(0.1)


def flood(url: str, message: bytes | str, stop_at: float) -> int | None:
    """``message`` in a loop on one connection until the server closes it or ``stop_at``: the close
    code (None when the flood outlived the window, as every flood did before the limits)."""
    # max_queue=None: the flooder never reads, and its library must not stop reading for it.
    with connect(ws_url(url), max_size=None, max_queue=None, open_timeout=30) as ws:
        try:
            while time.monotonic() < stop_at:
                ws.send(message)
        except ConnectionClosed as closed:
            return closed.rcvd.code if closed.rcvd else None
    return None


@pytest.mark.parametrize(
    "message", [b"\x01\x02\x03", "{", '{"type": "config", "budget_ms": -1}'], ids=["3-byte binary", "brace", "bad config"]
)
def test_a_flooding_client_is_closed_and_the_server_keeps_answering(server: str, message: bytes | str) -> None:
    answers: list[str] = []
    with HealthProbes(server) as probes:
        stop_at = time.monotonic() + FLOOD_S
        good = threading.Thread(target=stream_well, args=(server, stop_at, answers))
        good.start()
        code = flood(server, message, stop_at)
        good.join(timeout=60)
    p99 = probes.p99_ms()
    print(f"flood {message!r}: closed with {code}; /healthz p99 {p99:.1f} ms over {len(probes.latencies_ms)} probes")
    assert code == 1008 and probes.failures == 0
    assert p99 <= HEALTHZ_P99_MS, f"/healthz p99 {p99:.0f} ms beside the flood"
    assert "result" in answers, answers  # the well-behaved stream beside it was answered


def test_refusals_are_answered_a_few_a_second_and_counted() -> None:
    """Frames over the frame rate (flow control, never a close): the replies are limited, and a
    later one says how many went unanswered, so that every refusal is accounted for."""
    # One frame per 100 s: the first frame is taken, every later one refused for the frame rate.
    process, url = start_server([], env={"FACING_STREAM__MAX_FPS": "0.01", "FACING_STREAM__MAX_BURST": "1"})
    try:
        wait_ready(process, url)
        with connect(ws_url(url), max_size=None, max_queue=None, open_timeout=30) as ws:
            for _ in range(101):  # within the message rate
                ws.send(b"\x01\x02\x03")
            time.sleep(1.0)  # the replies' bucket refills: the next refusal is answered, with the count
            ws.send(b"\x01\x02\x03")
            replies = []
            while True:
                try:
                    replies.append(json.loads(ws.recv(timeout=2)))
                except TimeoutError:
                    break
        refused = [r for r in replies if r["type"] == "error" and r["error"]["code"] == "rate_limited"]
        assert 20 <= len(refused) <= 40, len(refused)  # the first 20 at once, then a few a second
        unanswered = [int(m.group(1)) for r in refused if (m := re.search(r"\((\d+) refusals before", r["error"]["message"]))]
        assert unanswered and len(refused) + sum(unanswered) == 101, (len(refused), unanswered)
    finally:
        stop(process)
