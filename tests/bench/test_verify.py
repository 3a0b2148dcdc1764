"""bench.verify: which numbers count as accuracy, and that a changed one is reported."""

from __future__ import annotations

import json
from pathlib import Path

from facing.bench.verify import differences, flat, is_timing

RECORDED = json.loads((Path(__file__).resolve().parents[2] / "docs" / "benchmarks.json").read_text())


def test_rows_are_named_by_their_first_field() -> None:
    paths = dict(flat({"detection": [{"detector": "hog", "f1": 0.86, "ms_per_frame": 65.3}]}))
    assert paths == {"detection[hog].detector": "hog", "detection[hog].f1": 0.86, "detection[hog].ms_per_frame": 65.3}


def test_timings_are_left_out_and_accuracy_is_not() -> None:
    timings = ["detection[hog].ms_per_frame", "orientation[x].ms per person", "orientation[x].times faster than MediaPipe"]
    assert all(is_timing(p) for p in timings)
    assert not any(is_timing(p) for p in ["detection[hog].f1", "tracking.identity.MOTA", "orientation[x].MAE continuous (°)"])


def test_the_recorded_report_agrees_with_itself_and_a_changed_number_shows() -> None:
    measured = {part: RECORDED[part] for part in ("detection", "orientation", "tracking")}
    assert differences(RECORDED, measured) == []
    changed = json.loads(json.dumps(measured))
    changed["tracking"]["identity"]["MOTA"] += 0.001
    changed["detection"][0]["ms_per_frame"] *= 3  # a slower machine is not a regression
    assert differences(RECORDED, changed) == [
        ("tracking.identity.MOTA", RECORDED["tracking"]["identity"]["MOTA"], changed["tracking"]["identity"]["MOTA"])
    ]
