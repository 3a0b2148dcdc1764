"""``python -m facing.bench.figures``: the README's table of main figures, made from the benchmarks'
records (``docs/benchmarks.json``) and written between its ``<!-- figures -->`` markers.

Each figure names the record it comes from; its row says when, on what machine and by which
command the record was measured, so the README never states a number that no record holds.
``--check`` exits 1 where the README's table is not the one the records make (the tests run it).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from facing.bench.render import table

REPO = Path(__file__).resolve().parents[3]
RECORDS = REPO / "docs" / "benchmarks.json"
README = REPO / "README.md"
START, END = "<!-- figures -->", "<!-- /figures -->"


def pct(value: float) -> str:
    return f"{100 * value:.1f} %"


def row_of(rows: list[dict[str, Any]], key: str, value: str) -> dict[str, Any]:
    return next(r for r in rows if r[key] == value)


@dataclass(frozen=True)
class Figure:
    what: str
    record: str  # the benchmark whose record holds it: its <record>_date and <record>_command say when and how
    value: Callable[[Mapping[str, Any]], str]


def eyelevel_top1(route: str) -> Callable[[Mapping[str, Any]], str]:
    def value(report: Mapping[str, Any]) -> str:
        found = row_of(report["eyelevel"], "route", route)
        return f"{pct(found['top-1 (all)'])} ({pct(found['within one class (all)'])} within one class)"

    return value


def found_at_eye_level(report: Mapping[str, Any]) -> str:
    default = row_of(report["robot"]["detection"], "settings", "default")
    return f"{default['dev_found']} people found, {pct(default['top1_of_found'])} of them read right"


def pets_val(report: Mapping[str, Any]) -> str:
    default = row_of(report["robot"]["pets_val"], "settings", "default")
    return f"{pct(default['top1_of_found_camera_given'])} with the camera model, {pct(default['top1_of_found_eye_level'])} without"


def pets_detection(report: Mapping[str, Any]) -> str:
    default = row_of(report["robot"]["detection"], "settings", "default")
    return f"precision {default['pets_precision']:.2f}, recall {default['pets_recall']:.2f}"


def latency(what: str) -> Callable[[Mapping[str, Any]], str]:
    def value(report: Mapping[str, Any]) -> str:
        found = next(r for r in report["robot"]["latency"] if r["server"] == "default" and r["what"].startswith(what))
        if "p50_ms" in found:
            return f"p50 {found['p50_ms']:g} ms, p95 {found['p95_ms']:g} ms"
        return f"{found['answered']} frames answered, age p95 {found['age_p95_ms']:g} ms"

    return value


def tracking(report: Mapping[str, Any]) -> str:
    identity = report["tracking"]["identity"]
    return f"MOTA {identity['MOTA']:.3f}, IDF1 {identity['IDF1']:.3f}, {identity['ID switches']} ID switches"


def paced_stream(report: Mapping[str, Any]) -> str:
    row = next(r for r in report["pace"] if r["server"] == "default" and r["what"].startswith("stream at 15 fps"))
    return f"{row['answered']} of {row['sent']} frames answered, age p95 {row['age_p95_ms']:g} ms"


FIGURES = (
    Figure("eye-level dev set (330 real people), the default route, labelled boxes: top-1", "eyelevel", eyelevel_top1("served")),
    Figure("the same, the paper's 32 × 32 net alone (`--preset paper`)", "eyelevel", eyelevel_top1("net")),
    Figure("eye-level dev set, no boxes given: found, and read right", "robot", found_at_eye_level),
    Figure("PETS09-S2L1 val persons (camera 7 m up), no boxes given: top-1 of those found", "robot", pets_val),
    Figure("person detection on PETS09-S2L1 (IoU ≥ 0.5)", "robot", pets_detection),
    Figure("`POST /v1/frames`, three people at 640 × 480", "robot", latency("POST /v1/frames")),
    Figure("a 7 fps stream of them", "robot", latency("stream at 7 fps")),
    Figure("a 15 fps stream of vtest.avi at 768 × 576 (six people a frame)", "pace", paced_stream),
    Figure("tracks over all 795 PETS09-S2L1 frames", "tracking", tracking),
)


def measured(report: Mapping[str, Any], record: str) -> str:
    """When and on what the record was measured (a record measured alone keeps the report's machine)."""
    date = report.get(f"{record}_date", report["date"])
    machine = report.get(f"{record}_machine", report["machine"])
    return f"{date}, {machine['cpus']} CPUs {machine['processor']}, Python {machine['python']}"


def figures_table(report: Mapping[str, Any]) -> str:
    rows = [
        {
            "figure": f.what,
            "measured": f.value(report),
            "when, where": measured(report, f.record),
            "by": f"`{report.get(f'{f.record}_command', report['command'])}`",
        }
        for f in FIGURES
    ]
    return table(rows)


def with_figures(readme: str, report: Mapping[str, Any]) -> str:
    """The README with its figures' block made anew from ``report``."""
    start, end = readme.index(START) + len(START), readme.index(END)
    return readme[:start] + "\n" + figures_table(report) + "\n" + readme[end:]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m facing.bench.figures", description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="change nothing; exit 1 where the README's table is not current")
    args = parser.parse_args(argv)
    readme = README.read_text()
    made = with_figures(readme, json.loads(RECORDS.read_text()))
    if args.check:
        if made != readme:
            print("README.md's figures are not the records': run python -m facing.bench.figures", file=sys.stderr)
            return 1
        return 0
    README.write_text(made)
    return 0


if __name__ == "__main__":
    sys.exit(main())
