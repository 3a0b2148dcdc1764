"""``/healthz`` probed as a kubelet probes it: a new connection each time, from a process of its own.

Both matter to what a probe measures. ``httpx.get`` spends some 30 ms of its own making a client (its
TLS context too) before it sends a byte, against 3 ms for the server to answer on an idle machine; and
a probe in the process of the clients that load the server waits for their threads' hold on Python's
lock. Timed that way, ``/healthz`` read 73 ms at the p50 beside three streams where it answered in 5.
"""

from __future__ import annotations

import multiprocessing
import socket
import time
from multiprocessing.synchronize import Event
from types import TracebackType
from urllib.parse import urlsplit

import numpy as np

REQUEST = b"GET /healthz HTTP/1.1\r\nHost: facing\r\nConnection: close\r\n\r\n"


def healthz_status(url: str, timeout_s: float = 10.0) -> int:
    """``GET /healthz`` on a new connection: its status, or 0 where none came in ``timeout_s``."""
    parts = urlsplit(url)
    try:
        with socket.create_connection((parts.hostname or "127.0.0.1", parts.port or 80), timeout=timeout_s) as connection:
            connection.sendall(REQUEST)
            answer = b""
            while chunk := connection.recv(65536):
                answer += chunk
        return int(answer.split(b" ", 2)[1])
    except (OSError, IndexError, ValueError):
        return 0


def healthz_ms(url: str) -> tuple[float, int]:
    """One probe's milliseconds and status."""
    started = time.perf_counter()
    status = healthz_status(url)
    return (time.perf_counter() - started) * 1000, status


def probe_until_stopped(url: str, per_s: float, ready: Event, stop: Event, results: multiprocessing.Queue) -> None:  # type: ignore[type-arg]
    latencies: list[float] = []
    failures = 0
    while not stop.is_set():
        ms, status = healthz_ms(url)
        latencies.append(ms)
        failures += status != 200
        ready.set()
        time.sleep(max(0.0, 1 / per_s - ms / 1000))
    results.put((latencies, failures))


class HealthProbes:
    """``/healthz`` probed ``per_s`` times a second from a process of its own while the block runs:
    ``with HealthProbes(url) as probes: …`` then ``probes.p99_ms()`` and ``probes.failures``."""

    def __init__(self, url: str, per_s: float = 20.0) -> None:
        context = multiprocessing.get_context("spawn")  # nothing of the caller's threads comes along
        self.ready, self.stop, self.results = context.Event(), context.Event(), context.Queue()
        self.process = context.Process(target=probe_until_stopped, args=(url, per_s, self.ready, self.stop, self.results), daemon=True)
        self.latencies_ms: list[float] = []
        self.failures = 0

    def __enter__(self) -> HealthProbes:
        self.process.start()
        if not self.ready.wait(timeout=60):  # the block begins once the probes have
            raise RuntimeError("the health probes did not start within 60 s")
        return self

    def __exit__(self, kind: type[BaseException] | None, error: BaseException | None, trace: TracebackType | None) -> None:
        self.stop.set()
        self.latencies_ms, self.failures = self.results.get(timeout=60)
        self.process.join(timeout=30)

    def percentile_ms(self, q: float) -> float:
        return float(np.percentile(self.latencies_ms, q)) if self.latencies_ms else float("nan")

    def p99_ms(self) -> float:
        return self.percentile_ms(99)
