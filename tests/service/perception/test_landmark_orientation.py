"""The landmarks' likelihood and its fusion with the net: by the person's size and the landmarks' confidence."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from facing.core.orientation import angle_to_class
from facing.service.perception import landmark_orientation as lo

probability_rows = st.lists(st.floats(1e-4, 1.0), min_size=8, max_size=8).map(lambda row: np.array(row) / np.sum(row))
angles = st.floats(0.0, 359.99)


def test_the_landmarks_count_for_more_the_larger_and_surer_the_person() -> None:
    heights = [40.0, 70.0, 120.0, 300.0, 600.0]
    kappas = [lo.landmark_kappa(1.0, h) for h in heights]
    assert kappas == sorted(kappas) and kappas[-1] < lo.KAPPA_MAX
    assert lo.landmark_kappa(0.5, 300.0) == 0.5 * lo.landmark_kappa(1.0, 300.0)
    assert lo.landmark_kappa(0.0, 300.0) == 0.0
    flips = [lo.landmark_flip(h) for h in heights]
    assert flips == sorted(flips, reverse=True) and flips[-1] < 0.01


@given(theta=angles, height=st.floats(20.0, 1000.0), confidence=st.floats(0.0, 1.0))
def test_the_likelihood_peaks_at_the_landmarks_class_its_mirror_or_between(theta: float, height: float, confidence: float) -> None:
    likelihood = lo.landmark_likelihood(theta, confidence, height)
    assert likelihood.shape == (8,) and np.all(likelihood > 0)
    best = int(np.argmax(likelihood))
    # A mixture of two broad bumps peaks between them where κ is small and the flip near one half:
    # on the shorter arc from θ to its mirror 180° − θ (Hypothesis found the peak there, in a
    # likelihood as flat as 0.70-0.82).
    span = (180.0 - 2.0 * theta + 180.0) % 360.0 - 180.0
    arc = {int(angle_to_class((theta + span * t) % 360.0)) for t in np.linspace(0.0, 1.0, 33)}
    neighbours = {(c + d) % 8 for c in arc for d in (-1, 0, 1)}  # at a class boundary the next one may lead
    assert best in neighbours or np.ptp(likelihood) < 1e-9


@given(probabilities=probability_rows, theta=angles, height=st.floats(20.0, 1000.0), confidence=st.floats(0.0, 1.0))
def test_fusion_gives_a_distribution(probabilities: np.ndarray, theta: float, height: float, confidence: float) -> None:
    fused = lo.fuse_landmarks(probabilities, theta, confidence, height)
    assert fused.shape == (8,) and np.all(fused >= 0) and abs(fused.sum() - 1.0) < 1e-9


@given(probabilities=probability_rows, centre=st.integers(0, 7), offset=st.floats(-10.0, 10.0))
def test_a_tall_sure_person_seen_from_the_front_or_side_takes_the_landmarks_class_over_a_near_uniform_start(
    probabilities: np.ndarray, centre: int, offset: float
) -> None:
    theta = (45.0 * centre + offset) % 360.0
    uniform = np.full(8, 1 / 8)
    assert int(np.argmax(lo.fuse_landmarks(uniform, theta, 1.0, 400.0))) == centre
    # However sure the start, a 400 px person's landmarks move the answer toward their class.
    fused = lo.fuse_landmarks(probabilities, theta, 1.0, 400.0)
    assert fused[centre] >= probabilities[centre] * (1 - 1e-9) or np.argmax(fused) == centre


def test_a_small_persons_flip_keeps_the_mirror_class_likely() -> None:
    theta = 30.0  # facing the camera, a little to the right: the mirror is 150°, class 3
    small, large = lo.landmark_likelihood(theta, 1.0, 60.0), lo.landmark_likelihood(theta, 1.0, 400.0)
    mirror = int(angle_to_class(180.0 - theta))
    # Above the floor of plain mistakes, a 60 px person's mirror keeps many times the weight of a 400 px one's.
    assert small[mirror] - lo.FLOOR > 10 * (large[mirror] - lo.FLOOR) > 0


def test_the_net_counts_only_for_people_of_the_sizes_and_the_view_it_learned_from() -> None:
    assert lo.net_is_weighed_in(80.0, elevated=True) and lo.net_is_weighed_in(lo.NET_MAX_HEIGHT_PX, elevated=True)
    assert not lo.net_is_weighed_in(lo.NET_MAX_HEIGHT_PX + 1, elevated=True)
    # At eye level it is near chance at every size: the landmarks decide wherever they answer.
    assert not any(lo.net_is_weighed_in(h, elevated=False) for h in (20.0, 80.0, lo.NET_MAX_HEIGHT_PX, 500.0))


def test_a_view_is_elevated_only_where_a_camera_model_says_it_is_above_peoples_heads() -> None:
    from facing.core.geometry import CameraModel

    def camera(height_m: float) -> CameraModel:
        return CameraModel(fx=500.0, fy=500.0, cx=320.0, cy=240.0, height_m=height_m, pitch_rad=0.3)

    assert not lo.elevated_view(None)  # no camera model: a robot's eye level
    assert not lo.elevated_view(camera(1.2)) and not lo.elevated_view(camera(lo.ELEVATED_CAMERA_M - 0.01))
    assert lo.elevated_view(camera(lo.ELEVATED_CAMERA_M)) and lo.elevated_view(camera(7.0))
