"""The soak: three streams and a REST client against one real server for minutes, with a health probe.

What it proves is what a long run of ordinary traffic does to the server: its resident memory after
warm-up (flat, or a slope that says it leaks), every answer an answer (no error message, no REST status
but 200) and ``/healthz`` answering fast throughout. Where the streams send faster than the cores
analyse, frames are dropped by design (the latest wins): a drop is not an error.
"""

from __future__ import annotations

import json
import threading
import time
from collections import Counter
from dataclasses import dataclass, field
from typing import Any

import httpx

from facing.bench.memory import rss_mib, trend
from facing.bench.probe import HealthProbes

STREAMS, STREAM_FPS, REST_PER_S, HEALTH_PER_S, SAMPLE_S = 3, 5.0, 2.0, 4.0, 5.0


@dataclass
class Tally:
    """What one client saw, counted under a lock: the threads of every client write into theirs."""

    sent: int = 0
    answered: int = 0
    errors: Counter[str] = field(default_factory=Counter)
    lock: threading.Lock = field(default_factory=threading.Lock)

    def count(self, answered: bool, error: str | None = None) -> None:
        with self.lock:
            self.answered += answered
            if error is not None:
                self.errors[error] += 1


def stream_client(url: str, jpegs: list[bytes], until: float, tally: Tally) -> None:
    from websockets.sync.client import connect

    with connect(url.replace("http", "ws") + "/v1/stream", max_size=None) as ws:

        def read() -> None:
            try:
                while True:
                    message = json.loads(ws.recv(timeout=10))
                    if message.get("type") == "result":
                        tally.count(True)
                    elif message.get("type") == "error":
                        tally.count(False, f"stream {message.get('error', {}).get('code', message)}")
            except TimeoutError:  # the stream has ended: nothing more comes
                return
            except Exception as error:  # noqa: BLE001 - a closed stream is an error to report, not to raise
                tally.count(False, f"stream closed: {error}")

        reader = threading.Thread(target=read)
        reader.start()
        started = time.perf_counter()
        while time.perf_counter() < until:
            ws.send(jpegs[tally.sent % len(jpegs)])
            tally.sent += 1
            time.sleep(max(0.0, started + tally.sent / STREAM_FPS - time.perf_counter()))
        reader.join()


def rest_client(url: str, jpegs: list[bytes], until: float, tally: Tally) -> None:
    with httpx.Client(timeout=30) as client:
        started = time.perf_counter()
        while time.perf_counter() < until:
            try:
                status = client.post(
                    f"{url}/v1/frames", content=jpegs[tally.sent % len(jpegs)], headers={"Content-Type": "image/jpeg"}
                ).status_code
                tally.count(status == 200, None if status == 200 else f"REST {status}")
            except httpx.HTTPError as error:
                tally.count(False, f"REST {type(error).__name__}")
            tally.sent += 1
            time.sleep(max(0.0, started + tally.sent / REST_PER_S - time.perf_counter()))


def soak(url: str, pid: int, jpegs: list[bytes], minutes: float) -> dict[str, Any]:
    """``STREAMS`` streams at ``STREAM_FPS`` and a REST client at ``REST_PER_S`` for ``minutes``;
    the server's RSS every ``SAMPLE_S`` and ``/healthz`` ``HEALTH_PER_S`` times a second (a new
    connection each, as a probe makes)."""
    until = time.perf_counter() + minutes * 60
    streams, rest = [Tally() for _ in range(STREAMS)], Tally()
    clients = [threading.Thread(target=stream_client, args=(url, jpegs, until, tally)) for tally in streams]
    clients.append(threading.Thread(target=rest_client, args=(url, jpegs, until, rest)))
    for client in clients:
        client.start()
    started = time.perf_counter()
    samples: list[tuple[float, float]] = []
    with HealthProbes(url, HEALTH_PER_S) as health:
        while time.perf_counter() < until:
            samples.append((time.perf_counter() - started, rss_mib(pid)))
            time.sleep(max(0.0, min(SAMPLE_S, until - time.perf_counter())))
    for client in clients:
        client.join()
    samples.append((time.perf_counter() - started, rss_mib(pid)))
    errors = sum((tally.errors for tally in (*streams, rest)), Counter[str]())
    return {
        "minutes": minutes,
        "clients": f"{STREAMS} streams at {STREAM_FPS:g} fps, REST at {REST_PER_S:g}/s",
        "stream_frames_sent": sum(t.sent for t in streams),
        "stream_frames_answered": sum(t.answered for t in streams),
        "rest_sent": rest.sent,
        "rest_200": rest.answered,
        "errors": sum(errors.values()),
        "error_kinds": ", ".join(f"{kind} × {n}" for kind, n in errors.most_common()) or "none",
        "healthz_p50_ms": round(health.percentile_ms(50), 1),
        "healthz_p99_ms": round(health.p99_ms(), 1),
        "healthz_failures": health.failures,
        **trend(samples),
    }
