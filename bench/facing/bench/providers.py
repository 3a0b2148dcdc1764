"""Execution providers side by side (``python -m facing.bench --only providers``): the default route
(CenterNet, the net, landmarks for everyone) over vtest.avi frames at 640 × 480, on each provider,
in the same process and the same ONNX Runtime, interleaved frame by frame so that the machine's
load falls on all alike; milliseconds per stage and per landmark call, and the answers against
the CPU provider's: the same people found (IoU ≥ 0.5), the same class, how far θ moves.

A provider that lives in another build of ONNX Runtime (OpenVINO's replaces the CPU build) is
measured in its venv (``scripts/openvino-venv``): ``python -m facing.bench.providers openvino``
there prints the rows as JSON, the CPU provider of that build measured beside it.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import onnxruntime as ort
from numpy.typing import NDArray

from facing.core.boxes import iou_matrix
from facing.model import pets
from facing.service.config.settings import load_settings
from facing.service.frames.networks import Networks
from facing.service.frames.perceiver import Perception

FRAMES = range(100, 300, 5)  # 40 vtest.avi frames, two to eight people each
SIZE = (640, 480)


def frames() -> list[NDArray[np.uint8]]:
    read = pets.read_frames(pets.default_video_path(), set(FRAMES))
    return [np.ascontiguousarray(cv2.resize(read[i], SIZE, interpolation=cv2.INTER_AREA)) for i in FRAMES]


def agreement(reference: list[Perception], other: list[Perception]) -> dict[str, Any]:
    """How far ``other``'s answers are the reference's, frame by frame."""
    found = matched = same_class = 0
    shifts: list[float] = []
    for ref, got in zip(reference, other):
        found += len(ref.persons)
        if not ref.persons or not got.persons:
            continue
        a = np.array([p.person.box for p in ref.persons], dtype=np.float64)
        b = np.array([p.person.box for p in got.persons], dtype=np.float64)
        overlap = iou_matrix(a, b)
        for i in range(len(a)):
            j = int(np.argmax(overlap[i]))
            if overlap[i, j] < 0.5:
                continue
            matched += 1
            r, g = ref.persons[i].person.orientation, got.persons[j].person.orientation
            same_class += int(r.class_ == g.class_)
            shifts.append(abs((g.continuous_deg - r.continuous_deg + 180.0) % 360.0 - 180.0))
    return {
        "same_people": round(matched / max(found, 1), 4),
        "same_class": round(same_class / max(matched, 1), 4),
        "theta_shift_mean_deg": round(float(np.mean(shifts)), 3) if shifts else None,
        "theta_shift_max_deg": round(float(np.max(shifts)), 3) if shifts else None,
    }


def in_venv(python: str, providers: list[str]) -> list[dict[str, Any]]:
    """``measure`` in another venv's ONNX Runtime build (its rows, the CPU provider of that build first)."""
    import subprocess

    done = subprocess.run([python, "-m", "facing.bench.providers", *providers], capture_output=True, text=True, timeout=1800, check=True)
    rows: list[dict[str, Any]] = json.loads(done.stdout.strip().splitlines()[-1])["rows"]
    return rows


def measure(providers: list[str], images: list[NDArray[np.uint8]] | None = None) -> list[dict[str, Any]]:
    """The default route on each provider, interleaved; the first is the reference."""
    images = images if images is not None else frames()
    loaded = {p: Networks.load(load_settings(["--server.providers", p])) for p in providers}
    for networks in loaded.values():
        networks.perceiver.perceive(images[0])  # each provider's first call builds what it caches
    answers: dict[str, list[Perception]] = {p: [] for p in providers}
    totals: dict[str, list[float]] = {p: [] for p in providers}
    for image in images:
        for p, networks in loaded.items():
            started = time.perf_counter()
            answers[p].append(networks.perceiver.perceive(image))
            totals[p].append((time.perf_counter() - started) * 1000)
    rows = []
    for p, networks in loaded.items():
        timings = [a.timings_ms for a in answers[p]]
        persons = sum(len(a.persons) for a in answers[p])
        landmark_ms = sum(t.get("landmarks", 0.0) for t in timings)
        rows.append(
            {
                "provider": p,
                "onnxruntime": ort.__version__,
                "networks": ", ".join(
                    f"{n} {where}" for n, where in networks.runs_on().items() if not n.startswith("detector.") or n == "detector.centernet"
                ),
                "frames": len(images),
                "persons": persons,
                "detect_ms": round(float(np.median([t["detect"] for t in timings])), 1),
                "classify_ms": round(float(np.median([t["classify"] for t in timings])), 2),
                "landmarks_ms_per_person": round(landmark_ms / max(persons, 1), 2),
                "total_ms_p50": round(float(np.median(totals[p])), 1),
                **agreement(answers[providers[0]], answers[p]),
            }
        )
    return rows


def per_call_ms(run: Any, calls: int = 30) -> float:
    run()
    started = time.perf_counter()
    for _ in range(calls):
        run()
    return (time.perf_counter() - started) / calls * 1000


def with_free_batch(path: Path) -> bytes:
    """An ONNX model whose batch dimension (fixed at 1 by its conversion) is left free, in memory.
    The inner shapes recorded with batch 1 are dropped: ONNX Runtime infers them again."""
    import onnx

    model = onnx.load(str(path))
    for value in [*model.graph.input, *model.graph.output]:
        value.type.tensor_type.shape.dim[0].dim_param = "batch"
    del model.graph.value_info[:]
    return bytes(model.SerializeToString())


REST_ROUNDS = 60
STREAM_FPS, STREAM_SECONDS = 15.0, 12.0  # issue 27's target: ≥ 10 answers a second, p95 age ≤ 150 ms


def rest_side_by_side(openvino_python: str) -> list[dict[str, Any]]:
    """``POST /v1/frames`` of the eye-level dev set's three-person images letterboxed to 640 × 480,
    on a server of this venv (the CPU build) and one of the OpenVINO venv on its provider,
    interleaved request by request, then a 15 fps stream on each."""
    import os

    from facing.bench import robot
    from facing.bench.serving import servers_running, side_by_side

    jpegs = robot.robot_route_jpegs()
    launches = {
        "cpu (onnxruntime " + ort.__version__ + ")": {},
        "openvino (onnxruntime-openvino)": {"python": openvino_python, "env": {**os.environ, "FACING_SERVER__PROVIDERS": "openvino"}},
    }
    with servers_running(launches) as urls:
        what = f"640×480, {len(jpegs)} three-person images"
        return side_by_side(urls, jpegs, what, REST_ROUNDS, (STREAM_FPS, STREAM_SECONDS))


def bench_providers(openvino_python: str | None) -> dict[str, Any]:
    """The CPU provider's rows, and with ``openvino_python`` the OpenVINO build's beside them, in process and on real servers."""
    rows = measure(["cpu"])
    rest: list[dict[str, Any]] = []
    if openvino_python:
        rows += in_venv(openvino_python, ["openvino"])
        rest = rest_side_by_side(openvino_python)
    return {"providers": rows, "providers_rest": rest}


def main(argv: list[str] | None = None) -> None:
    """``python -m facing.bench.providers PROVIDER…``: the rows as JSON, the CPU provider first."""
    asked = list(argv if argv is not None else sys.argv[1:])
    started = time.perf_counter()
    rows = measure(["cpu", *[p for p in asked if p != "cpu"]])
    print(json.dumps({"rows": rows, "seconds": round(time.perf_counter() - started, 1)}))


if __name__ == "__main__":
    main()
