"""``python -m facing.bench.compare_trees BEFORE [AFTER]``: the served speed of two source trees
(``git worktree add BEFORE COMMIT``), measured in one run and interleaved.

    python -m facing.bench.compare_trees /tmp/before              # AFTER is this tree
    python -m facing.bench.compare_trees /tmp/before --rounds 4 --json /tmp/ratios.json

Each tree serves with its own defaults from this venv (its source roots first on ``PYTHONPATH``),
one at a time. A round is REST (``POST /v1/frames`` with 640×480 PETS JPEGs, or with ``--images
three-person`` the eye-level dev set's three-person images letterboxed to 640×480, the robot
route's target) and a stream (7 fps, ``--fps``);
the rounds go ABBA ABBA…, so neither tree always goes second into a machine warmed or loaded by
the other. It prints each round and the ratios after / before of REST p50 and p95 (over all of a
tree's requests) and of the stream's mean answer age p50 and p95.

With ``--side-by-side`` both trees serve at once instead, and the requests go to them in turn,
request by request (``serving.side_by_side``: one client, then four at once, then the stream), so
that a load on the machine falls on both alike; it prints those rows.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import httpx
import numpy as np

from facing.bench.inputs import pets_every, stream_jpegs
from facing.bench.serving import bench_stream, percentile, post_frame, servers_running, side_by_side

REPO = Path(__file__).resolve().parents[3]
ROOTS = ("core", "service", "model", "client", "bench")  # the card's source roots (pyproject.toml)
SIZE = (640, 480)


def tree_environment(tree: Path) -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": os.pathsep.join(str(tree / root) for root in ROOTS)}


def port_flag(tree: Path) -> str:
    """The tree's flag for the port: ``--server.port`` since settings were nested, ``--port`` before."""
    shown = subprocess.run(
        [sys.executable, "-m", "facing.service", "--help"], env=tree_environment(tree), capture_output=True, text=True, timeout=120
    )
    return "--server.port" if "--server.port" in shown.stdout else "--port"


def one_round(tree: Path, flag: str, jpegs: list[bytes], requests: int, stream_seconds: float, fps: float = 7.0) -> dict[str, Any]:
    with servers_running({"tree": {"tree": tree, "env": tree_environment(tree), "port_flag": flag}}) as urls:
        with httpx.Client(base_url=urls["tree"], timeout=60) as client:
            for jpeg in jpegs[:3]:  # warm up
                post_frame(client, jpeg)
            times = [post_frame(client, jpegs[i % len(jpegs)])[0] for i in range(requests)]
        stream = bench_stream(urls["tree"], jpegs, fps, stream_seconds, SIZE)
    return {
        "rest_ms": times,
        "age_p50_ms": stream["age_p50_ms"],
        "age_p95_ms": stream["age_p95_ms"],
        "answered": stream["answered"],
        "sent": stream["frames_sent"],
    }


def frames_of(images: str) -> list[bytes]:
    """The JPEGs a round sends: PETS frames, or the dev set's three-person images (``three-person``)."""
    if images == "three-person":
        from facing.bench.robot import robot_route_jpegs

        return robot_route_jpegs()
    _, frames = pets_every(8)
    return stream_jpegs(frames, SIZE)


def compare(
    before: Path, after: Path, rounds: int, requests: int, stream_seconds: float, images: str = "pets", fps: float = 7.0
) -> dict[str, Any]:
    trees = {"before": before, "after": after}
    flags = {name: port_flag(tree) for name, tree in trees.items()}
    jpegs = frames_of(images)
    done: dict[str, list[dict[str, Any]]] = {"before": [], "after": []}
    for n in range(rounds):
        order = ["before", "after"] if n % 4 in (0, 3) else ["after", "before"]  # ABBA ABBA …
        for name in order:
            measured = one_round(trees[name], flags[name], jpegs, requests, stream_seconds, fps)
            done[name].append(measured)
            print(name, n, round(percentile(measured["rest_ms"], 50), 1), measured["age_p50_ms"], measured["age_p95_ms"], flush=True)
    summary: dict[str, Any] = {
        "trees": {k: str(v) for k, v in trees.items()},
        "images": images,
        "stream_fps": fps,
        "rounds": rounds,
        "requests_per_round": requests,
    }
    for name, tree_rounds in done.items():
        rest = [t for m in tree_rounds for t in m["rest_ms"]]
        summary[name] = {
            "rest_p50_ms": round(percentile(rest, 50), 1),
            "rest_p95_ms": round(percentile(rest, 95), 1),
            "age_p50_ms": round(float(np.mean([m["age_p50_ms"] for m in tree_rounds])), 1),
            "age_p95_ms": round(float(np.mean([m["age_p95_ms"] for m in tree_rounds])), 1),
            "stream_answered": f"{sum(m['answered'] for m in tree_rounds)} of {sum(m['sent'] for m in tree_rounds)}",
        }
    summary["ratio_after_over_before"] = {
        k: round(summary["after"][k] / summary["before"][k], 3) for k in ("rest_p50_ms", "rest_p95_ms", "age_p50_ms", "age_p95_ms")
    }
    return summary


def compare_side_by_side(before: Path, after: Path, requests: int, stream_seconds: float, images: str, fps: float) -> list[dict[str, Any]]:
    """Both trees serving at once, measured request by request in turn (``serving.side_by_side``)."""
    trees = {"before": before, "after": after}
    launches = {name: {"tree": tree, "env": tree_environment(tree), "port_flag": port_flag(tree)} for name, tree in trees.items()}
    with servers_running(launches) as urls:
        return side_by_side(urls, frames_of(images), f"{SIZE[0]}×{SIZE[1]} {images} images", requests, (fps, stream_seconds), (4, 16.0))


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m facing.bench.compare_trees", description=__doc__.splitlines()[0])
    parser.add_argument("before", type=Path, help="the tree measured against (a git worktree of the commit before)")
    parser.add_argument("after", type=Path, nargs="?", default=REPO, help="the tree measured (default: this one)")
    parser.add_argument("--rounds", type=int, default=4, help="rounds per tree, in ABBA order")
    parser.add_argument("--requests", type=int, default=60, help="REST requests per round")
    parser.add_argument("--stream-seconds", type=float, default=8.0)
    parser.add_argument("--images", choices=["pets", "three-person"], default="pets", help="what a round sends")
    parser.add_argument("--fps", type=float, default=7.0, help="the stream's frames per second")
    parser.add_argument("--side-by-side", action="store_true", help="both trees at once, requests in turn (see above)")
    parser.add_argument("--json", type=Path, help="write the summary here too")
    args = parser.parse_args(argv)
    before, after = args.before.resolve(), args.after.resolve()
    if args.side_by_side:
        measured: Any = compare_side_by_side(before, after, args.requests, args.stream_seconds, args.images, args.fps)
    else:
        measured = compare(before, after, args.rounds, args.requests, args.stream_seconds, args.images, args.fps)
    text = json.dumps(measured, indent=1)
    print(text)
    if args.json:
        args.json.write_text(text + "\n")


if __name__ == "__main__":
    main()
