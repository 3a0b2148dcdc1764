"""A bounded load on loopback: REST clients (hostile boxes among good requests) and full-resolution
streams together for a minute; no 5xx, no dropped connection, a flat memory high-water mark."""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path

import httpx
import pytest
from websockets.sync.client import connect

from facing.bench.memory import rss_mib
from tests.frames import video_jpegs
from tests.integration.conftest import start_server, stop, wait_ready

pytestmark = pytest.mark.slow
SECONDS = 60.0
# Boxes a confused or hostile client sends, among good requests: far too big, huge in number,
# outside, slivers, over the edges. Each is answered 200 or 422, never more.
HOSTILE_BOXES = [
    [[0, 0, 15000, 15000]],
    [[0, 0, 1e12, 1e12]],
    [[-1000, -1000, 3072, 3072]] * 256,
    [[767.9, 575.9, 1, 1]],
    [[900, 100, 50, 100]],
    [[-40, 500, 60, 200], [700, -50, 100, 200]],
    [[0, 0, 0.5, 0.5]],
]


def test_a_minute_of_hostile_rest_and_full_resolution_streams_together(tmp_path: Path) -> None:
    log = tmp_path / "server.log"
    process, url = start_server([], log_path=log)
    wait_ready(process, url)
    native = video_jpegs(100, 160)  # 768 × 576, as the camera gives them
    wide = video_jpegs(100, 160, (1280, 720))
    deadline = time.monotonic() + SECONDS
    failures: list[str] = []
    counts = {"rest": 0, "hostile": 0, "stream": 0}
    lock = threading.Lock()

    def fail(message: str) -> None:
        with lock:
            failures.append(message)

    def rest_client() -> None:
        with httpx.Client(base_url=url, timeout=60) as client:  # one connection, reused: a reset shows
            i = 0
            while time.monotonic() < deadline:
                hostile = i % 2 == 1
                params = {"boxes": json.dumps(HOSTILE_BOXES[(i // 2) % len(HOSTILE_BOXES)])} if hostile else {}
                try:
                    response = client.post(
                        "/v1/frames", params=params, content=native[i % len(native)], headers={"Content-Type": "image/jpeg"}
                    )
                except httpx.TransportError as exc:
                    fail(f"REST connection dropped: {exc!r}")
                    return
                with lock:
                    counts["hostile" if hostile else "rest"] += 1
                if response.status_code >= 500 or (not hostile and response.status_code != 200):
                    fail(f"REST {response.status_code}: {response.text[:200]}")
                i += 1

    def stream_client(jpegs: tuple[bytes, ...]) -> None:
        with connect(url.replace("http", "ws") + "/v1/stream", max_size=None) as ws:
            done = threading.Event()

            def read() -> None:
                while not done.is_set():
                    try:
                        message = json.loads(ws.recv(timeout=1))
                    except TimeoutError:
                        continue
                    except Exception as exc:  # noqa: BLE001 - any end of the stream before ours is a failure
                        if not done.is_set():
                            fail(f"stream dropped: {exc!r}")
                        return
                    if message.get("type") == "result":
                        with lock:
                            counts["stream"] += 1
                    elif message.get("type") == "error":
                        fail(f"stream error: {message['error']}")

            reader = threading.Thread(target=read)
            reader.start()
            i = 0
            while time.monotonic() < deadline:
                ws.send(json.dumps({"type": "frame", "frame_id": i, "timestamp": i / 7}))
                ws.send(jpegs[i % len(jpegs)])
                i += 1
                time.sleep(1 / 7)
            time.sleep(2.0)
            done.set()
            reader.join()

    try:
        threads = [threading.Thread(target=rest_client) for _ in range(2)]
        threads += [threading.Thread(target=stream_client, args=(jpegs,)) for jpegs in (native, wide)]
        for t in threads:
            t.start()
        time.sleep(15)  # warm: the allocator and the pools have grown to their working size
        warm = rss_mib(process.pid, "VmHWM")
        for t in threads:
            t.join(timeout=SECONDS + 60)
        end = rss_mib(process.pid, "VmHWM")
        assert not failures, failures[:5]
        assert counts["rest"] >= 20 and counts["hostile"] >= 20 and counts["stream"] >= 20, counts
        assert end - warm < 40, f"the memory high-water mark rose from {warm:.0f} to {end:.0f} MiB"
        assert httpx.get(f"{url}/readyz").status_code == 200
    finally:
        stop(process)
    assert "Traceback" not in log.read_text()
