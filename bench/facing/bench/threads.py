"""Threads per network call, side by side (``python -m facing.bench --only threads``).

Until issue 27 every ONNX Runtime call ran on one thread, whatever the machine has, so that the
four frames a server may analyse at once took a core each; a robot's camera, though, sends one
frame at a time, and one thread leaves the other cores idle while it waits. The variants, declared
here before they were measured:

- ``threads-1``: the settings before: one intra-op thread per call, four frames at once;
- ``threads-per-core``: ``server.onnx_threads`` 0, a thread per core for every call;
- ``threads-per-core-one-frame``: the same with one frame analysed at a time
  (``limits.max_concurrent_frames`` 1), so that a frame's calls have the cores to themselves.

Each is measured on a real server, side by side and interleaved (``serving.side_by_side``): one
client's ``POST /v1/frames`` of the dev set's three-person images at 640 × 480 (issue 27's
target), four clients at once for throughput, and a 15 fps stream; and in process over the robot
bench's accuracy rows (the dev set, PETS detection, the PETS val persons), which threads may move
only by the order of a sum. The default becomes the variant with the lowest one-client p50 whose
answers hold (every gated figure within ``GATE_POINTS`` of ``threads-1``'s) and whose four-client
throughput is at least ``THROUGHPUT_KEPT`` of ``threads-1``'s.

The first run (2026-12-22) chose ``threads-1``: a thread per core was slower, one client 0.80×
(0.69× one frame at a time), four clients 0.67× (0.47×), and in process the dev set's route took
118 ms an image against 62. Each network's session has its own pool, whose workers spin for a
while after a call; the route calls three networks in turn, so the pools' workers outnumbered the
two cores. ONNX Runtime's ``session.force_spinning_stop`` stops them when a call returns, and with
it two threads took 47 ms a route against 77 on one (median of 33 three-person images, one
process each, twice). Measured again with it set for every session
(``facing.core.onnx_sessions.session_options``), a thread per core was 1.15× for one client
(1.22× one frame at a time) and the stream kept up better (13.8 and 14.8 answers a second against
11.9), but four clients got 0.73× (0.79×) the answers a second: frames analysed at once each took
the cores the others' calls were using. So a fourth variant was declared before it was measured:

- ``threads-per-core-when-alone``: a thread per core for a call while it is the process's only
  network call, one thread while another runs (``server.onnx_busy_threads`` 1; each network has a
  second session for that, ``facing.core.onnx_sessions.ThreadedSession``).
"""

from __future__ import annotations

import json
from typing import Any

from facing.bench import robot
from facing.bench.precision import GATE_POINTS, GATED
from facing.bench.serving import servers_running, side_by_side

VARIANTS: dict[str, tuple[str, dict[str, Any]]] = {
    "threads-1": ("one intra-op thread per call, four frames at once", {"server": {"onnx_threads": 1, "onnx_busy_threads": 1}}),
    "threads-per-core": ("a thread per core for every call, four frames at once", {"server": {"onnx_threads": 0, "onnx_busy_threads": 0}}),
    "threads-per-core-one-frame": (
        "a thread per core for every call, one frame at a time",
        {"server": {"onnx_threads": 0, "onnx_busy_threads": 0}, "limits": {"max_concurrent_frames": 1}},
    ),
    "threads-per-core-when-alone": (
        "a thread per core for a call alone in the process, one while another runs, four frames at once",
        {"server": {"onnx_threads": 0, "onnx_busy_threads": 1}},
    ),
}
REFERENCE = "threads-1"
REST_ROUNDS = 60
LOAD = (4, 16.0)  # clients, seconds (two turns on each server)
STREAM = (15.0, 12.0)  # issue 27's target: ≥ 10 answers a second, p95 age ≤ 150 ms
THROUGHPUT_KEPT = 0.95


def flags(config: dict[str, Any]) -> list[str]:
    """A variant's settings as the server's command-line flags."""
    return [f"--{group}.{key.replace('_', '-')}={value}" for group, values in config.items() for key, value in values.items()]


def serving_rows() -> list[dict[str, Any]]:
    jpegs = robot.robot_route_jpegs()
    with servers_running({name: {"extra_args": flags(config)} for name, (_, config) in VARIANTS.items()}) as urls:
        return side_by_side(urls, jpegs, f"640×480, {len(jpegs)} three-person images", REST_ROUNDS, STREAM, LOAD)


def accuracy_rows() -> list[dict[str, Any]]:
    """The robot bench's dev-set, PETS and PETS val rows under each variant's threads, in process."""
    route, val = robot.route_inputs(), robot.pets_val_inputs()
    rows = []
    for name, setup in VARIANTS.items():
        rows.append(robot.accuracy_row(name, setup, robot.perceiver_for(setup[1]), route, val))
        print(json.dumps(rows[-1]), flush=True)
    return rows


def verdicts(serving: list[dict[str, Any]], accuracy: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per variant: its one-client speed-up, four-client throughput kept, answers holding, and
    which one the rule in this module's docstring picks."""
    one_client = {r["server"]: r for r in serving if "one client" in r["what"]}
    loaded = {r["server"]: r for r in serving if "clients at once" in r["what"]}
    reference = next(r for r in accuracy if r["settings"] == REFERENCE)
    rows = []
    for row in accuracy:
        name = row["settings"]
        shift = max(abs(float(row[key]) - float(reference[key])) * 100 for key in GATED)
        rows.append(
            {
                "variant": name,
                "speed_up_p50": one_client[name]["speed_up_p50"],
                "throughput_kept": loaded[name]["speed_up_answered_per_s"],
                "worst_gated_shift_points": round(shift, 1),
                "answers_hold": shift <= GATE_POINTS,
            }
        )
    eligible = [r for r in rows if r["answers_hold"] and r["throughput_kept"] >= THROUGHPUT_KEPT]
    chosen = max(eligible, key=lambda r: r["speed_up_p50"])["variant"] if eligible else REFERENCE
    for r in rows:
        r["chosen"] = r["variant"] == chosen
    return rows


def bench_threads() -> dict[str, Any]:
    serving = serving_rows()
    for row in serving:
        print(json.dumps(row), flush=True)
    accuracy = accuracy_rows()
    return {"threads_serving": serving, "threads_accuracy": accuracy, "threads_verdicts": verdicts(serving, accuracy)}
