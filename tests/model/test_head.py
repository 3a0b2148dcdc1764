"""The learned head's features, their mirror and leave-one-source-out (facing.model.head)."""

from __future__ import annotations

import numpy as np
import pytest

from facing.core.head_inputs import (
    CROP_HEIGHT,
    CROP_WIDTH,
    FEATURES,
    IMAGE,
    MIRRORED_LANDMARKS,
    NET,
    WORLD,
    appearance_crop,
    head_features,
    mirror_features,
)
from facing.core.orientation import angle_to_class, shoulder_theta
from facing.model.head import (
    HeadInputs,
    HeadTraining,
    head_probabilities,
    leave_one_source_out,
    train_head,
    uniform_prior_weights,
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
    net = train_head(HeadInputs.of(features), theta, HeadTraining())
    test_theta = rng.uniform(0, 360, 100)
    test = np.stack([person(rng, t) for t in test_theta])
    right = np.argmax(head_probabilities(net, test), axis=1) == angle_to_class(test_theta)
    assert right.mean() > 0.8
    mirrored_right = np.argmax(head_probabilities(net, mirror_features(test)), axis=1) == angle_to_class((360.0 - test_theta) % 360.0)
    assert mirrored_right.mean() > 0.8


def test_the_uniform_prior_weighs_every_class_and_its_mirror_the_same() -> None:
    theta = np.concatenate([np.full(60, 0.0), np.full(20, 90.0), np.full(5, 135.0), np.full(15, 225.0)])
    weights = uniform_prior_weights(theta)
    classes = angle_to_class(theta)
    assert np.isclose(weights.mean(), 1.0)
    # 135° (class 3) and 225° (class 5) are each other's mirror: one share, one weight
    assert np.isclose(weights[classes == 3][0], weights[classes == 5][0])
    total = {k: weights[classes == k].sum() for k in (0, 2)}
    assert np.isclose(total[2], 2 * total[0])  # class 2 weighs for itself and its mirror, class 6, which has none
    assert weights[classes == 0][0] < weights[classes == 2][0]  # the commonest class weighs least


def test_a_head_trained_with_the_uniform_prior_does_not_learn_the_sets_lean() -> None:
    """Features that say nothing: the plain head answers the set's commonest class, H1w's does not."""
    rng = np.random.default_rng(5)
    theta = np.where(rng.uniform(size=400) < 0.7, 0.0, rng.choice([45.0, 90.0, 135.0, 180.0, 225.0, 270.0, 315.0], 400))
    features = rng.normal(size=(400, FEATURES)).astype(np.float32)
    test = rng.normal(size=(200, FEATURES)).astype(np.float32)
    plain = head_probabilities(train_head(HeadInputs.of(features), theta, HeadTraining(epochs=15)), test).mean(axis=0)
    uniform = head_probabilities(train_head(HeadInputs.of(features), theta, HeadTraining(epochs=15, uniform_prior=True)), test)
    assert plain[0] > 0.4
    assert uniform.mean(axis=0)[0] < 0.25


def test_leave_one_source_out_never_trains_on_the_source_it_answers_for() -> None:
    rng = np.random.default_rng(3)
    theta = rng.uniform(0, 360, 30)
    features = np.stack([person(rng, t) for t in theta])
    features[:, 0] = np.repeat(np.arange(3), 10)  # each person's source written into a feature the spy reads
    sources = [f"s{k}" for k in np.repeat(np.arange(3), 10)]
    seen: list[set[float]] = []

    def spy(inputs: HeadInputs, train_theta: np.ndarray) -> object:
        seen.append(set(inputs.features[:, 0].tolist()))
        assert len(inputs.mirrored) == len(inputs.features) == len(train_theta)
        return train_head(inputs, train_theta, HeadTraining(epochs=1))

    out = leave_one_source_out(HeadInputs.of(features), theta, sources, train=spy)  # type: ignore[arg-type]
    assert seen == [{1.0, 2.0}, {0.0, 2.0}, {0.0, 1.0}]
    assert out.shape == (30, 8) and np.allclose(out.sum(axis=1), 1.0)


def test_the_folds_side_by_side_answer_as_one_after_another() -> None:
    rng = np.random.default_rng(4)
    theta = rng.uniform(0, 360, 24)
    inputs = HeadInputs.of(np.stack([person(rng, t) for t in theta]))
    sources = [f"s{k}" for k in np.repeat(np.arange(3), 8)]
    alone = leave_one_source_out(inputs, theta, sources)
    side_by_side = leave_one_source_out(inputs, theta, sources, workers=2)
    np.testing.assert_allclose(side_by_side, alone, atol=1e-5)  # each fold seeded alike, whichever process runs it


def test_the_crop_is_the_box_stretched_with_the_frames_edge_repeated_past_it() -> None:
    image = np.zeros((100, 200, 3), dtype=np.uint8)
    image[:, :100] = 200  # left half bright
    inside = appearance_crop(image, (20, 10, 40, 80))
    assert inside.shape == (CROP_HEIGHT, CROP_WIDTH, 3) and np.all(inside == 200)
    across = appearance_crop(image, (80, 0, 40, 100))  # half in the bright half, half in the dark
    assert np.all(across[:, : CROP_WIDTH // 2 - 1] == 200) and np.all(across[:, CROP_WIDTH // 2 + 1 :] == 0)
    past = appearance_crop(image, (-50, -50, 100, 100))  # mostly outside: the corner's pixels repeated
    assert past.shape == (CROP_HEIGHT, CROP_WIDTH, 3) and np.all(past == 200)


def test_an_appearance_head_reads_which_way_a_crop_faces_and_its_mirror() -> None:
    # Bodies the features cannot tell apart (all alike), whose crops say which side they face:
    # a bright patch on the crop's left for class 2 (90°) and on its right for its mirror, class 6 (270°).
    # Only the CNN can learn it, and only if training flips the crops whenever it mirrors the labels.
    rng = np.random.default_rng(5)
    theta = rng.choice([90.0, 270.0], 400)
    features = np.tile(person(rng, 0.0), (400, 1))
    crops = rng.integers(0, 60, (400, CROP_HEIGHT, CROP_WIDTH, 3)).astype(np.uint8)
    crops[theta == 90.0, 20:60, 4:24] = 250
    crops[theta == 270.0, 20:60, CROP_WIDTH - 24 : CROP_WIDTH - 4] = 250
    net = train_head(HeadInputs(features, features, crops), theta, HeadTraining(epochs=15))
    test_theta = np.array([90.0, 270.0] * 20)
    test_crops = rng.integers(0, 60, (40, CROP_HEIGHT, CROP_WIDTH, 3)).astype(np.uint8)
    test_crops[test_theta == 90.0, 20:60, 4:24] = 250
    test_crops[test_theta == 270.0, 20:60, CROP_WIDTH - 24 : CROP_WIDTH - 4] = 250
    predicted = np.argmax(head_probabilities(net, np.tile(features[:1], (40, 1)), test_crops), axis=1)
    assert np.mean(predicted == angle_to_class(test_theta)) > 0.9
