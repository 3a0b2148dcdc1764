"""θ from keypoints follows orientation.md; fusing it with the net's probabilities."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from facing.service.perception.detectors.movenet import KEYPOINT
from facing.service.perception.keypoint_orientation import fuse, keypoint_likelihood, keypoint_theta

LEFT_RIGHT = [
    (KEYPOINT[f"left_{part}"], KEYPOINT[f"right_{part}"]) for part in ("eye", "ear", "shoulder", "elbow", "wrist", "hip", "knee", "ankle")
]


def skeleton(theta_deg: float, centre_x: float = 300.0) -> np.ndarray:
    """The image keypoints of an upright body seen level from the camera, turned to ``theta_deg``:
    shoulders 40 cm apart, hips 30 cm, the nose 10 cm ahead of the neck, 100 px per 10 cm."""
    theta = np.radians(theta_deg)
    points = np.zeros((17, 3))
    points[:, 2] = 0.9

    def at(lateral_m: float, forward_m: float, height_px: float) -> tuple[float, float, float]:
        # Camera looks along −forward when θ = 0; the body's left (lateral > 0) is then image-right.
        x = lateral_m * np.cos(theta) + forward_m * np.sin(theta)
        return centre_x + 1000 * x, height_px, 0.9

    points[KEYPOINT["nose"]] = at(0.0, 0.1, 100)
    points[KEYPOINT["left_shoulder"]], points[KEYPOINT["right_shoulder"]] = at(0.2, 0, 200), at(-0.2, 0, 200)
    points[KEYPOINT["left_hip"]], points[KEYPOINT["right_hip"]] = at(0.15, 0, 700), at(-0.15, 0, 700)
    return points


@pytest.mark.parametrize("theta", [0.0, 45.0, 90.0, 135.0, 180.0, 225.0, 270.0, 315.0])
def test_keypoints_give_the_angle_of_orientation_md(theta: float) -> None:
    estimate = keypoint_theta(skeleton(theta))
    assert estimate is not None
    assert abs((estimate - theta + 180) % 360 - 180) < 25  # the fitted scales are not this toy body's


def test_facing_the_camera_puts_the_left_shoulder_on_the_image_right() -> None:
    points = skeleton(0.0)
    assert points[KEYPOINT["left_shoulder"], 0] > points[KEYPOINT["right_shoulder"], 0]
    assert keypoint_theta(points) == pytest.approx(0.0, abs=1e-6)
    assert keypoint_theta(skeleton(180.0)) == pytest.approx(180.0, abs=1e-6)


@given(st.floats(0, 359.9), st.floats(100, 500))
def test_a_mirrored_body_has_the_mirrored_angle(theta: float, centre_x: float) -> None:
    points = skeleton(theta, centre_x)
    mirrored = points.copy()
    mirrored[:, 0] = 640 - points[:, 0]
    for left, right in LEFT_RIGHT:
        mirrored[[left, right]] = mirrored[[right, left]]
    a, b = keypoint_theta(points), keypoint_theta(mirrored)
    assert a is not None and b is not None
    assert abs(((a + b) % 360 + 180) % 360 - 180) < 1e-6  # b = 360 − a


def test_unsure_or_degenerate_keypoints_give_no_angle() -> None:
    unsure = skeleton(0.0)
    unsure[KEYPOINT["nose"], 2] = 0.05
    assert keypoint_theta(unsure) is None
    flat = skeleton(0.0)
    flat[:, 1] = 300.0  # shoulders and hips at one height: no torso
    assert keypoint_theta(flat) is None


def test_fusion_resolves_a_front_back_swap_and_stays_a_distribution() -> None:
    torn = np.array([0.45, 0.05, 0.0, 0.0, 0.45, 0.05, 0.0, 0.0])
    facing = fuse(torn, 10.0, kappa=2.0)
    assert facing.sum() == pytest.approx(1.0) and facing.argmax() == 0
    back = fuse(torn, 180.0, kappa=2.0)
    assert back.sum() == pytest.approx(1.0) and back.argmax() == 4
    # MoveNet takes backs for fronts far more often than fronts for backs, so keypoints that say
    # "back" are believed more than keypoints that say "front".
    assert back[4] / back[0] > 4 * facing[0] / facing[4] > 12
    assert fuse(torn, 10.0, kappa=0.0) == pytest.approx(torn)


def test_side_views_are_not_taken_for_swaps() -> None:
    likelihood = keypoint_likelihood(90.0)
    assert likelihood.argmax() == 2 and likelihood[2] > 2 * max(likelihood[0], likelihood[4])


def test_a_sure_net_outweighs_a_weak_keypoint_cue() -> None:
    sure = np.array([0.0, 0.0, 0.97, 0.01, 0.01, 0.0, 0.0, 0.01])
    assert fuse(sure, 180.0, kappa=2.0).argmax() == 2
