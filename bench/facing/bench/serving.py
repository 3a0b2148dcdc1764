"""A real server for the benchmarks, and what a client measures against it: REST latency, a stream's answers."""

from __future__ import annotations

import json
import statistics
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import httpx
import numpy as np

from facing.bench.inputs import stream_jpegs
from facing.core.classifier import OrientationClassifier
from facing.service.config.settings import load_settings
from facing.service.frames.networks import detector_for
from facing.service.frames.perceiver import Perceiver
from facing.service.perception.imaging import decode_image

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


@contextmanager
def servers_running(launches: dict[str, dict[str, Any]]) -> Iterator[dict[str, str]]:
    """Servers started by ``start_server(**launch)``, by name, their URLs for the block; each one
    started is stopped after it, even where a later one fails to start."""
    started: dict[str, tuple[subprocess.Popen[bytes], str]] = {}
    try:
        for name, launch in launches.items():
            started[name] = start_server(**launch)
        yield {name: url for name, (_, url) in started.items()}
    finally:
        for process, _ in started.values():
            process.terminate()
            process.wait(timeout=30)


@contextmanager
def default_server() -> Iterator[tuple[str, int]]:
    """One server with the default settings for the block: its URL and its process id."""
    process, url = start_server()
    try:
        yield url, process.pid
    finally:
        process.terminate()
        process.wait(timeout=30)


@dataclass
class StreamRun:
    """What a client saw of one stream: the frames it sent, each result and error it got, and
    its own clock (``time.perf_counter``) when it sent each frame and got each result."""

    frames_sent: int
    answers: list[dict[str, Any]]
    failures: list[str]
    sent_s: dict[int, float]  # frame id → right before its header and JPEG were sent
    received_s: list[float]  # one per answer, when its result was read

    def latencies_ms(self) -> list[float]:
        """Each answered frame's milliseconds from the client's send to the client's receipt of its result."""
        return [(received - self.sent_s[a["frame_id"]]) * 1000 for a, received in zip(self.answers, self.received_s)]


def stream_run(url: str, jpegs: list[bytes], fps: float, seconds: float, config: dict[str, Any] | None = None) -> StreamRun:
    """``fps × seconds`` frames sent at ``fps`` on one stream (configured by ``config`` first, where
    given), read until it falls silent."""
    from websockets.sync.client import connect

    answers: list[dict[str, Any]] = []
    received_s: list[float] = []
    failures: list[str] = []
    sent_s: dict[int, float] = {}
    with connect(url.replace("http", "ws") + "/v1/stream", max_size=None) as ws:
        if config:
            ws.send(json.dumps({"type": "config", **config}))
            acknowledged = json.loads(ws.recv(timeout=30))
            if acknowledged.get("type") == "error":
                raise RuntimeError(f"the stream refused its config: {acknowledged}")

        def read() -> None:
            try:
                while True:
                    text = ws.recv(timeout=5)
                    received = time.perf_counter()
                    message = json.loads(text)
                    if message.get("type") == "result":
                        answers.append(message)
                        received_s.append(received)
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
            sent_s[i] = time.perf_counter()
            ws.send(json.dumps({"type": "frame", "frame_id": i, "timestamp": i / fps}))
            ws.send(jpegs[i % len(jpegs)])
        reader.join()
    return StreamRun(count, answers, failures, sent_s, received_s)


def bench_stream(url: str, jpegs: list[bytes], fps: float, seconds: float, size: tuple[int, int]) -> dict[str, Any]:
    run = stream_run(url, jpegs, fps, seconds)
    answers = run.answers
    ages = [a["age_ms"] for a in answers]
    last = answers[-1] if answers else {}
    return {
        "resolution": f"{size[0]}×{size[1]}",
        "fps": fps,
        "frames_sent": run.frames_sent,
        "answered": len(answers),
        "dropped": last.get("dropped"),
        "rate_limited": last.get("rate_limited"),
        "errors": len(run.failures),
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


def post_frame(client: httpx.Client, jpeg: bytes) -> tuple[float, int]:
    """One ``POST /v1/frames``: its milliseconds and the persons answered."""
    started = time.perf_counter()
    response = client.post("/v1/frames", content=jpeg, headers={"Content-Type": "image/jpeg"})
    return (time.perf_counter() - started) * 1000, len(response.raise_for_status().json()["persons"])


def rest_interleaved(urls: dict[str, str], jpegs: list[bytes], rounds: int) -> dict[str, tuple[list[float], list[int]]]:
    """``rounds`` requests to each server, one client, interleaved request by request (A B B A), so
    the machine's load falls on all alike: per server its milliseconds and persons answered."""
    clients = {name: httpx.Client(base_url=url, timeout=60) for name, url in urls.items()}
    names = list(urls)
    measured: dict[str, tuple[list[float], list[int]]] = {name: ([], []) for name in names}
    for client in clients.values():
        post_frame(client, jpegs[0])  # warm up
    for i in range(rounds):
        for name in names if i % 2 == 0 else names[::-1]:
            ms, persons = post_frame(clients[name], jpegs[i % len(jpegs)])
            measured[name][0].append(ms)
            measured[name][1].append(persons)
    for client in clients.values():
        client.close()
    return measured


def rest_under_load(url: str, jpegs: list[bytes], clients: int, seconds: float) -> tuple[int, list[float]]:
    """``clients`` clients posting frames back to back for ``seconds``: requests answered, their milliseconds."""
    times: list[float] = []
    deadline = time.perf_counter() + seconds

    def client_loop(first: int) -> None:
        with httpx.Client(base_url=url, timeout=60) as client:
            i = first
            while time.perf_counter() < deadline:
                times.append(post_frame(client, jpegs[i % len(jpegs)])[0])  # list.append is atomic
                i += clients

    loops = [threading.Thread(target=client_loop, args=(c,)) for c in range(clients)]
    for loop in loops:
        loop.start()
    for loop in loops:
        loop.join()
    return len(times), times


def side_by_side(
    servers: dict[str, str], jpegs: list[bytes], what: str, rounds: int, stream: tuple[float, float], load: tuple[int, float] | None = None
) -> list[dict[str, Any]]:
    """Servers (name → url) measured alike: one client's requests interleaved, then, where ``load``
    (clients, seconds) is given, that many clients on each server in turn, twice (A B B A), and
    last a stream at ``stream`` (fps, seconds) on each in turn; one row per server and measure,
    speed-ups against the first server."""
    names = list(servers)
    measured = rest_interleaved(servers, jpegs, rounds)
    base = percentile(measured[names[0]][0], 50)
    rows: list[dict[str, Any]] = [
        {
            "server": name,
            "what": f"POST /v1/frames, one client, {what}",
            "persons_per_frame": round(float(np.mean(found)), 2),
            "p50_ms": round(percentile(times, 50), 1),
            "p95_ms": round(percentile(times, 95), 1),
            "speed_up_p50": round(base / percentile(times, 50), 2),
        }
        for name, (times, found) in measured.items()
    ]
    if load is not None:
        clients, seconds = load
        loaded: dict[str, tuple[int, list[float]]] = {name: (0, []) for name in names}
        for name in names + names[::-1]:
            answered, times = rest_under_load(servers[name], jpegs, clients, seconds / 2)
            loaded[name] = (loaded[name][0] + answered, loaded[name][1] + times)
        base_rps = loaded[names[0]][0] / seconds
        rows += [
            {
                "server": name,
                "what": f"POST /v1/frames, {clients} clients at once for {seconds:g} s, {what}",
                "p50_ms": round(percentile(times, 50), 1),
                "p95_ms": round(percentile(times, 95), 1),
                "answered_per_s": round(answered / seconds, 1),
                "speed_up_answered_per_s": round(answered / seconds / base_rps, 2),
            }
            for name, (answered, times) in loaded.items()
        ]
    fps, seconds = stream
    for name, url in servers.items():
        answers = bench_stream(url, jpegs, fps, seconds, (640, 480))
        rows.append(
            {
                "server": name,
                "what": f"stream at {fps:g} fps, {what}, for {seconds:g} s",
                "answered_per_s": round(answers["answered"] / seconds, 1),
                "age_p50_ms": answers["age_p50_ms"],
                "age_p95_ms": answers["age_p95_ms"],
            }
        )
    return rows


def bench_rest(url: str, jpegs: list[bytes], requests: int) -> list[dict[str, Any]]:
    """The bare pipeline and one REST client, interleaved call by call (so drifts in the shared
    machine's load fall on both alike), then REST at concurrency 4 and 16."""
    settings = load_settings([])
    classifier = OrientationClassifier.load(settings.server.model_path, settings.server.onnx())
    perceiver = Perceiver.configured(settings.landmarks, settings.planner.robot_radius_m, classifier, detector_for(settings))
    bare: list[float] = []
    served: list[float] = []
    rows: list[dict[str, Any]] = []
    with httpx.Client(base_url=url, timeout=60) as client:

        def post(i: int) -> float:
            started = time.perf_counter()
            response = client.post("/v1/frames", content=jpegs[i % len(jpegs)], headers={"Content-Type": "image/jpeg"})
            response.raise_for_status()
            return (time.perf_counter() - started) * 1000

        for i in range(requests):
            started = time.perf_counter()
            perceiver.perceive(decode_image(jpegs[i % len(jpegs)], settings.limits.max_pixels))
            bare.append((time.perf_counter() - started) * 1000)
            served.append(post(i))
        for what, times in (("bare pipeline (decode + detect + classify, in process)", bare), ("POST /v1/frames over loopback", served)):
            rows.append(
                {
                    "what": what,
                    "concurrency": 1,
                    "p50_ms": round(percentile(times, 50), 1),
                    "p99_ms": round(percentile(times, 99), 1),
                    "rps": round(1000 / statistics.mean(times), 2),
                }
            )
        for concurrency in (4, 16):
            latencies: list[float] = []
            started = time.perf_counter()
            with ThreadPoolExecutor(concurrency) as pool:
                latencies = list(pool.map(post, range(requests)))
            wall = time.perf_counter() - started
            rows.append(
                {
                    "what": "POST /v1/frames over loopback",
                    "concurrency": concurrency,
                    "p50_ms": round(percentile(latencies, 50), 1),
                    "p99_ms": round(percentile(latencies, 99), 1),
                    "rps": round(requests / wall, 2),
                }
            )
    rows[1]["overhead_vs_bare_p50"] = round(float(rows[1]["p50_ms"]) / float(rows[0]["p50_ms"]) - 1, 3)
    return rows


def rest_report(jpegs: list[bytes], requests: int) -> dict[str, Any]:
    """``bench_rest`` on a server of its own, and the settings it ran (which the table's heading states)."""
    settings = load_settings([])
    with default_server() as (url, _):
        rows = bench_rest(url, jpegs, requests)
    route = f"the default settings ({settings.detectors.default}, landmarks for up to {settings.landmarks.people} people)"
    return {"rest": rows, "rest_route": route}


STREAM_SIZES = [(640, 480), (768, 576), (1280, 720)]  # a robot's usual camera, vtest.avi's native size, HD


def bench_streams(url: str, frames: dict[int, np.ndarray], seconds: float) -> list[dict[str, Any]]:
    """The stream at each size and frame rate, one after another on one server."""
    rows = []
    for size in STREAM_SIZES:
        jpegs = stream_jpegs(frames, size)
        for fps in (7.0, 15.0, 30.0):
            rows.append(bench_stream(url, jpegs, fps, seconds, size))
            print(json.dumps(rows[-1]))
    return rows


def stream_report(frames: dict[int, np.ndarray], seconds: float) -> dict[str, Any]:
    """``bench_streams`` on a server of its own."""
    with default_server() as (url, _):
        return {"stream": bench_streams(url, frames, seconds)}
