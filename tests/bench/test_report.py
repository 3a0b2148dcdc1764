"""The benchmarks' one renderer, and report sentences computed from the records they describe."""

from __future__ import annotations

from facing.bench.__main__ import stream_note
from facing.bench.home import FOUND, comparison_note, failure_note
from facing.bench.report import and_list, made_by, pairs, table


def test_a_table_has_a_column_per_key_in_first_seen_order_and_escapes_cells() -> None:
    text = table([{"a": 1, "b": "x|y"}, {"c": None, "a": 2}])
    assert text.splitlines() == ["| a | b | c |", "| --- | --- | --- |", "| 1 | x\\|y |  |", "| 2 |  |  |"]
    assert table(pairs({"m": 3}, "measure", "value")).splitlines()[-1] == "| m | 3 |"


def test_made_by_says_the_command_only_for_a_table_measured_on_its_own() -> None:
    report = {"robot_command": "python -m facing.bench --only robot", "robot_date": "2026-12-22"}
    assert made_by(report, "robot") == "Made by `python -m facing.bench --only robot` on 2026-12-22. "
    assert made_by(report, "robot", paragraph=True).endswith(".\n\n")
    assert made_by(report, "stream") == ""
    assert [and_list([]), and_list(["a"]), and_list(["a", "b", "c"])] == ["", "a", "a, b and c"]


def test_the_stream_note_names_the_runs_that_used_strips_and_only_those() -> None:
    rows = [{"resolution": "640×480", "fps": 7.0, "strips_share": 0.0}, {"resolution": "1280×720", "fps": 15.0, "strips_share": 0.6}]
    assert "at 1280×720 at 15 fps (60% of answers)" in stream_note(rows) and "640×480" not in stream_note(rows)
    assert stream_note(rows[:1]).startswith("No stream in this run needed strips")


def test_the_home_reports_sentences_follow_its_records() -> None:
    planned = "planned within one class, of those found (after the second look, where taken)"
    comparison = [{"robot": "hog", FOUND: 40, planned: 0.5}, {"robot": "movenet", FOUND: 90, planned: 0.8}]
    assert comparison_note(comparison) == (
        "Persons found, most first: `movenet` 90 and `hog` 40. Planned within one class of those found, best first:"
        " `movenet` 0.800 and `hog` 0.500."
    )
    back = {"frontal_exists": True, "face_after": False, "class_error": 4, "theta_before": 180.0, "result": "wrong class"}
    front = {"frontal_exists": True, "face_after": True, "class_error": 0, "theta_before": 0.0, "result": "face seen"}
    summary = {
        "trials where a reachable frontal candidate exists": 2,
        "goals planned": 2,
        "goals reachable": 2,
        "paths collision-free": 2,
        "goals inside obstacles": 0,
    }
    note = failure_note([back, front], summary)
    assert "1 of the 2 trials with a reachable frontal candidate end without the face: 1 wrong class" in note
    assert "of all 1 people found so, 1 were read front for back" in note
    assert "every one of the 2 goals the planner gave was reachable" in note
    assert "of the 2 goals the planner gave, 1 were reachable" in failure_note([back, front], {**summary, "goals reachable": 1})
