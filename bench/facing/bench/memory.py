"""The server's memory over a long stream: resident set size sampled while vtest.avi plays."""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np


def rss_mib(pid: int, field: str = "VmRSS") -> float:
    """Resident memory of a process from /proc (Linux): now (VmRSS), or its high-water mark (VmHWM)."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith(f"{field}:"):
            return int(line.split()[1]) / 1024
    raise RuntimeError(f"no {field} for process {pid}")


def stream_memory(url: str, pid: int, jpegs: list[bytes], minutes: float, fps: float = 7.0, sample_s: float = 5.0) -> dict[str, Any]:
    """Stream at ``fps`` for ``minutes`` and sample the server's memory; the first minute is warm-up."""
    from websockets.sync.client import connect

    samples: list[tuple[float, float]] = []
    answered = 0
    with connect(url.replace("http", "ws") + "/v1/stream", max_size=None) as ws:

        def read() -> None:
            nonlocal answered
            try:
                while True:
                    if json.loads(ws.recv(timeout=5)).get("type") == "result":
                        answered += 1
            except Exception:  # noqa: BLE001 - the stream ends by timing out
                return

        reader = threading.Thread(target=read)
        reader.start()
        started = time.perf_counter()
        count = int(fps * minutes * 60)
        next_sample = started
        for i in range(count):
            now = time.perf_counter()
            if now >= next_sample:
                samples.append((now - started, rss_mib(pid)))
                next_sample += sample_s
            time.sleep(max(0.0, started + i / fps - time.perf_counter()))
            ws.send(jpegs[i % len(jpegs)])
        reader.join()
    samples.append((time.perf_counter() - started, rss_mib(pid)))
    return {"minutes": minutes, "fps": fps, "frames_sent": count, "answered": answered, **trend(samples)}


def trend(samples: list[tuple[float, float]]) -> dict[str, float]:
    """The resident set over time (seconds, MiB): where it settled after the first minute (or the
    first half of a shorter run), where it ended, its peak, and its slope after warm-up."""
    t, rss = np.array(samples).T
    settled = t >= min(60.0, t[-1] / 2)
    slope = float(np.polyfit(t[settled] / 60, rss[settled], 1)[0]) if settled.sum() >= 2 else float("nan")
    return {
        "rss_start_mib": round(float(rss[0]), 1),
        "rss_after_warm_up_mib": round(float(rss[settled][0]), 1),
        "rss_end_mib": round(float(rss[-1]), 1),
        "rss_max_mib": round(float(rss.max()), 1),
        "slope_after_warm_up_mib_per_min": round(slope, 2),
    }
