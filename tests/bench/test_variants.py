"""bench/facing/bench/variants.py: the fusion rules it compares, the leave-one-source-out choice and the
breakdown, on persons built by hand (and, slow, a few real dev images); its section: tests/bench/test_render.py."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from facing.bench import variants
from facing.bench.eyelevel import Persons, default_dir, load_images, load_persons
from facing.core.orientation import NUM_CLASSES
from facing.service.perception.landmark_orientation import NET_MAX_HEIGHT_PX
from facing.service.perception.landmarks import BodyLandmarks, region_from_box
from facing.service.perception.pipeline import fused_orientation


def reading(theta: float | None, confidence: float) -> BodyLandmarks:
    return BodyLandmarks(region_from_box((0, 0, 10, 10)), np.zeros((33, 2)), np.zeros((33, 3)), np.ones(33), 1.0, theta, confidence)


def persons(labels: list[int], sources: list[str], heights: list[float] | None = None) -> Persons:
    n = len(labels)
    h = heights or [200.0] * n
    return Persons(
        tuple(f"{i}.jpg" for i in range(n)),
        np.array([[0.0, 0.0, 50.0, hh] for hh in h]),
        np.array(labels, dtype=np.float64) * 45.0,
        np.array(labels, dtype=np.int64),
        np.array([True] * n),
        tuple(sources),
    )


def test_the_three_rules_weigh_the_net_in_where_each_says() -> None:
    sure, unsure, blind = reading(90.0, 0.95), reading(90.0, 0.3), reading(None, 0.0)
    small, tall = NET_MAX_HEIGHT_PX - 1, NET_MAX_HEIGHT_PX + 1
    assert variants.net_counts("A1", small, sure) and not variants.net_counts("A1", tall, sure)
    assert not variants.net_counts("A2", small, sure) and not variants.net_counts("A2", small, unsure)
    assert variants.net_counts("A3", small, unsure) and not variants.net_counts("A3", small, sure)
    assert not variants.net_counts("A3", tall, unsure)
    assert all(variants.net_counts(rule, tall, blind) for rule in ("A1", "A2", "A3"))  # no θ: the net is all there is
    with pytest.raises(ValueError, match="A4"):
        variants.net_counts("A4", small, sure)


def test_the_served_fusion_is_rule_a2_at_eye_level_and_a1_seen_from_above() -> None:
    rng = np.random.default_rng(0)
    net = rng.dirichlet(np.ones(NUM_CLASSES), size=4)
    boxes = np.array([[0.0, 0.0, 30.0, h] for h in (60.0, 100.0, 150.0, 400.0)])
    found = [reading(t, c) for t, c in ((10.0, 0.9), (100.0, 0.4), (200.0, 0.99), (300.0, 0.7))]
    for rule, elevated in (("A2", False), ("A1", True)):
        ours = variants.fused(rule, net, boxes, found)
        served = [fused_orientation(p, float(b[3]), None, 0.0, f, elevated).probabilities for p, b, f in zip(net, boxes, found)]
        np.testing.assert_allclose(ours, np.array(served), atol=1e-5)


def test_the_choice_takes_the_best_and_gives_a_near_tie_to_the_cheaper() -> None:
    inside = np.ones(1000, dtype=bool)
    right = {"B1": np.arange(1000) < 600, "B2": np.arange(1000) < 604, "B3": np.arange(1000) < 700}
    assert variants.choose(right, inside, ("B1", "B2", "B3")) == "B3"
    near = {"B1": right["B1"], "B2": right["B2"]}  # 0.4 points apart: within the half point
    assert variants.choose(near, inside, ("B1", "B2")) == "B1"
    assert variants.choose(near, inside, ("B2", "B1")) == "B2"


def test_leaving_a_source_out_scores_it_by_the_choice_made_without_it() -> None:
    # Source "a" alone favours X; the other two favour Y. Left out, "a" is scored by Y.
    who = persons([0] * 12, ["a"] * 4 + ["b"] * 4 + ["c"] * 4)
    x = np.array([1, 1, 1, 1, 0, 0, 0, 1, 0, 0, 0, 1], dtype=bool)
    y = np.array([0, 0, 0, 0, 1, 1, 1, 1, 1, 1, 1, 1], dtype=bool)
    found = variants.leave_one_source_out(who, {"X": x, "Y": y}, ("X", "Y"))
    assert found["chosen"] == "Y" and found["chosen_top1"] == pytest.approx(8 / 12, abs=1e-3)
    assert found["fold_choices"] == {"a": "Y", "b": "X", "c": "X"}
    # a by Y (0 of 4), b by X (1 of 4), c by X (1 of 4).
    assert found["loso_top1"] == pytest.approx(2 / 12, abs=1e-3) and found["folds_choosing_it"] == 1


def test_the_breakdown_splits_by_version_height_source_and_confidence() -> None:
    labels = [0, 4, 2, 6] * 50 + [0] * 10
    who = persons(labels, ["a"] * 100 + ["b"] * 110, heights=[80.0] * 60 + [200.0] * 100 + [500.0] * 50)
    predicted = np.array(labels, dtype=np.int64)
    predicted[:10] = (predicted[:10] + 4) % 8  # ten front–back swaps, all in v1 and among the small
    predicted[200:] = -1  # the last ten unanswered
    confidence = np.linspace(0.2, 1.0, len(labels))
    answers = variants.Answers(predicted, np.where(predicted >= 0, predicted * 45.0, np.nan), confidence)
    b = variants.breakdown(who, answers)
    assert b["persons"] == 210 and b["front_back_swaps"] == 10
    assert b["top1"] == pytest.approx(190 / 210, abs=1e-3) and b["answered"] == pytest.approx(200 / 210, abs=1e-3)
    assert b["top1_v1"] == pytest.approx(169 / 179, abs=1e-3) and b["top1_v2"] == pytest.approx(21 / 31, abs=1e-3)
    assert b["height_bands"]["≤ 119 px"] == {"persons": 60, "top1": pytest.approx(50 / 60, abs=1e-3)}
    assert b["height_bands"]["> 300 px"]["persons"] == 50
    assert list(b["per_source"]) == ["b", "a"] and b["per_source"]["b"]["persons"] == 110
    deciles = b["calibration"]
    assert len(deciles) == 10 and sum(d["persons"] for d in deciles) == 210
    assert [d["confidence"] for d in deciles] == sorted(d["confidence"] for d in deciles)
    # The swapped are the least confident, the unanswered ten the most (11 right and 10 wrong in the last group).
    assert deciles[0]["top1"] < deciles[5]["top1"] == 1.0 and deciles[-1]["top1"] == pytest.approx(11 / 21, abs=1e-3)


@pytest.mark.slow
def test_the_run_on_a_few_real_dev_images(tmp_path: object) -> None:
    everyone = load_persons(default_dir())
    assert len(set(everyone.source)) >= 26 and all(everyone.source)  # every person says where they came from
    first = list(dict.fromkeys(everyone.image))[:3]
    some = everyone.subset([i for i, name in enumerate(everyone.image) if name in first])
    images = load_images(default_dir(), some.image)
    models = variants.Models.bundled()
    mirrored, ms = variants.landmark_readings(some, images, models.landmarker, mirror=True)
    assert len(mirrored) == len(some) and ms > 0
    assert all(m.theta_deg is None or 0 <= m.theta_deg < 360 for m in mirrored)


def test_the_side_correction_recovers_a_lean_toward_the_front_and_wraps_its_answers() -> None:
    rng = np.random.default_rng(1)
    truth = rng.uniform(0, 360, 2000)
    lean = np.array([12.0, 0.0, -4.0, 2.0])  # truth − measured as a function of the measured θ
    # The measured θ that a lean of `lean` leaves, found by fixed-point iteration from the truth.
    measured = truth.copy()
    for _ in range(50):
        measured = (truth - variants.side_terms(measured) @ lean) % 360
    noisy = (measured + rng.normal(0, 3, len(truth))) % 360
    fitted = variants.fit_side_correction(noisy, truth, np.ones(len(truth)))
    np.testing.assert_allclose(fitted, lean, atol=0.6)
    corrected = np.array([variants.side_corrected(t, fitted) for t in noisy])
    assert np.all((corrected >= 0) & (corrected < 360))
    residual = np.abs(((corrected - truth) + 180) % 360 - 180)
    assert np.median(residual) < 3.0  # back to the noise
    # Weights count: readings weighed zero do not move the fit.
    junk = np.r_[noisy, rng.uniform(0, 360, 500)]
    weights = np.r_[np.ones(len(noisy)), np.zeros(500)]
    np.testing.assert_allclose(variants.fit_side_correction(junk, np.r_[truth, rng.uniform(0, 360, 500)], weights), fitted, atol=1e-6)


def turned_person(theta: float, head_turn: float = 0.0) -> BodyLandmarks:
    """An upright person (as tests/service/perception/test_landmarks.py builds one) whose chest faces θ and
    whose nose points θ + ``head_turn``."""
    from tests.service.perception.test_landmarks import person

    def facing(t: float) -> tuple[float, float, float]:
        return (math.sin(math.radians(t)), 0.0, -math.cos(math.radians(t)))

    world = person(facing(theta))
    forward = np.asarray(facing(theta + head_turn))
    world[0] = 0.7 * np.array([0.0, -1.0, 0.0]) + 0.1 * forward
    return BodyLandmarks(region_from_box((0, 0, 10, 10)), np.zeros((33, 2)), world, np.full(33, 0.9), 0.95, theta % 360, 0.9)


@pytest.mark.parametrize("theta", [0.0, 45.0, 90.0, 200.0, 315.0])
def test_the_heads_features_read_the_shoulders_hips_and_nose_by_the_convention(theta: float) -> None:
    features = variants.landmark_features(turned_person(theta, head_turn=30.0))
    radians, head = math.radians(theta), math.radians(theta + 30.0)
    np.testing.assert_allclose(features[:2], [math.sin(radians), math.cos(radians)], atol=1e-6)  # θ as given
    np.testing.assert_allclose(features[2:4], [math.sin(radians), math.cos(radians)], atol=1e-6)  # the hips turn with the chest
    np.testing.assert_allclose(features[4:6], [math.sin(head), math.cos(head)], atol=1e-6)  # the nose 30° further
    np.testing.assert_allclose(features[6:], [0.9] * 5 + [0.95])
    blind = replace(turned_person(theta), theta_deg=None)
    assert variants.landmark_features(blind)[:2].tolist() == [0.0, 0.0]


def test_the_head_learns_from_its_features_and_answers_only_where_landmarks_do() -> None:
    rng = np.random.default_rng(2)
    thetas = rng.uniform(0, 360, 400)
    readings = [turned_person(t, head_turn=rng.normal(0, 10)) for t in thetas]
    head = variants.fit_head(readings, thetas)
    net = np.full((3, NUM_CLASSES), 1 / NUM_CLASSES)
    net[2] = np.eye(NUM_CLASSES)[5]
    answered = variants.head_fused(head, net, [turned_person(90.0), turned_person(180.0), replace(turned_person(0.0), theta_deg=None)])
    assert np.argmax(answered, axis=1).tolist() == [2, 4, 5]  # the head's classes, and the net where no θ
    np.testing.assert_allclose(answered.sum(axis=1), 1.0)
    with pytest.raises(ValueError, match="lacks classes"):
        variants.fit_head(readings[:3], thetas[:3])
