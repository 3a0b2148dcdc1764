"""Times the connection and decode attacks against a real server on loopback (defaults, but the
timeouts of the attack tests). Run: PYTHONPATH=. .venv/bin/python tests/integration/measure_attacks_connections.py"""

from __future__ import annotations

import socket
import statistics
import threading
import time

import httpx

from facing.bench.memory import rss_mib
from facing.bench.probe import healthz_ms
from tests.frames import encode, frame_rgb
from tests.integration.conftest import start_server, stop, wait_ready
from tests.integration.test_attacks_connections import ATTACKS, ENV, address, slow_body
from tests.service.perception.crafted import png_of_zeros


def probes(url: str, n: int = 20) -> str:
    """/healthz's latency over ``n`` probes, 20 ms apart."""
    times: list[float] = []
    for _ in range(n):
        times.append(healthz_ms(url)[0])
        time.sleep(0.02)
    return f"p50 {statistics.median(times):.1f} ms, max {max(times):.1f} ms"


env = dict(ENV)
env.pop("FACING_LIMITS__MAX_CONCURRENT_FRAMES")
env.pop("FACING_LIMITS__DECODE_TIMEOUT_S")
process, url = start_server([], env=env)
try:
    wait_ready(process, url)
    print("quiet /healthz:", probes(url))
    idle = [socket.create_connection(address(url)) for _ in range(63)]
    print("63 idle sockets, /healthz:", probes(url, 10))
    held = [slow_body(url) for _ in range(4)]
    time.sleep(0.2)
    print(
        "slots full of slow bodies: frame",
        httpx.post(f"{url}/v1/frames", content=encode(frame_rgb()), headers={"Content-Type": "image/jpeg"}).status_code,
        "/healthz:",
        probes(url, 10),
    )
    for s in held:
        s.close()
    for name, (data, ct, boxes, _status, _) in ATTACKS.items():
        t = time.perf_counter()
        r = httpx.post(f"{url}/v1/frames", content=data, params={"boxes": boxes} if boxes else {}, headers={"Content-Type": ct}, timeout=60)
        print(f"{name}: {r.status_code} in {(time.perf_counter() - t) * 1000:.0f} ms")
    before = rss_mib(process.pid, "VmHWM")
    results: list[int] = []

    def attack() -> None:
        results.append(
            httpx.post(f"{url}/v1/crops", files=[("images", ("c.png", png_of_zeros(4096, 4096), "image/png"))] * 48, timeout=60).status_code
        )

    threads = [threading.Thread(target=attack) for _ in range(4)]
    for th in threads:
        th.start()
    during = probes(url, 10)
    for th in threads:
        th.join()
    print(f"4 x 48 crops of 1-bit 4096x4096: {results}, VmHWM +{rss_mib(process.pid, 'VmHWM') - before:.0f} MiB, /healthz during: {during}")
finally:
    stop(process)
