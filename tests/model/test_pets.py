"""The PETS09-S2L1 loader: labels by walking direction, split by person, counts as the README's."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import pytest

from facing.core.orientation import angle_to_class
from facing.model import pets

# The dataset README's reference labelling, classes 0°, 45°, … 315°.
README_COUNTS = {
    "train": np.array([193, 399, 99, 222, 143, 873, 118, 17]),
    "val": np.array([154, 109, 20, 108, 99, 115, 50, 26]),
}


@pytest.fixture(scope="module")
def labels(pets_dir: Path) -> pets.Labels:
    return pets.load_labels(pets_dir)


def test_camera_centre_is_where_the_readme_says(pets_dir: Path) -> None:
    centre = pets.load_camera_centre(pets_dir / "calibration_View_001.xml")
    np.testing.assert_allclose(centre, [-28.9, -19.5, 7.1], atol=0.1)


@pytest.mark.parametrize("split", ["train", "val"])
def test_class_counts_match_the_readme_within_a_few_percent(labels: pets.Labels, split: pets.Split) -> None:
    counts = pets.split_labels(labels, split).class_counts()
    expected = README_COUNTS[split]
    assert abs(int(counts.sum()) - int(expected.sum())) <= 0.03 * expected.sum()
    # Each class within 3 % of the split's size: a sign or frame error moves whole classes.
    assert np.all(np.abs(counts - expected) <= 0.03 * expected.sum()), (counts, expected)


def test_reserved_persons_never_get_labels(labels: pets.Labels) -> None:
    assert not set(np.unique(labels.person)) & pets.RESERVED_PERSONS


def test_splits_are_disjoint_by_person(labels: pets.Labels) -> None:
    train = set(np.unique(pets.split_labels(labels, "train").person))
    val = set(np.unique(pets.split_labels(labels, "val").person))
    assert train <= set(pets.TRAIN_PERSONS) and val <= set(pets.VAL_PERSONS)
    assert not train & val


def test_labels_are_classes_of_their_angles(labels: pets.Labels) -> None:
    np.testing.assert_array_equal(labels.label, angle_to_class(labels.theta_deg))
    assert np.all(labels.speed_mps > pets.MIN_WALKING_SPEED_MPS)


def test_people_moving_right_in_the_image_are_labelled_about_90_degrees(labels: pets.Labels, pets_dir: Path) -> None:
    """Real-data check of the sign: boxes that move clearly rightwards in the image, barely
    up or down, belong to people walking across the view to the right (θ ≈ 90°)."""
    gt = pets.load_ground_truth(pets_dir / "gt.txt")
    rightward = []
    for person, frame, theta in zip(labels.person, labels.frame, labels.theta_deg):
        rows = np.flatnonzero((gt.person == person) & (np.abs(gt.frame - frame) <= 3))
        rows = rows[np.argsort(gt.frame[rows])]
        if len(rows) < 2:
            continue
        centres = gt.box[rows, :2] + gt.box[rows, 2:] / 2
        dx, dy = (centres[-1] - centres[0]) / (gt.frame[rows[-1]] - gt.frame[rows[0]])
        if dx > 2.0 and abs(dy) < 0.3 * dx:
            rightward.append(theta)
    assert len(rightward) > 50
    # Across the view to the right is class 2 (90°) give or take one class for the camera's
    # perspective; never the left side (270°).
    classes = angle_to_class(np.asarray(rightward))
    assert np.mean(np.isin(classes, [1, 2, 3])) > 0.9


def test_reading_frames_follows_the_readme_numbering(video_path: Path) -> None:
    digest = hashlib.sha256(video_path.read_bytes()).hexdigest()
    assert digest == pets.VIDEO_SHA256
    frames = pets.read_frames(video_path, {1, 795})
    assert frames[1].shape == (576, 768, 3) and frames[795].shape == (576, 768, 3)
    with pytest.raises(ValueError, match="frames missing"):
        pets.read_frames(video_path, {796})
