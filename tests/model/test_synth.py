"""Synthetic people: the label convention, the renderer, determinism."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from facing.core.orientation import circular_difference_deg
from facing.model.synth.camera import Camera, sample_camera


def camera_at(theta_deg: float, distance: float = 4.0, elevation_deg: float = 10.0) -> Camera:
    # The person faces −y; θ is measured from person → camera to the facing, counter-clockwise,
    # so a camera at azimuth −90° − θ (from +x) sees the person at θ.
    azimuth = np.deg2rad(-90.0 - theta_deg)
    eye = np.array([distance * np.cos(azimuth), distance * np.sin(azimuth), 0.9 + distance * np.tan(np.deg2rad(elevation_deg))])
    return Camera(eye=eye, target=np.array([0.0, 0.0, 0.9]), fov_y_deg=30.0, roll_deg=0.0, width=128, height=192)


@pytest.mark.parametrize("theta", [0.0, 45.0, 90.0, 180.0, 270.0, 333.0])
def test_the_camera_label_is_the_convention(theta: float) -> None:
    assert abs(float(circular_difference_deg(camera_at(theta).theta_deg, theta))) < 1e-6


def test_a_person_at_90_degrees_faces_image_right() -> None:
    """Toes (front, −y) project right of the heels, and the right hip (−x) is nearer the camera."""
    camera = camera_at(90.0)
    toes, heels = camera.project(np.array([[0.0, -0.2, 0.05], [0.0, 0.1, 0.05]]))
    assert toes[0] > heels[0] + 5
    right_hip, left_hip = np.array([-0.1, 0.0, 0.9]), np.array([0.1, 0.0, 0.9])
    assert np.linalg.norm(camera.eye - right_hip) < np.linalg.norm(camera.eye - left_hip)


def test_a_person_at_0_degrees_shows_their_right_side_on_image_left() -> None:
    camera = camera_at(0.0)
    right_hand, left_hand = camera.project(np.array([[-0.3, 0.0, 0.9], [0.3, 0.0, 0.9]]))
    assert right_hand[0] < left_hand[0]  # facing the camera, their right is on our left


def test_projection_puts_up_at_the_top_of_the_image() -> None:
    head, feet = camera_at(0.0).project(np.array([[0.0, 0.0, 1.7], [0.0, 0.0, 0.0]]))
    assert head[1] < feet[1]


def test_sampled_cameras_cover_the_circle_and_frame_the_person() -> None:
    rng = np.random.default_rng(0)
    cameras = [sample_camera(rng, 1.7, 128, 192) for _ in range(400)]
    thetas = np.array([c.theta_deg for c in cameras])
    assert np.all(np.bincount((thetas // 45).astype(int), minlength=8) > 25)
    for camera in cameras[:50]:
        head, feet = camera.project(np.array([[0.0, 0.0, 1.7], [0.0, 0.0, 0.0]]))
        assert 0 <= head[1] < feet[1] <= 192


@pytest.mark.slow
def test_generated_people_are_deterministic_and_rendered(tmp_path: Path) -> None:
    from facing.core.config import ModelConfig
    from facing.model.synth.generate import contact_sheets, generate

    config = ModelConfig()
    first, poses = generate(20, seed=3, config=config, workers=1)
    second, _ = generate(20, seed=3, config=config, workers=1)
    np.testing.assert_array_equal(first.images, second.images)
    np.testing.assert_allclose(first.theta_deg, second.theta_deg)
    assert first.images.shape == (20, 32, 32, 3) and len(poses) == 20
    # A person, not an empty frame: the crop's centre column differs from its border.
    centre = first.images[:, 8:24, 12:20].astype(float).mean(axis=(1, 2, 3))
    assert np.std(first.images.reshape(20, -1), axis=1).min() > 5 and np.isfinite(centre).all()
    contact_sheets(first, tmp_path)
    assert len(list(tmp_path.glob("class*.png"))) == 8


@pytest.mark.slow
@pytest.mark.parametrize("style_name", ["first", "natural"])
def test_natural_people_stand_with_their_feet_about_hip_width_apart(style_name: str) -> None:
    """The rest body's legs splay (feet 34 cm apart under hips 20 cm apart); people do not stand
    or walk like that, and HOG, trained on real people, misses the inverted V. The first style
    keeps the splay, so the bundled model's data set can be made again."""
    from facing.model.synth.body import body_model
    from facing.model.synth.generate import sample_phenotypes
    from facing.model.synth.poses import sample_pose
    from facing.model.synth.style import STYLES

    body = body_model()
    rng = np.random.default_rng(0)
    ratios = []
    while len(ratios) < 6:
        name, pose = sample_pose(rng, STYLES[style_name])
        if name == "sitting":
            continue
        heads = body.pose(sample_phenotypes(rng, body.phenotype_labels)[None], [pose]).bone_heads[0]
        feet_apart = abs(heads[body.bone_index["foot.L"], 0] - heads[body.bone_index["foot.R"], 0])
        hips_apart = abs(heads[body.bone_index["upperleg01.L"], 0] - heads[body.bone_index["upperleg01.R"], 0])
        ratios.append(feet_apart / hips_apart)
    if style_name == "natural":
        assert all(0.4 < r < 1.3 for r in ratios), ratios
    else:
        assert all(r > 1.5 for r in ratios), ratios
