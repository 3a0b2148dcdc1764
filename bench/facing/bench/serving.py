"""A real server for the benchmarks, and what a client measures against it: REST latency, a stream's answers."""

from __future__ import annotations

import json
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import httpx
import numpy as np

REPO = Path(__file__).resolve().parents[3]


def percentile(values: list[float], q: float) -> float:
    return float(np.percentile(np.asarray(values), q)) if values else float("nan")


def start_server(
    extra_args: list[str] | None = None,
    tree: Path = REPO,
    env: dict[str, str] | None = None,
    port_flag: str = "--server.port",
    python: str = sys.executable,
) -> tuple[subprocess.Popen[bytes], str]:
    """``python -m facing.service`` on a free loopback port, once it answers /readyz: this tree's by
    default, or another ``tree``'s (its ``env`` naming its sources, its own ``port_flag``), run by
    this venv's Python or another's."""
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    log_flag = "--server.log-level" if port_flag == "--server.port" else "--log-level"  # flat before settings were nested
    process = subprocess.Popen(
        [python, "-m", "facing.service", port_flag, str(port), log_flag, "warning", *(extra_args or [])], cwd=tree, env=env
    )
    url = f"http://127.0.0.1:{port}"
    for _ in range(1200):
        try:
            if httpx.get(f"{url}/readyz", timeout=1).status_code == 200:
                return process, url
        except httpx.TransportError:
            pass
        time.sleep(0.1)
    process.kill()
    raise RuntimeError(f"the server of {tree} did not become ready")


def bench_stream(url: str, jpegs: list[bytes], fps: float, seconds: float, size: tuple[int, int]) -> dict[str, Any]:
    from websockets.sync.client import connect

    answers: list[dict[str, Any]] = []
    failures: list[str] = []
    with connect(url.replace("http", "ws") + "/v1/stream", max_size=None) as ws:

        def read() -> None:
            try:
                while True:
                    message = json.loads(ws.recv(timeout=5))
                    if message.get("type") == "result":
                        answers.append(message)
                    elif message.get("error", {}).get("code") != "rate_limited":  # refusals above max_stream_fps are counted apart
                        failures.append(str(message.get("error")))
            except TimeoutError:  # the stream ends by falling silent
                return
            except Exception as exc:  # noqa: BLE001 - a stream that dies is counted, not raised
                failures.append(f"stream ended: {exc!r}")

        reader = threading.Thread(target=read)
        reader.start()
        count = int(fps * seconds)
        started = time.perf_counter()
        for i in range(count):
            time.sleep(max(0.0, started + i / fps - time.perf_counter()))
            ws.send(json.dumps({"type": "frame", "frame_id": i, "timestamp": i / fps}))
            ws.send(jpegs[i % len(jpegs)])
        reader.join()
    ages = [a["age_ms"] for a in answers]
    last = answers[-1] if answers else {}
    return {
        "resolution": f"{size[0]}×{size[1]}",
        "fps": fps,
        "frames_sent": count,
        "answered": len(answers),
        "dropped": last.get("dropped"),
        "rate_limited": last.get("rate_limited"),
        "errors": len(failures),
        "detected_share": round(float(np.mean([a["detected"] for a in answers])), 3) if answers else None,
        "strips_share": round(float(np.mean([a["detection"].startswith("strip") for a in answers])), 3) if answers else None,
        "age_p50_ms": round(percentile(ages, 50), 1),
        "age_p95_ms": round(percentile(ages, 95), 1),
    }


def stream_lockstep(url: str, jpegs: list[bytes], config: dict[str, Any] | None = None) -> dict[str, Any]:
    """Every frame through a stream, each sent once the one before is answered: the stream's own
    pace, as a bag is read at its. Frames per second, and the persons answered."""
    from websockets.sync.client import connect

    persons = 0
    with connect(url.replace("http", "ws") + "/v1/stream", max_size=None) as ws:
        if config:
            ws.send(json.dumps({"type": "config", **config}))
            json.loads(ws.recv(timeout=30))
        started = time.perf_counter()
        for i, jpeg in enumerate(jpegs):
            ws.send(json.dumps({"type": "frame", "frame_id": i, "timestamp": i / 10}))
            ws.send(jpeg)
            answer = json.loads(ws.recv(timeout=60))
            if answer.get("type") != "result":
                raise RuntimeError(f"the stream refused frame {i}: {answer}")
            persons += len(answer["persons"])
        seconds = time.perf_counter() - started
    return {"frames": len(jpegs), "persons": persons, "fps": round(len(jpegs) / seconds, 2)}
