"""service/facing/service/perception/landmarks.py: the region's geometry, θ from world landmarks built by hand in the optical
frame (x right, y down, z away from the camera), and the bundled model on a real PETS person."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.typing import NDArray

from facing.core.orientation import circular_difference_deg
from facing.model import pets
from facing.service.perception.bundled import BUNDLED_BLAZEPOSE, BUNDLED_MODEL
from facing.service.perception.landmarks import (
    BODY_LANDMARKS,
    INPUT_SIZE,
    ROI_SCALE,
    BodyLandmarker,
    BodyLandmarks,
    Region,
    mirror_index,
    mirrored_mean,
    region_from_alignment,
    region_from_box,
    torso_theta,
)
from tests.frames import FRAME, frame_rgb

# BlazePose's topology (the 33 landmarks of MediaPipe Pose).
NOSE, LEFT_SHOULDER, RIGHT_SHOULDER, LEFT_HIP, RIGHT_HIP = 0, 11, 12, 23, 24

coordinate = st.floats(-2000.0, 3000.0, allow_nan=False)
regions = st.builds(Region, coordinate, coordinate, st.floats(1.0, 5000.0), st.floats(-math.pi, math.pi))


def apply(affine: NDArray[np.float64], xy: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.asarray(xy @ affine[:, :2].T + affine[:, 2], dtype=np.float64)


@given(regions, st.lists(st.tuples(st.floats(-300.0, 600.0), st.floats(-300.0, 600.0)), min_size=1, max_size=8))
def test_input_pixels_go_back_to_the_frame_pixels_they_came_from(region: Region, points: list[tuple[float, float]]) -> None:
    input_xy = np.array(points, dtype=np.float64)
    frame_xy = region.to_frame(input_xy)
    np.testing.assert_allclose(apply(region.to_input(), frame_xy), input_xy, atol=1e-6)


@given(regions)
def test_the_region_fills_the_input_with_its_top_turned_clockwise(region: Region) -> None:
    half = region.side / 2
    frame = region.to_frame(np.array([[INPUT_SIZE / 2, INPUT_SIZE / 2], [INPUT_SIZE / 2, 0.0], [0.0, 0.0]]))
    tol = 1e-6 * region.side + 1e-6
    np.testing.assert_allclose(frame[0], [region.centre_x, region.centre_y], atol=tol)  # centre → centre
    # The input's top edge is the region's, turned by the rotation: up (0, −1) → (sin r, −cos r).
    top = (frame[1] - frame[0]) / half
    np.testing.assert_allclose(top, [math.sin(region.rotation), -math.cos(region.rotation)], atol=1e-9)
    assert math.hypot(*(frame[2] - frame[0])) == pytest.approx(half * math.sqrt(2), rel=1e-9)  # a corner of the square


def test_an_upright_region_is_the_box_cut_at_its_pixels() -> None:
    region = region_from_box((100.0, 50.0, 40.0, 80.0))
    assert (region.centre_x, region.centre_y, region.side, region.rotation) == (120.0, 90.0, 100.0, 0.0)
    np.testing.assert_allclose(apply(region.to_input(), np.array([[70.0, 40.0], [170.0, 140.0]])), [[0.0, 0.0], [256.0, 256.0]], atol=1e-9)
    image = np.zeros((200, 300, 3), dtype=np.uint8)
    image[90, 120] = (255, 128, 0)  # one red-orange pixel at the region's centre
    tensor = BodyLandmarker.input_tensor(image, region)
    assert tensor.shape == (1, INPUT_SIZE, INPUT_SIZE, 3) and tensor.dtype == np.float32
    brightest = np.unravel_index(int(tensor[0, ..., 0].argmax()), (INPUT_SIZE, INPUT_SIZE))
    assert abs(brightest[0] - 128) <= 2 and abs(brightest[1] - 128) <= 2
    channels = tensor[0][brightest]
    assert channels[0] > channels[1] > channels[2] == 0.0 and channels[0] <= 1.0  # RGB order, scaled to [0, 1]


def test_a_region_off_the_frame_is_cut_with_a_zero_border() -> None:
    tensor = BodyLandmarker.input_tensor(np.full((100, 100, 3), 255, dtype=np.uint8), Region(0.0, 0.0, 100.0))
    assert tensor[0, :100, :100].max() == 0.0 and tensor[0, 140:, 140:].min() == 1.0


def test_reach_straight_up_gives_an_upright_region_around_the_hips() -> None:
    region = region_from_alignment(np.array([300.0, 400.0]), np.array([300.0, 250.0]))
    assert region.rotation == pytest.approx(0.0, abs=1e-12)
    assert (region.centre_x, region.centre_y) == (300.0, 400.0)
    assert region.side == pytest.approx(2 * 150.0 * ROI_SCALE)


def test_leaning_right_turns_the_region_clockwise() -> None:
    """Reach toward the image's upper right: positive rotation, the region's top toward it."""
    hips = np.array([300.0, 400.0])
    leaning = region_from_alignment(hips, hips + 100.0 * np.array([math.sin(0.5), -math.cos(0.5)]))
    assert leaning.rotation == pytest.approx(0.5)
    assert leaning.side == pytest.approx(2 * 100.0 * 1.25)
    assert region_from_alignment(hips, hips + [-50.0, -50.0]).rotation == pytest.approx(-math.pi / 4)
    assert abs(region_from_alignment(hips, hips + [0.0, 80.0]).rotation) == pytest.approx(math.pi)  # upside down


@given(st.tuples(coordinate, coordinate), st.floats(-math.pi, math.pi), st.floats(5.0, 1000.0))
def test_the_reach_lands_straight_above_the_centre_of_the_input(hips: tuple[float, float], angle: float, radius: float) -> None:
    hip_centre = np.array(hips)
    reach = hip_centre + radius * np.array([math.sin(angle), -math.cos(angle)])
    region = region_from_alignment(hip_centre, reach)
    assert region.side == pytest.approx(2 * radius * ROI_SCALE)
    np.testing.assert_allclose(
        apply(region.to_input(), np.stack([hip_centre, reach])), [[128.0, 128.0], [128.0, 128.0 - 128.0 / ROI_SCALE]], atol=1e-6
    )


def person(facing: tuple[float, float, float]) -> NDArray[np.float64]:
    """33 world landmarks (optical frame, metres, hips at the origin) of an upright person whose
    chest faces ``facing``: shoulders 40 cm wide and 50 cm above hips 25 cm wide, nose in front."""
    forward = np.asarray(facing, dtype=np.float64) / np.linalg.norm(facing)
    up = np.array([0.0, -1.0, 0.0])
    left = np.cross(up, forward)  # the person's left: up × forward in a right-handed frame
    world = np.zeros((BODY_LANDMARKS, 3))
    world[LEFT_SHOULDER], world[RIGHT_SHOULDER] = 0.5 * up + 0.2 * left, 0.5 * up - 0.2 * left
    world[LEFT_HIP], world[RIGHT_HIP] = 0.125 * left, -0.125 * left
    world[NOSE] = 0.7 * up + 0.1 * forward
    return world


def test_the_synthetic_person_is_built_as_the_camera_sees_them() -> None:
    front = person((0.0, 0.0, -1.0))  # facing the camera: their left at the image's right
    assert front[LEFT_SHOULDER].tolist() == pytest.approx([0.2, -0.5, 0.0])
    assert front[RIGHT_HIP].tolist() == pytest.approx([-0.125, 0.0, 0.0])
    assert front[NOSE][2] < 0  # the nose nearer the camera than the chest
    assert person((1.0, 0.0, 0.0))[LEFT_SHOULDER][2] > 0  # facing image-right: their left side away from the camera


# By hand, in the optical frame: shoulders (11 left, 12 right) 50 cm above hips (23, 24).
FACING_CAMERA = {
    LEFT_SHOULDER: (0.2, -0.5, 0.0),
    RIGHT_SHOULDER: (-0.2, -0.5, 0.0),
    LEFT_HIP: (0.12, 0.0, 0.0),
    RIGHT_HIP: (-0.12, 0.0, 0.0),
}
BACK_TO_CAMERA = {
    LEFT_SHOULDER: (-0.2, -0.5, 0.0),
    RIGHT_SHOULDER: (0.2, -0.5, 0.0),
    LEFT_HIP: (-0.12, 0.0, 0.0),
    RIGHT_HIP: (0.12, 0.0, 0.0),
}
FACING_RIGHT = {
    LEFT_SHOULDER: (0.0, -0.5, 0.2),
    RIGHT_SHOULDER: (0.0, -0.5, -0.2),
    LEFT_HIP: (0.0, 0.0, 0.12),
    RIGHT_HIP: (0.0, 0.0, -0.12),
}
FACING_LEFT = {LEFT_SHOULDER: (0.0, -0.5, -0.2), RIGHT_SHOULDER: (0.0, -0.5, 0.2), LEFT_HIP: (0.0, 0.0, -0.12), RIGHT_HIP: (0.0, 0.0, 0.12)}


@pytest.mark.parametrize(
    ("joints", "expected"), [(FACING_CAMERA, 0.0), (FACING_RIGHT, 90.0), (BACK_TO_CAMERA, 180.0), (FACING_LEFT, 270.0)]
)
def test_theta_of_a_torso_written_by_hand(joints: dict[int, tuple[float, float, float]], expected: float) -> None:
    world = np.zeros((BODY_LANDMARKS, 3))
    for index, xyz in joints.items():
        world[index] = xyz
    theta = torso_theta(world)
    assert theta is not None and abs(float(circular_difference_deg(theta, expected))) < 1e-6


@pytest.mark.parametrize("theta", np.arange(0.0, 360.0, 22.5).tolist())
def test_theta_of_a_person_turned_on_the_spot(theta: float) -> None:
    """θ counter-clockwise seen from above: the chest at θ faces (sin θ, 0, −cos θ) in the optical
    frame (0: toward the camera, 90: image-right)."""
    radians = math.radians(theta)
    found = torso_theta(person((math.sin(radians), 0.0, -math.cos(radians))))
    assert found is not None and 0.0 <= found < 360.0 and abs(float(circular_difference_deg(found, theta))) < 1e-6


def test_a_person_leaning_or_crouching_keeps_their_theta() -> None:
    world = person((1.0, 0.0, 0.0))  # facing image-right
    world[[LEFT_SHOULDER, RIGHT_SHOULDER, NOSE]] += [0.15, 0.1, 0.0]  # leaning forward, shoulders lowered
    theta = torso_theta(world)
    assert theta is not None and abs(float(circular_difference_deg(theta, 90.0))) < 1.0


def test_a_torso_with_no_extent_has_no_theta() -> None:
    assert torso_theta(np.zeros((BODY_LANDMARKS, 3))) is None


def test_a_model_that_is_not_blazepose_is_refused() -> None:
    with pytest.raises(ValueError, match="not a BlazePose landmark model"):
        BodyLandmarker.load(BUNDLED_MODEL)


def test_a_file_that_is_not_a_model_is_refused(tmp_path: Path) -> None:
    junk = tmp_path / "junk.onnx"
    junk.write_bytes(b"not a model")
    with pytest.raises(ValueError, match="not a loadable ONNX model"):
        BodyLandmarker.load(junk)


def test_the_bundled_model_finds_a_real_pets_person_inside_their_region(pets_dir: Path, video_path: Path) -> None:
    labels = pets.split_labels(pets.load_labels(pets_dir), "train")
    here = np.flatnonzero(labels.frame == FRAME)
    box = labels.box[here[np.argmax(labels.box[here, 3])]]  # the tallest train person in the frame
    landmarker = BodyLandmarker.load(BUNDLED_BLAZEPOSE)
    region = region_from_box(box)
    found, all_xy = landmarker.run(frame_rgb(), region)
    assert found.presence > 0.5 and found.region == region
    assert found.image_xy.shape == (BODY_LANDMARKS, 2) and found.world.shape == (BODY_LANDMARKS, 3) and all_xy.shape == (39, 2)
    assert (np.abs(found.image_xy - [region.centre_x, region.centre_y]) <= region.side / 2).all()  # all 33 in the region
    x, y, w, h = box
    assert found.image_xy[NOSE, 1] < y + 0.3 * h < found.image_xy[[27, 28], 1].min()  # head at the top, ankles below
    assert found.visibility.shape == (BODY_LANDMARKS,) and ((found.visibility >= 0) & (found.visibility <= 1)).all()
    assert found.theta_deg is not None and 0.0 <= found.theta_deg < 360.0 and 0.0 < found.confidence <= found.presence
    assert np.linalg.norm(found.world[LEFT_HIP] + found.world[RIGHT_HIP]) / 2 < 0.1  # world: hips at the origin
    assert 0.2 < abs(found.world[[LEFT_SHOULDER, RIGHT_SHOULDER], 1].mean()) < 0.8  # shoulders some 50 cm above them
    refined = landmarker.landmarks(frame_rgb(), box, refine=True)
    assert refined.presence > 0.5 and abs(refined.region.rotation) < 0.3  # upright: the refined region is barely turned


_ANY_BOX_LANDMARKER: list[BodyLandmarker] = []


def any_box_landmarker() -> BodyLandmarker:
    if not _ANY_BOX_LANDMARKER:
        _ANY_BOX_LANDMARKER.append(BodyLandmarker.load(BUNDLED_BLAZEPOSE))
    return _ANY_BOX_LANDMARKER[0]


@settings(max_examples=30, deadline=None)
@given(
    x=st.floats(-3000.0, 767.0),
    y=st.floats(-3000.0, 575.0),
    w=st.floats(1.0, 4 * 768.0),
    h=st.floats(1.0, 4 * 768.0),
    refine=st.booleans(),
)
def test_any_box_a_client_may_give_reads_finite_landmarks_at_a_fixed_cost(x: float, y: float, w: float, h: float, refine: bool) -> None:
    # What parse_boxes lets through: at least a pixel, at most 4× the long side, touching the frame.
    if x + w <= 0 or y + h <= 0:
        return
    frame = frame_rgb()
    found = any_box_landmarker().landmarks(frame, (x, y, w, h), refine=refine)
    assert found.image_xy.shape == (33, 2) and found.world.shape == (33, 3)
    assert np.all(np.isfinite(found.image_xy)) and np.all(np.isfinite(found.world))
    assert 0.0 <= found.presence <= 1.0 and 0.0 <= found.confidence <= 1.0
    assert found.theta_deg is None or 0.0 <= found.theta_deg < 360.0
    # The region is always cut to the model's 256 × 256, whatever the box: no box costs more.
    assert BodyLandmarker.input_tensor(frame, found.region).shape == (1, 256, 256, 3)


def test_the_mirror_index_swaps_each_side_with_the_other_and_is_its_own_inverse() -> None:
    order = mirror_index(39)
    assert order[LEFT_SHOULDER] == RIGHT_SHOULDER and order[RIGHT_HIP] == LEFT_HIP and order[NOSE] == NOSE
    assert [order[i] for i in order] == list(range(39)) and sorted(order) == list(range(39))
    assert order[33:] == [33, 34, 35, 36, 37, 38]  # the alignment landmarks have no side


def test_a_mirrored_pass_reads_the_flipped_frame_as_the_straight_pass_does(pets_dir: Path, video_path: Path) -> None:
    # The model seeing the region flipped, turned back, must be what it reads of the frame flipped
    # left-right, turned back: 360° − θ (orientation.md), left and right swapped, x mirrored.
    labels = pets.split_labels(pets.load_labels(pets_dir), "train")
    here = np.flatnonzero(labels.frame == FRAME)
    frame = frame_rgb()
    flipped_frame = np.ascontiguousarray(frame[:, ::-1])
    landmarker = BodyLandmarker.load(BUNDLED_BLAZEPOSE)
    for box in labels.box[here][:4]:
        x, y, w, h = box
        region = region_from_box(box)
        mirrored, _ = landmarker.run(frame, region, mirror=True)
        seen_flipped, _ = landmarker.run(flipped_frame, region_from_box((frame.shape[1] - x - w, y, w, h)))
        assert mirrored.theta_deg is not None and seen_flipped.theta_deg is not None
        assert abs(circular_difference_deg(mirrored.theta_deg, 360.0 - seen_flipped.theta_deg)) < 10.0
        flipped_back_x = frame.shape[1] - 1 - seen_flipped.image_xy[:, 0]
        # Not to the pixel: the model is not exactly symmetric, but a side swapped or x unmirrored is a box away.
        assert np.median(np.abs(mirrored.image_xy[mirror_index(33), 0] - flipped_back_x)) < 0.04 * h
        assert mirrored.confidence == pytest.approx(seen_flipped.confidence, abs=0.05)


def test_the_mirror_test_averages_both_readings_by_their_confidence() -> None:
    base = BodyLandmarks(region_from_box((0, 0, 10, 10)), np.zeros((33, 2)), np.zeros((33, 3)), np.ones(33), 1.0, 350.0, 0.8)
    other = BodyLandmarks(base.region, base.image_xy, base.world, base.visibility, 1.0, 10.0, 0.8)
    both = mirrored_mean(base, other)
    assert both.theta_deg is not None and abs(circular_difference_deg(both.theta_deg, 0.0)) < 1e-6 and both.confidence == 0.8
    leaning = mirrored_mean(base, BodyLandmarks(base.region, base.image_xy, base.world, base.visibility, 1.0, 50.0, 0.2))
    assert leaning.theta_deg is not None and abs(circular_difference_deg(leaning.theta_deg, 350.0)) < 15.0  # the surer one weighs more
    blind = BodyLandmarks(base.region, base.image_xy, base.world, base.visibility, 1.0, None, 0.0)
    assert mirrored_mean(base, blind).theta_deg == 350.0 and mirrored_mean(base, blind).confidence == pytest.approx(0.4)
    assert mirrored_mean(blind, blind) == blind
    assert mirrored_mean(blind, base).image_xy is blind.image_xy  # all but θ and confidence are the straight pass's
