"""A bounded load on loopback: REST clients and streams together for a minute, no errors, flat memory."""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path

import httpx
import pytest
from websockets.sync.client import connect

from tests.frames import encode, frame_rgb
from tests.integration.conftest import start_server, stop, wait_ready

pytestmark = pytest.mark.slow
SECONDS = 60.0


def rss_mib(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    raise AssertionError("no VmRSS")


def test_a_minute_of_rest_and_streams_together(tmp_path: Path) -> None:
    log = tmp_path / "server.log"
    process, url = start_server([], log_path=log)
    wait_ready(process, url)
    jpegs = [encode(frame_rgb(f)) for f in (100, 120, 140)]
    deadline = time.monotonic() + SECONDS
    failures: list[str] = []
    counts = {"rest": 0, "stream": 0}
    lock = threading.Lock()

    def rest_client() -> None:
        with httpx.Client(base_url=url, timeout=60) as client:
            i = 0
            while time.monotonic() < deadline:
                response = client.post("/v1/frames", content=jpegs[i % 3], headers={"Content-Type": "image/jpeg"})
                with lock:
                    counts["rest"] += 1
                    if response.status_code != 200:
                        failures.append(f"REST {response.status_code}: {response.text[:200]}")
                i += 1

    def stream_client() -> None:
        with connect(url.replace("http", "ws") + "/v1/stream", max_size=None) as ws:
            stop_reading = threading.Event()

            def read() -> None:
                while not stop_reading.is_set():
                    try:
                        message = json.loads(ws.recv(timeout=1))
                    except TimeoutError:
                        continue
                    except Exception:  # noqa: BLE001 - the socket closed at the end
                        return
                    with lock:
                        if message.get("type") == "result":
                            counts["stream"] += 1
                        elif message.get("type") == "error":
                            failures.append(f"stream error: {message['error']}")

            reader = threading.Thread(target=read)
            reader.start()
            i = 0
            while time.monotonic() < deadline:
                ws.send(jpegs[i % 3])
                i += 1
                time.sleep(1 / 7)
            time.sleep(1.0)
            stop_reading.set()
            reader.join()

    try:
        threads = [threading.Thread(target=rest_client) for _ in range(2)] + [threading.Thread(target=stream_client) for _ in range(2)]
        for t in threads:
            t.start()
        time.sleep(15)  # warm: the allocator and the pools have grown to their working size
        warm = rss_mib(process.pid)
        for t in threads:
            t.join(timeout=SECONDS + 60)
        end = rss_mib(process.pid)
        assert not failures, failures[:5]
        assert counts["rest"] >= 20 and counts["stream"] >= 20, counts
        assert end - warm < 40, f"memory grew from {warm:.0f} to {end:.0f} MiB"
        assert httpx.get(f"{url}/readyz").status_code == 200
    finally:
        stop(process)
    assert "Traceback" not in log.read_text()
