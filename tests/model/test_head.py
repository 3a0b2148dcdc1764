"""The learned head's features, their mirror and leave-one-source-out (facing.model.head)."""

from __future__ import annotations

import numpy as np
import pytest

from facing.core.orientation import angle_to_class, shoulder_theta
from facing.model.head import (
    FEATURES,
    IMAGE,
    MIRRORED_LANDMARKS,
    NET,
    WORLD,
    HeadTraining,
    head_features,
    head_probabilities,
    leave_one_source_out,
    mirror_features,
    train_head,
)


def person(rng: np.random.Generator, theta_deg: float) -> np.ndarray:
    """Features of a body whose shoulders face ``theta_deg`` (optical axes: x right, y down, z away)."""
    world = rng.normal(0.0, 0.05, (33, 3))
    facing = np.radians(theta_deg)
    # θ = 0 faces the camera; the left shoulder (11) is then on the image's right (+x).
    across = np.array([np.cos(facing), 0.0, np.sin(facing)]) * 0.2
    world[11], world[12] = across, -across
    image = rng.uniform(100, 200, (33, 2))
    probabilities = rng.dirichlet(np.ones(8))
    return head_features(world, image, rng.uniform(0, 1, 33), 0.9, probabilities, (100, 100, 100, 200))


def test_the_features_have_their_documented_layout() -> None:
    features = person(np.random.default_rng(0), 30.0)
    assert features.shape == (FEATURES,) and features.dtype == np.float32
    assert np.all((features[IMAGE] >= 0) & (features[IMAGE] <= 1))  # the image landmarks within the box's frame
    assert features[NET].sum() == pytest.approx(1.0, abs=1e-5)


@pytest.mark.parametrize("theta_deg", [20.0, 75.0, 135.0, 200.0, 290.0])
def test_a_mirrored_person_faces_the_mirrored_angle_by_orientation_md(theta_deg: float) -> None:
    features = person(np.random.default_rng(1), theta_deg)[None]
    seen = shoulder_theta(features[0, WORLD].reshape(33, 3).astype(np.float64))
    assert seen == pytest.approx(theta_deg, abs=1e-3)  # the made-up body faces where it was made to
    mirrored = mirror_features(features)
    mirrored_theta = shoulder_theta(mirrored[0, WORLD].reshape(33, 3).astype(np.float64))
    assert seen is not None and mirrored_theta is not None
    assert (seen + mirrored_theta) % 360.0 == pytest.approx(0.0, abs=1e-3) or (seen + mirrored_theta) % 360.0 == pytest.approx(
        360.0, abs=1e-3
    )
    assert mirrored[0, NET].tolist() == features[0, NET][[0, 7, 6, 5, 4, 3, 2, 1]].tolist()
    np.testing.assert_allclose(mirror_features(mirrored), features, atol=1e-6)  # twice is the person again


def test_the_landmark_mirror_swaps_left_and_right_and_keeps_the_middle() -> None:
    assert sorted(MIRRORED_LANDMARKS) == list(range(33)) and np.array_equal(MIRRORED_LANDMARKS[MIRRORED_LANDMARKS], np.arange(33))
    assert MIRRORED_LANDMARKS[0] == 0 and MIRRORED_LANDMARKS[11] == 12 and MIRRORED_LANDMARKS[7] == 8 and MIRRORED_LANDMARKS[31] == 32


def test_a_head_learns_the_shoulder_line_and_its_mirror() -> None:
    rng = np.random.default_rng(2)
    theta = rng.uniform(0, 360, 800)
    features = np.stack([person(rng, t) for t in theta])
    net = train_head(features, theta, HeadTraining())
    test_theta = rng.uniform(0, 360, 100)
    test = np.stack([person(rng, t) for t in test_theta])
    right = np.argmax(head_probabilities(net, test), axis=1) == angle_to_class(test_theta)
    assert right.mean() > 0.8
    mirrored_right = np.argmax(head_probabilities(net, mirror_features(test)), axis=1) == angle_to_class((360.0 - test_theta) % 360.0)
    assert mirrored_right.mean() > 0.8


def test_leave_one_source_out_never_trains_on_the_source_it_answers_for() -> None:
    rng = np.random.default_rng(3)
    theta = rng.uniform(0, 360, 30)
    features = np.stack([person(rng, t) for t in theta])
    features[:, 0] = np.repeat(np.arange(3), 10)  # each person's source written into a feature the spy reads
    sources = [f"s{k}" for k in np.repeat(np.arange(3), 10)]
    seen: list[set[float]] = []

    def spy(train_features: np.ndarray, train_theta: np.ndarray, mirrored: np.ndarray) -> object:
        seen.append(set(train_features[:, 0].tolist()))
        assert len(mirrored) == len(train_features)
        return train_head(train_features, train_theta, HeadTraining(epochs=1), mirrored)

    out = leave_one_source_out(features, theta, sources, train=spy)  # type: ignore[arg-type]
    assert seen == [{1.0, 2.0}, {0.0, 2.0}, {0.0, 1.0}]
    assert out.shape == (30, 8) and np.allclose(out.sum(axis=1), 1.0)
