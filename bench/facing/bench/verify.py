"""Do the recorded accuracy numbers still hold? Rerun what ``python -m facing.bench`` measured without a
server (detection, orientation, tracking) and compare it with ``docs/benchmarks.json``.

    python -m facing.bench.verify                      # about 15 minutes on 2 cores; exit 1 on a difference

Timings are left out: they are this machine's load, not the code's. The MediaPipe peer is left out
unless ``--mediapipe-python`` names its venv, as for ``python -m facing.bench``. The eye-level table
(``python -m facing.bench --only eyelevel``) is not rerun here, so it is not compared: only the parts
measured are.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from facing.bench import tracking
from facing.bench.detection import bench_detection
from facing.bench.orientation import REPO, bench_orientation
from facing.core.classifier import OrientationClassifier
from facing.model import pets
from facing.service.config.settings import load_settings
from facing.service.frames.networks import detector_for
from facing.service.frames.perceiver import Perceiver

TIMING_WORDS = ("ms", "fps", "faster", "seconds")


def flat(value: Any, prefix: str = "") -> Iterator[tuple[str, Any]]:
    """Every leaf of a report by a readable path; rows of a table are named by their first field."""
    if isinstance(value, dict):
        for key, inner in value.items():
            yield from flat(inner, f"{prefix}.{key}" if prefix else str(key))
    elif isinstance(value, list):
        for index, inner in enumerate(value):
            name = next(iter(inner.values())) if isinstance(inner, dict) and inner else index
            yield from flat(inner, f"{prefix}[{name}]")
    else:
        yield prefix, value


def is_timing(path: str) -> bool:
    last = path.rsplit(".", 1)[-1].lower()
    return any(word in last for word in TIMING_WORDS)


def differences(recorded: dict[str, Any], measured: dict[str, Any]) -> list[tuple[str, Any, Any]]:
    """(path, recorded, measured) for every accuracy number that is not the same; only the parts
    measured are compared."""
    found = []
    for part, value in measured.items():
        old, new = dict(flat(recorded.get(part), part)), dict(flat(value, part))
        for path in sorted(set(old) | set(new)):
            if not is_timing(path) and old.get(path) != new.get(path):
                found.append((path, old.get(path), new.get(path)))
    return found


def measure(every: int, mediapipe_python: str | None) -> dict[str, Any]:
    data_dir = pets.default_data_dir()
    gt = pets.load_ground_truth(data_dir / "gt.txt")
    last = int(gt.frame.max())
    frames = pets.read_frames(pets.default_video_path(), set(range(1, last + 1, every)))
    settings = load_settings([])
    report: dict[str, Any] = {"detection": bench_detection(frames, gt, data_dir)}
    rows = bench_orientation(settings.server.model_path, mediapipe_python)
    report["orientation"] = rows
    perceiver = Perceiver.configured(
        settings.landmarks,
        settings.planner.robot_radius_m,
        OrientationClassifier.load(settings.server.model_path, settings.server.onnx()),
        detector_for(settings),
    )
    tracked = tracking.replay(pets.read_frames(pets.default_video_path(), set(range(1, last + 1))), perceiver)
    report["tracking"] = {
        "identity": tracking.identity_metrics(tracked, gt),
        "orientation": tracking.orientation_of_tracked(tracked, pets.split_labels(pets.load_labels(), "val")),
    }
    return report


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        prog="python -m facing.bench.verify", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--recorded", type=Path, default=REPO / "docs" / "benchmarks.json")
    parser.add_argument("--mediapipe-python", help="a Python with mediapipe==0.10.14: compares the keypoint peer too")
    args = parser.parse_args(argv)
    recorded = json.loads(args.recorded.read_text())
    measured = measure(int(recorded["every"]), args.mediapipe_python)
    if args.mediapipe_python is None:  # the peer was not rerun: compare the rows that were
        methods = {row["method"] for row in measured["orientation"]}
        recorded["orientation"] = [row for row in recorded["orientation"] if row["method"] in methods]
    found = differences(recorded, measured)
    compared = sum(1 for part in measured for path, _ in flat(measured[part], part) if not is_timing(path))
    for path, old, new in found:
        print(f"{path}: recorded {old!r}, measured {new!r}")
    print(f"{compared} accuracy numbers compared with {args.recorded}: {len(found)} differ")
    sys.exit(1 if found else 0)


if __name__ == "__main__":
    main()
