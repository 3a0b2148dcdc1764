"""bench.render: the one renderer, the report sentences computed from the records they describe, and
docs/benchmarks.md rendered from docs/benchmarks.json as committed."""

from __future__ import annotations

import json
from pathlib import Path

from facing.bench import render
from facing.bench.eyelevel import SERVED_ROUTE, WITH_KEYPOINTS_ROUTE
from facing.bench.home import FOUND
from facing.bench.render import and_list, comparison_note, failure_note, made_by, pairs, stream_note, table
from facing.bench.robot import PRESET_ROW
from facing.bench.variants import MEDIAPIPE_JOINTS, MEDIAPIPE_SHOULDERS, SERVED

DOCS = Path(__file__).resolve().parents[2] / "docs"


def test_the_page_is_docs_benchmarks_md_rendered_from_its_json_byte_for_byte() -> None:
    report = json.loads((DOCS / "benchmarks.json").read_text())
    assert render.benchmarks_markdown(report) == (DOCS / "benchmarks.md").read_text()


def test_without_its_records_a_section_says_nothing() -> None:
    assert [section({}) for section in render.SECTIONS] == [""] * len(render.SECTIONS)
    assert render.targets_section({"rest": [{"what": "x"}]}) == ""  # the targets want rest, stream and detection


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


def variants_report(top1: float, loso: float, v2: float, peer_v2: float) -> dict[str, object]:
    def route(t: float, v2_: float) -> dict[str, object]:
        return {
            "top1": t,
            "within_one_class": 0.97,
            "balanced_accuracy": 0.72,
            "mae_deg": 16.0,
            "top1_sure": 0.86,
            "top1_unsure": 0.5,
            "top1_v1": t,
            "top1_v2": v2_,
            "front_back_swaps": 1,
            "recall_per_class": [0.5] * 8,
            "height_bands": {"≤ 119 px": {"persons": 30, "top1": 0.8}, "120–300 px": {"persons": 200, "top1": t}},
            "per_source": {"a": {"persons": 40, "top1": 0.6}, "b": {"persons": 5, "top1": 0.2}},
            "calibration": [{"confidence": 0.5, "top1": 0.5, "persons": 33}],
        }

    question = {"chosen": "A2", "chosen_top1": top1, "loso_top1": loso, "folds_choosing_it": 25, "folds": 26, "fold_choices": {}}
    return {
        "persons": 330,
        "sources": 26,
        "ms_per_person": {"B1": 17.0, "B2": 30.0, "B3": 26.0},
        "question_a": question,
        "question_b": question,
        "pets_val": {"persons": 681, "A1": {"top1": 0.667, "within_one_class": 0.95}},
        "routes": {
            SERVED: route(top1, v2),
            MEDIAPIPE_SHOULDERS: route(0.5, peer_v2),
            MEDIAPIPE_JOINTS: route(0.4, 0.3),
        },
    }


def test_the_variants_targets_are_judged_from_the_numbers() -> None:
    good = {r["target"]: r["met"] for r in render.variants_targets(variants_report(0.77, 0.75, 0.75, 0.6))}
    assert set(good.values()) == {"yes"}  # the source of 5 people is not judged
    bad = {r["target"]: r["met"] for r in render.variants_targets(variants_report(0.70, 0.60, 0.65, 0.6))}
    assert bad["top-1"] == bad["leave-one-source-out against the full set"] == "**no**"
    assert bad["v2 alone: ahead of MediaPipe heavy (its better rule)"] == "**no**"


def test_the_variants_section_renders_every_table_or_nothing() -> None:
    text = render.variants_section({"variants": variants_report(0.77, 0.75, 0.75, 0.6)})
    assert text.startswith("## Orientation on the whole eye-level dev set") and text.count("\n| --- |") == 7
    assert render.variants_section({}) == ""


def robot_report(recall: float, p50: float, age: float, answered: str) -> dict[str, object]:
    detection = [{"settings": PRESET_ROW, "dev_recall": recall, "pets_precision": 0.95}]
    latency = [
        {"server": "default", "what": "POST", "p50_ms": p50},
        {"server": "default", "what": "stream", "answered": answered, "age_p95_ms": age},
    ]
    return {"robot": {"detection": detection, "latency": latency, "three_person_images": 7}}


def test_the_robot_section_says_which_targets_are_met() -> None:
    good = render.robot_section(robot_report(0.92, 90.0, 140.0, "140 of 140"))
    assert "not met" not in good and good.count(": met") == 4
    bad = render.robot_section(robot_report(0.88, 110.0, 140.0, "139 of 140"))
    assert "finds ≥ 90 % of the dev set's people: not met" in bad
    assert "/v1/frames with three people ≤ 100 ms p50: not met" in bad
    assert "answers every frame with p95 age ≤ 150 ms: not met" in bad  # one frame unanswered
    assert render.robot_section({}) == ""


def test_eyelevel_targets_are_checked_for_each_judged_fused_route() -> None:
    def made(route: str, top1: float, within: float, mae: float) -> dict[str, object]:
        return {"route": route, "top-1 (all)": top1, "within one class (all)": within, "MAE continuous (°, answered)": mae}

    rows = [
        made(SERVED_ROUTE, 0.8, 0.94, 20.0),
        made("fused: something else", 0.9, 0.99, 10.0),  # not judged
        made("mediapipe-heavy-joints", 0.7, 0.9, 30.0),
        made("mediapipe-heavy-shoulders", 0.8, 0.9, 30.0),
    ]
    found = render.eyelevel_targets(rows)
    met = {(t["route"], t["target"]): t["met"] for t in found}
    assert met == {
        (SERVED_ROUTE, "top-1 (all)"): "yes",
        (SERVED_ROUTE, "within one class (all)"): "**no**",
        (SERVED_ROUTE, "MAE continuous"): "yes",
        (SERVED_ROUTE, "top-1 (all) against MediaPipe heavy's (its better rule)"): "**no**",  # equal is not above
    }
    assert found[-1]["measured"] == "0.8 against 0.8 (shoulder line)"
    assert render.eyelevel_targets(rows[:1])[-1]["met"] == "–"  # MediaPipe not run
    assert {t["route"] for t in render.eyelevel_targets([*rows, made(WITH_KEYPOINTS_ROUTE, 0.7, 0.96, 19.0)])} == {
        SERVED_ROUTE,
        WITH_KEYPOINTS_ROUTE,
    }


def test_the_bag_section_puts_the_stream_beside_the_bag_or_says_nothing() -> None:
    report = {
        "bag": [{"run": "b", "frames": 2, "persons": 3, "fps": 9.5}],
        "stream": [{"resolution": "768×576", "fps": 30.0, "answered": 100, "frames_sent": 360}],
    }
    text = render.bag_section(report)
    assert "answered 100 of 360 frames" in text and "| b | 2 | 3 | 9.5 |" in text
    assert render.bag_section({}) == ""
