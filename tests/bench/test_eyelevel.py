"""bench.eyelevel: the measures on hand-made answers, and the routes on a few dev-set persons."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

from facing.bench.eyelevel import (
    SERVED_ROUTE,
    Models,
    Persons,
    breakdown,
    classes_and_angles,
    classes_of_orientations,
    classes_of_thetas,
    default_dir,
    landmark_readings,
    load_images,
    load_persons,
    net_probabilities,
    row,
    scores,
    served_notes,
    served_orientations,
    training_dir,
)
from facing.bench.mediapipe_peer import joints_theta
from facing.bench.render import eyelevel_conclusions
from facing.core.orientation import shoulder_theta
from facing.service.perception.landmark_orientation import NET_MAX_HEIGHT_PX
from facing.service.perception.pipeline import Orientation, fused_orientation


def test_unanswered_persons_count_as_wrong_and_the_error_is_over_the_answered() -> None:
    label = np.array([0, 0, 1, 4])
    theta = np.array([0.0, 10.0, 45.0, 180.0])
    sure = np.array([True, True, False, True])
    predicted = np.array([0, -1, 2, 4])  # the second person has no answer
    angles = np.array([5.0, np.nan, 90.0, 170.0])
    s = scores(predicted, angles, label, theta, sure)
    assert s.answered == 0.75
    assert s.top1 == 0.5
    assert s.within_one_class == 0.75  # class 2 for a 1 is one class away
    assert s.recall[[0, 1, 4]].tolist() == [0.5, 0.0, 1.0]
    assert np.isnan(s.recall[[2, 3, 5, 6, 7]]).all()  # no persons of those classes
    assert s.balanced_accuracy == 0.5
    assert s.mae_deg == 20.0  # (5 + 45 + 10) / 3
    assert s.top1_sure == pytest.approx(2 / 3)
    formatted = row("r", s, 1.234, "a route")
    assert formatted["recall per class 0…7 (%)"] == "50 0 – – 100 – – –"
    assert formatted["top-1 (sure labels)"] == 0.667 and formatted["ms per person"] == 1.23


def test_angles_wrap_and_classes_follow_orientation_md() -> None:
    classes, angles = classes_of_thetas([350.0, None, 22.5, 100.0])
    assert classes.tolist() == [0, -1, 1, 2]
    assert np.isnan(angles[1]) and angles[[0, 2, 3]].tolist() == [350.0, 22.5, 100.0]
    s = scores(classes, angles, np.array([0, 0, 1, 2]), np.array([10.0, 0.0, 30.0, 90.0]), np.ones(4, dtype=bool))
    assert s.mae_deg == pytest.approx(20.0 / 3 + 7.5 / 3 + 10.0 / 3)  # 350 against 10 is 20° apart
    assert s.top1 == 0.75 and s.within_one_class == 0.75

    one_hot = np.eye(8)[[2, 6]]
    classes, angles = classes_and_angles(one_hot)
    assert classes.tolist() == [2, 6] and angles == pytest.approx([90.0, 270.0])


def orientation(k: int, sources: tuple[str, ...] = ("net",)) -> Orientation:
    return Orientation(k, 45.0 * k, 45.0 * k, tuple(float(i == k) for i in range(8)), sources=sources)  # type: ignore[arg-type]


def test_served_answers_are_scored_by_their_class_and_continuous_angle() -> None:
    classes, angles = classes_of_orientations([orientation(2), orientation(7)])
    assert classes.tolist() == [2, 7] and angles.tolist() == [90.0, 315.0]


def test_the_notes_count_what_limits_the_chosen_route() -> None:
    persons = Persons(
        ("a", "a", "b", "b"),
        np.array([[0, 0, 50, 100], [0, 0, 80, 300], [0, 0, 60, 200], [0, 0, 40, 90]], dtype=np.float64),
        np.array([0.0, 60.0, 180.0, 15.0]),
        np.array([0, 1, 4, 0]),
        np.array([True, True, False, True]),
    )
    answers = [orientation(0), orientation(2, ("landmarks",)), orientation(0, ("landmarks",)), orientation(1)]
    notes = served_notes(persons, answers)
    assert notes["taller_than_net_max"] == int(np.sum(persons.box[:, 3] > NET_MAX_HEIGHT_PX)) == 2
    assert notes["net_left_out"] == 2
    assert (notes["sure"], notes["top1_sure"], notes["unsure"], notes["top1_unsure"]) == (3, 0.333, 1, 0.0)
    assert notes["near_boundary"] == 2  # 60° and 15° lie within 15° of a class boundary; 0° and 180° do not
    assert (notes["errors"], notes["errors_one_class"], notes["errors_one_class_near_boundary"]) == (3, 2, 2)
    assert (notes["errors_front_back"], notes["errors_unsure"]) == (1, 1)
    assert notes["confusions"][0] == {"label": 4, "read_as": 0, "persons": 1}
    made = {
        "route": SERVED_ROUTE,
        "top-1 (all)": 0.25,
        "within one class (all)": 0.75,
        "MAE continuous (°, answered)": 50.0,
    }
    prose = " ".join(eyelevel_conclusions(notes, [made]).split())  # wrapped at spaces
    assert SERVED_ROUTE in prose and "0.333" in prose and "25%" in prose
    assert "left out wherever the landmarks answer (2 of the 4 persons" in prose  # eye level: the net where they do not
    assert eyelevel_conclusions(notes, []) == ""


def test_the_peers_rules_read_an_upright_body_alike() -> None:
    world = np.zeros((33, 3))  # optical frame; facing image-right: their left side away from the camera
    world[[11, 12, 23, 24]] = [(0.0, -0.5, 0.2), (0.0, -0.5, -0.2), (0.0, 0.0, 0.12), (0.0, 0.0, -0.12)]
    assert joints_theta(world) == pytest.approx(90.0)
    theta = shoulder_theta(world)
    assert theta is not None and theta == pytest.approx(90.0)


@pytest.mark.slow
def test_the_net_and_the_landmarks_answer_for_a_few_dev_set_persons() -> None:
    directory = default_dir()
    if not (directory / "labels.csv").is_file():
        pytest.skip(f"the eye-level dev set is not in {directory} (FACING_EYELEVEL_DIR)")
    everyone = load_persons(directory)
    # Every labelled row, as the CSV has them: the set grows (v1 had 179 people, v2 330), so the
    # count is read from the file, not written here.
    with (directory / "labels.csv").open(newline="") as labels:
        rows = list(csv.DictReader(labels))
    assert len(everyone) == len(rows) >= 179 and everyone.sure.sum() == sum(row["confidence"] == "sure" for row in rows)
    persons = everyone.subset(np.linspace(0, len(everyone) - 1, 6).round().astype(np.int64))
    images = load_images(directory, persons.image)

    models = Models.bundled()
    probabilities, net_ms = net_probabilities(persons, images, models.classifier)
    assert probabilities.shape == (6, 8) and np.allclose(probabilities.sum(axis=1), 1.0, atol=1e-4)
    assert (probabilities >= 0).all() and net_ms > 0

    landmarks, landmark_ms = landmark_readings(persons, images, models.landmarker)
    thetas = [found.theta_deg for found in landmarks]
    assert len(thetas) == 6 and landmark_ms > 0
    assert all(t is None or 0.0 <= t < 360.0 for t in thetas)
    assert all(0.0 <= found.confidence <= 1.0 for found in landmarks)

    # The served path answers what fused_orientation makes of the same net and landmarks.
    served, served_ms = served_orientations(persons, images, models)
    assert len(served) == 6 and served_ms > 0
    for i, answer in enumerate(served):
        expected = fused_orientation(probabilities[i], float(persons.box[i, 3]), None, 0.0, landmarks[i])
        assert answer.class_ == expected.class_ and answer.sources == expected.sources
        assert answer.continuous_deg == pytest.approx(expected.continuous_deg, abs=0.05)

    for s in (
        scores(*classes_and_angles(probabilities), persons.label, persons.theta_deg, persons.sure),
        scores(*classes_of_thetas(thetas), persons.label, persons.theta_deg, persons.sure),
        scores(*classes_of_orientations(served), persons.label, persons.theta_deg, persons.sure),
    ):
        assert 0.0 <= s.top1 <= s.within_one_class <= 1.0 and 0.0 <= s.balanced_accuracy <= 1.0
        assert math.isnan(s.mae_deg) or 0.0 <= s.mae_deg <= 180.0


@pytest.mark.slow
def test_the_default_route_reads_the_whole_dev_set_as_the_benchmark_recorded() -> None:
    """Any change that moves the default route's accuracy on the dev set by a point fails here, not only
    in ``python -m facing.bench.verify`` outside the suite. It measures; nothing is chosen on it."""
    import json
    from pathlib import Path

    directory = default_dir()
    if not (directory / "labels.csv").is_file():
        pytest.skip(f"the eye-level dev set is not in {directory} (FACING_EYELEVEL_DIR)")
    recorded = json.loads((Path(__file__).resolve().parents[2] / "docs" / "benchmarks.json").read_text())
    expected = next(r for r in recorded["eyelevel"] if r["route"] == SERVED_ROUTE)
    persons = load_persons(directory)
    served, _ = served_orientations(persons, load_images(directory, persons.image), Models.bundled())
    measured = scores(*classes_of_orientations(served), persons.label, persons.theta_deg, persons.sure)
    assert measured.top1 == pytest.approx(expected["top-1 (all)"], abs=0.01)
    assert measured.within_one_class == pytest.approx(expected["within one class (all)"], abs=0.01)
    assert measured.balanced_accuracy == pytest.approx(expected["balanced accuracy"], abs=0.01)


def test_the_worst_sources_are_those_of_ten_people_or_more_lowest_first() -> None:
    from facing.bench.eyelevel import worst_sources

    sources = ("a",) * 10 + ("b",) * 12 + ("c",) * 3
    label = np.zeros(len(sources), dtype=np.int64)
    persons = Persons(sources, np.zeros((len(sources), 4)), np.zeros(len(sources)), label, np.ones(len(sources), dtype=bool), sources)
    predicted = np.where(np.arange(len(sources)) < 5, 1, 0)  # half of a's wrong, all of b's and c's right
    assert worst_sources(persons, predicted) == [{"source": "a", "persons": 10, "top-1": 0.5}, {"source": "b", "persons": 12, "top-1": 1.0}]


def test_the_breakdown_counts_each_group_and_scores_each_route_in_it() -> None:
    persons = load_persons(training_dir()).subset(np.arange(60))

    def answering(classes: np.ndarray) -> list[Orientation]:
        return [Orientation(int(k), 45.0 * int(k), 45.0 * int(k), tuple(float(j == k) for j in range(8))) for k in classes]

    right = answering(persons.label)
    wrong_on_class_0 = answering(np.where(persons.label == 0, 4, persons.label))
    rows = {r["group"]: r for r in breakdown(persons, {"a": right, "b": wrong_on_class_0})}
    assert rows["class 0 (0°)"]["persons"] == int((persons.label == 0).sum())
    assert rows["class 0 (0°)"]["a top-1"] == 1.0 and rows["class 0 (0°)"]["b top-1"] == 0.0
    heights = [r for name, r in rows.items() if name.startswith("height")]
    sources = [r for name, r in rows.items() if name.startswith("source")]
    assert sum(r["persons"] for r in heights) == sum(r["persons"] for r in sources) == 60
    assert all(r["a top-1"] == 1.0 for r in heights)


@pytest.mark.slow
def test_the_default_route_reads_the_dev_set_as_the_benchmark_recorded() -> None:
    """The served route on all 330 dev-set people within a point of ``docs/benchmarks.json``: a
    change that moves the default's accuracy fails here, not only when the benchmark is rerun."""
    import json
    from pathlib import Path

    recorded = json.loads((Path(__file__).resolve().parents[2] / "docs" / "benchmarks.json").read_text(encoding="utf-8"))
    expected = next(r for r in recorded["eyelevel"] if r["route"] == SERVED_ROUTE)
    persons = load_persons(default_dir())
    orientations, _ = served_orientations(persons, load_images(default_dir(), persons.image), Models.bundled())
    measured = scores(*classes_of_orientations(orientations), persons.label, persons.theta_deg, persons.sure)
    assert len(persons) == 330
    assert abs(measured.top1 - expected["top-1 (all)"]) <= 0.01
    assert abs(measured.within_one_class - expected["within one class (all)"]) <= 0.01


def test_the_confidence_breakdown_sets_each_group_s_confidence_beside_its_share_right() -> None:
    from facing.bench.confidence import confidence_breakdown

    persons = load_persons(training_dir()).subset(np.arange(60))
    right = persons.label != 0  # every class 0 answer wrong
    confidence = np.where(persons.label == 0, 0.9, 0.6)
    rows = {r["group"]: r for r in confidence_breakdown(persons, confidence, right)}
    zero = rows["class 0 (0°)"]
    assert zero["top-1"] == 0.0 and zero["mean confidence"] == 0.9 and zero["confidence − top-1"] == 0.9
    others = [r for name, r in rows.items() if name.startswith("class") and name != "class 0 (0°)"]
    assert others and all(r["top-1"] == 1.0 and r["confidence − top-1"] == -0.4 for r in others)
    assert sum(r["persons"] for name, r in rows.items() if name.startswith("height")) == 60
