"""``python -m facing.bench``: detection, tracking, REST, stream and memory numbers on vtest.avi, side by side.

    python -m facing.bench                          # every 4th frame for detection, a 10-minute memory stream: ~20 minutes
    python -m facing.bench --every 1                # detection on all 795 frames
    python -m facing.bench --memory-minutes 1 --soak-minutes 1   # a quicker run
    python -m facing.bench --list                   # every benchmark, and what it measures
    python -m facing.bench --only eyelevel          # one benchmark alone, updated in benchmarks.json
    python -m facing.bench --only orientation --only eyelevel   # both, from one run

Writes ``docs/benchmarks.md`` and ``docs/benchmarks.json`` with the machine's details. The
servers run as a real ``python -m facing.service`` on loopback, and the bare pipeline runs in this
process on the same frames in the same run, so the service's overhead is a ratio. The benchmarks
are declared in ``registry.py``, their sections written by ``render.py``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from facing.bench.inputs import machine
from facing.bench.registry import BENCHMARKS, Benchmark, Context
from facing.bench.render import benchmarks_markdown

REPO = Path(__file__).resolve().parents[3]


def listing(benchmarks: Sequence[Benchmark]) -> str:
    width = max(len(b.name) for b in benchmarks)
    return "\n".join(f"{b.name:<{width}}  {b.measures}{'' if b.full_run else ' (--only)'}" for b in benchmarks)


def parser(benchmarks: Sequence[Benchmark] | None = None) -> argparse.ArgumentParser:
    """The command line; ``--only`` takes the names of ``benchmarks`` (the registry's by default)."""
    benchmarks = BENCHMARKS if benchmarks is None else benchmarks
    made = argparse.ArgumentParser(
        prog="python -m facing.bench",
        description=__doc__,
        epilog="benchmarks, in the report's order (--only NAME):\n" + listing(benchmarks),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    made.add_argument("--every", type=int, default=4, help="use every N-th frame for detection")
    made.add_argument("--requests", type=int, default=100, help="REST requests per measurement")
    made.add_argument("--stream-seconds", type=float, default=12.0)
    made.add_argument("--mediapipe-python", help="a Python with mediapipe==0.10.14 (its own venv): adds the keypoint peer")
    made.add_argument(
        "--heavy-landmark-model", type=Path, help="BlazePose heavy as ONNX (scripts/convert_blazepose heavy PATH): adds question F"
    )
    made.add_argument(
        "--lite-landmark-model",
        type=Path,
        help="BlazePose lite as ONNX (scripts/convert_blazepose lite PATH): adds issue 39's L to --only lighter",
    )
    made.add_argument("--face-model", type=Path, help="BlazeFace as ONNX (scripts/convert_blazeface PATH): adds question G")
    made.add_argument(
        "--openvino-python", help="a Python whose ONNX Runtime is the OpenVINO build (scripts/openvino-venv): adds its provider's rows"
    )
    made.add_argument(
        "--variants-out", type=Path, help="where --only precision writes its fp16 and int8 models (default: a new temporary folder)"
    )
    made.add_argument("--memory-minutes", type=float, default=10.0, help="length of the memory stream")
    made.add_argument("--soak-minutes", type=float, default=5.0, help="length of the soak of three streams and a REST client")
    made.add_argument("--out", type=Path, default=REPO / "docs")
    made.add_argument("--render-only", action="store_true", help="rewrite benchmarks.md from benchmarks.json, measuring nothing")
    made.add_argument("--list", action="store_true", help="print each benchmark's name and what it measures")
    made.add_argument(
        "--only",
        action="append",
        choices=[b.name for b in benchmarks],
        metavar="NAME",
        help="measure this benchmark alone and update it in benchmarks.json (given more than once: those, in one run)",
    )
    return made


def full_command(args: argparse.Namespace) -> str:
    """The full run's command line as its report states it: the flags that change what it measures."""
    return (
        "python -m facing.bench"
        + (f" --every {args.every}" if args.every != 4 else "")
        + (f" --memory-minutes {args.memory_minutes:g}" if args.memory_minutes != 10 else "")
        + (f" --soak-minutes {args.soak_minutes:g}" if args.soak_minutes != 5 else "")
        + (f" --mediapipe-python {args.mediapipe_python}" if args.mediapipe_python else "")
        + (f" --heavy-landmark-model {args.heavy_landmark_model}" if args.heavy_landmark_model else "")
        + (f" --face-model {args.face_model}" if args.face_model else "")
    )


def main(argv: list[str] | None = None) -> None:
    args = parser().parse_args(argv)
    if args.list:
        print(listing(BENCHMARKS))
        return
    if args.render_only:
        (args.out / "benchmarks.md").write_text(benchmarks_markdown(json.loads((args.out / "benchmarks.json").read_text())))
        return
    report: dict[str, Any]
    if args.only:
        report = json.loads((args.out / "benchmarks.json").read_text())
        command = " ".join(["python -m facing.bench", *(sys.argv[1:] if argv is None else argv)])
        context = Context(args, report.get("every", args.every))  # alone, a table keeps the full run's frames
        by_name = {b.name: b for b in BENCHMARKS}
        for name in dict.fromkeys(args.only):
            report.update(by_name[name].measure(context))
            report[f"{name}_command"], report[f"{name}_date"] = command, time.strftime("%Y-%m-%d")
            report[f"{name}_machine"] = machine()  # a table measured alone may come from another machine than the report's
    else:
        report = {"command": full_command(args), "date": time.strftime("%Y-%m-%d"), "machine": machine()}
        context = Context(args, args.every)
        for benchmark in (b for b in BENCHMARKS if b.full_run):
            measured = benchmark.measure(context)
            print(json.dumps(measured, indent=1))
            report.update(measured)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "benchmarks.json").write_text(json.dumps(report, indent=1))
    (args.out / "benchmarks.md").write_text(benchmarks_markdown(report))
    print(benchmarks_markdown(report))


if __name__ == "__main__":
    main()
