"""Attacks on connections and decoding against a real server on loopback: idle and slow sockets,
images that cost more to decode than they weigh, crops that add up. Each gets a clear 4xx or a
closed connection, and /healthz answers fast throughout. Bounded loops, loopback only."""

from __future__ import annotations

import json
import select
import socket
import threading
import time
from collections.abc import Iterator
from urllib.parse import urlsplit

import httpx
import pytest

from facing.bench.memory import rss_mib
from facing.bench.probe import healthz_ms
from tests.frames import encode, frame_rgb
from tests.integration.conftest import start_server, stop, wait_ready
from tests.metrics import served_metric, wait_for_metric
from tests.service.perception.crafted import jpeg_claiming, jpeg_with_repeated_scans, png_of_zeros

pytestmark = pytest.mark.slow

HEADER_TIMEOUT_S, BODY_TIMEOUT_S, DECODE_TIMEOUT_S, SLOTS = 1.0, 2.0, 0.3, 4
ENV = {
    "FACING_LIMITS__HEADER_TIMEOUT_S": str(HEADER_TIMEOUT_S),
    "FACING_LIMITS__BODY_TIMEOUT_S": str(BODY_TIMEOUT_S),
    "FACING_LIMITS__KEEP_ALIVE_TIMEOUT_S": "1",
    "FACING_LIMITS__DECODE_TIMEOUT_S": str(DECODE_TIMEOUT_S),
    "FACING_LIMITS__MAX_CONNECTIONS": str(SLOTS),
    "FACING_LIMITS__MAX_CONCURRENT_FRAMES": "1",
}
HEALTH_BOUND_S = 0.25  # one probe, on two cores shared with the test and its attacks; docs/limits.md has the measured p99s
SLACK_S = 3.0


@pytest.fixture(scope="module")
def server() -> Iterator[tuple[str, int]]:
    process, url = start_server([], env=ENV)
    try:
        wait_ready(process, url)
        yield url, process.pid
    finally:
        stop(process)


def address(url: str) -> tuple[str, int]:
    parts = urlsplit(url)
    return parts.hostname or "127.0.0.1", parts.port or 80


def healthz_s(url: str) -> float:
    """One probe's seconds, on a new connection as a kubelet's (``httpx.get`` would add 30 ms of its own)."""
    ms, status = healthz_ms(url)
    assert status == 200
    return ms / 1000


def a_frame(url: str) -> httpx.Response:
    return httpx.post(f"{url}/v1/frames", content=encode(frame_rgb()), headers={"Content-Type": "image/jpeg"}, timeout=60)


def closed_within(sock: socket.socket, timeout_s: float) -> bool:
    """Whether the server closes ``sock`` within ``timeout_s`` (what it sends first is read past)."""
    deadline = time.monotonic() + timeout_s
    while (left := deadline - time.monotonic()) > 0:
        sock.settimeout(left)
        try:
            if sock.recv(65536) == b"":
                return True
        except TimeoutError:
            return False
        except ConnectionResetError:
            return True
    return False


def test_idle_sockets_take_no_request_slot_and_are_closed_after_the_header_timeout(server: tuple[str, int]) -> None:
    url, _ = server
    idle = [socket.create_connection(address(url)) for _ in range(63)]  # 63 froze every route, the probes too
    try:
        assert healthz_s(url) < HEALTH_BOUND_S
        assert a_frame(url).status_code == 200
        started = time.monotonic()
        assert all(closed_within(s, HEADER_TIMEOUT_S + SLACK_S) for s in idle)
        assert time.monotonic() - started <= HEADER_TIMEOUT_S + SLACK_S
    finally:
        for s in idle:
            s.close()


def test_headers_sent_in_part_are_closed_after_the_header_timeout(server: tuple[str, int]) -> None:
    url, _ = server
    with socket.create_connection(address(url)) as sock:
        sock.sendall(b"POST /v1/frames HTTP/1.1\r\nHost: facing\r\nContent-Type: image/jpeg\r\n")
        started = time.monotonic()
        assert closed_within(sock, HEADER_TIMEOUT_S + SLACK_S)
        assert time.monotonic() - started >= HEADER_TIMEOUT_S * 0.5


def slow_body(url: str, length: int = 1000) -> socket.socket:
    sock = socket.create_connection(address(url))
    head = f"POST /v1/frames HTTP/1.1\r\nHost: facing\r\nContent-Type: image/jpeg\r\nContent-Length: {length}\r\n\r\n"
    sock.sendall(head.encode() + b"\xff")
    return sock


def test_a_body_sent_a_byte_at_a_time_gets_408_within_the_body_timeout(server: tuple[str, int]) -> None:
    url, _ = server
    with slow_body(url) as sock:
        started = time.monotonic()
        answer = b""
        while time.monotonic() - started < BODY_TIMEOUT_S + SLACK_S:  # a byte every 0.25 s until answered
            if select.select([sock], [], [], 0.25)[0]:
                chunk = sock.recv(65536)
                answer += chunk
                if not chunk:
                    break
            else:
                sock.sendall(b"\x00")
        elapsed = time.monotonic() - started
    head, _, body = answer.partition(b"\r\n\r\n")
    assert head.startswith(b"HTTP/1.1 408"), answer[:200]
    assert b"connection: close" in head.lower()
    assert json.loads(body)["error"]["code"] == "request_timeout"
    assert b"not received whole within 2 s" in body
    assert BODY_TIMEOUT_S * 0.9 <= elapsed <= BODY_TIMEOUT_S + SLACK_S


def test_requests_past_the_slots_get_503_while_health_and_readiness_answer(server: tuple[str, int]) -> None:
    url, _ = server
    held = [slow_body(url) for _ in range(SLOTS)]  # each a request in flight, its body never whole
    try:
        time.sleep(0.3)
        busy = a_frame(url)
        assert busy.status_code == 503 and busy.json()["error"]["code"] == "busy", busy.text
        assert "limits.max_connections" in busy.json()["error"]["message"] and busy.headers["retry-after"] == "1"
        assert healthz_s(url) < HEALTH_BOUND_S
        assert httpx.get(f"{url}/readyz", timeout=10).status_code == 200
        assert all(closed_within(s, BODY_TIMEOUT_S + SLACK_S) for s in held)  # the 408s free the slots
    finally:
        for s in held:
            s.close()
    assert a_frame(url).status_code == 200


ATTACKS = {
    "1,005 scans": (jpeg_with_repeated_scans(1000), "image/jpeg", None, 413, "1005 scans; at most 32"),
    "631-byte 4096 × 4096 JPEG": (jpeg_claiming(4096, 4096), "image/jpeg", None, 400, "truncated or corrupt"),
    "1 × 16,777,216 PNG": (png_of_zeros(1, 1 << 24), "image/png", None, 413, "longest side may be at most 8192"),
    "32,767 × 1 PNG with boxes": (png_of_zeros(32767, 1), "image/png", "[[0, 0, 1, 1]]", 413, "longest side may be at most 8192"),
}


@pytest.mark.parametrize("name", ATTACKS)
def test_images_that_cost_more_than_they_weigh_are_refused_from_their_header(server: tuple[str, int], name: str) -> None:
    url, _ = server
    data, content_type, boxes, status, message = ATTACKS[name]
    started = time.perf_counter()
    response = httpx.post(
        f"{url}/v1/frames", content=data, params={"boxes": boxes} if boxes else {}, headers={"Content-Type": content_type}, timeout=60
    )
    assert response.status_code == status, response.text
    assert message in response.json()["error"]["message"]
    assert time.perf_counter() - started < 1.0  # refused before decoding: decoding any of them takes seconds
    assert healthz_s(url) < HEALTH_BOUND_S


def test_a_decode_past_its_deadline_is_refused_and_frees_its_slot(server: tuple[str, int]) -> None:
    url, _ = server
    slow = jpeg_with_repeated_scans(26)  # 31 scans: allowed, but about a second to decode
    started = time.perf_counter()
    response = httpx.post(f"{url}/v1/frames", content=slow, headers={"Content-Type": "image/jpeg"}, timeout=60)
    assert response.status_code == 413, response.text
    assert "took longer than 0.3 s (limits.decode_timeout_s)" in response.json()["error"]["message"]
    assert time.perf_counter() - started < DECODE_TIMEOUT_S + 1.0
    # The one frame slot is free again while that decode runs on in its thread.
    assert a_frame(url).status_code == 200
    assert healthz_s(url) < HEALTH_BOUND_S


def test_crops_are_bounded_together_by_what_one_frame_may_cost(server: tuple[str, int]) -> None:
    url, pid = server
    crop = png_of_zeros(4096, 4096)  # 1-bit, 2 KB: 48 MB as RGB
    before = rss_mib(pid, "VmHWM")
    response = httpx.post(f"{url}/v1/crops", files=[("images", ("crop.png", crop, "image/png"))] * 48, timeout=60)
    assert response.status_code == 413, response.text
    assert "the crops up to images[1] are 33554432 pixels" in response.json()["error"]["message"]
    assert rss_mib(pid, "VmHWM") - before < 100  # none decoded: 48 of them took 2.2 GB
    small = encode(frame_rgb()[:128, :64])
    fine = httpx.post(f"{url}/v1/crops", files=[("images", ("crop.jpg", small, "image/jpeg"))] * 8, timeout=60)
    assert fine.status_code == 200 and len(fine.json()["crops"]) == 8, fine.text
    assert healthz_s(url) < HEALTH_BOUND_S


def test_a_request_whose_client_has_gone_is_abandoned_before_its_analysis(server: tuple[str, int]) -> None:
    url, _ = server
    analysed: dict[str, str] = {"name": "facing_stage_seconds_count", "stage": "total"}
    abandoned: dict[str, str] = {"name": "facing_requests_total", "route": "/v1/frames", "status": "400"}
    before_analysed, before_abandoned = served_metric(url, **analysed), served_metric(url, **abandoned)
    frame = frame_rgb()
    height, width = frame.shape[:2]
    # Seconds of analysis, the landmarks read for every box: the one frame slot held meanwhile.
    boxes = json.dumps([[0, 0, width, height]] * 256)
    holder: list[int] = []
    thread = threading.Thread(
        target=lambda: holder.append(
            httpx.post(
                f"{url}/v1/frames",
                params={"boxes": boxes, "budget_ms": 60000},
                content=encode(frame),
                headers={"Content-Type": "image/jpeg"},
                timeout=120,
            ).status_code
        )
    )
    thread.start()
    wait_for_metric(url, "facing_frame_slots_in_use", 1)  # the holder's frame is in the one slot
    body = encode(frame)
    with socket.create_connection(address(url)) as gone:  # a whole request, then the client leaves while it waits for the slot
        head = f"POST /v1/frames HTTP/1.1\r\nHost: facing\r\nContent-Type: image/jpeg\r\nContent-Length: {len(body)}\r\n\r\n"
        gone.sendall(head.encode() + body)
        wait_for_metric(url, "facing_frame_slots_waiting", 1)
        assert served_metric(url, "facing_frame_slots_in_use") == 1  # still the holder's: seconds of analysis
    thread.join(timeout=120)
    assert holder == [200]
    deadline = time.monotonic() + 10
    while served_metric(url, **abandoned) == before_abandoned and time.monotonic() < deadline:
        time.sleep(0.1)
    assert served_metric(url, **abandoned) == before_abandoned + 1  # answered 400 to nobody, and logged
    assert served_metric(url, **analysed) == before_analysed + 1  # the holder's frame only


def test_a_kept_alive_connection_whose_next_headers_stall_is_closed(server: tuple[str, int]) -> None:
    url, _ = server
    with socket.create_connection(address(url)) as sock:
        sock.sendall(b"GET /healthz HTTP/1.1\r\nHost: facing\r\n\r\n")
        sock.settimeout(10)
        answer = b""
        for _ in range(10):  # the whole answer, its body too, before the next request begins
            answer += sock.recv(65536)
            if answer.endswith(b'{"status":"ok"}'):
                break
        assert answer.startswith(b"HTTP/1.1 200") and answer.endswith(b'{"status":"ok"}'), answer
        sock.sendall(b"GET /healthz HTTP/1.1\r\nHost: fa")  # the next request begun, then nothing: the keep-alive timer is off
        started = time.monotonic()
        assert closed_within(sock, HEADER_TIMEOUT_S + SLACK_S)
        assert time.monotonic() - started >= HEADER_TIMEOUT_S * 0.5


def test_a_streams_frames_are_decoded_under_the_same_checks_and_deadline(server: tuple[str, int]) -> None:
    """A stream's frame is refused from its header as a REST frame is, and a slow decode is refused
    at the deadline with the stream going on: the same decoder, the same settings."""
    import json

    from websockets.sync.client import connect

    from tests.frames import encode, frame_rgb

    url, _ = server
    with connect(url.replace("http", "ws") + "/v1/stream", max_size=None) as ws:
        answers = []
        for frame_id, data in enumerate([jpeg_with_repeated_scans(1000), jpeg_with_repeated_scans(26), encode(frame_rgb())]):
            ws.send(json.dumps({"type": "frame", "frame_id": frame_id, "timestamp": frame_id * 0.5}))
            ws.send(data)
            answers.append(json.loads(ws.recv(timeout=60)))
    scans, slow, good = answers
    assert (
        scans["type"] == "error" and scans["error"]["code"] == "image_too_large" and "1005 scans; at most 32" in scans["error"]["message"]
    )
    assert slow["type"] == "error" and "took longer than 0.3 s (limits.decode_timeout_s)" in slow["error"]["message"]
    assert good["type"] == "result" and good["frame_id"] == 2
