from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from facing.core.config import ModelConfig
from facing.model.loaders import folder_class, load_class_folders, load_manifest


def write_image(path: Path, shape: tuple[int, int] = (80, 40), value: int = 100) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    image = np.full((*shape, 3), value, dtype=np.uint8)
    image[:, : shape[1] // 2] = 255 - value  # a left-right structure, to see mirroring
    cv2.imwrite(str(path), image)


def test_class_folders_by_index_or_degrees(tmp_path: Path) -> None:
    write_image(tmp_path / "0" / "a.png")
    write_image(tmp_path / "090" / "b.jpg")
    write_image(tmp_path / "090" / "c.png")
    crops = load_class_folders(tmp_path, ModelConfig())
    assert crops.images.shape == (3, 32, 32, 3)
    assert crops.labels.tolist() == [0, 2, 2] and crops.theta_deg.tolist() == [0.0, 90.0, 90.0]


@pytest.mark.parametrize("name", ["8", "100", "left", "360"])
def test_bad_class_folders_are_refused(name: str) -> None:
    with pytest.raises(ValueError):
        folder_class(name)


def test_manifest_with_angles_classes_and_boxes(tmp_path: Path) -> None:
    write_image(tmp_path / "img" / "frame.png", shape=(200, 300))
    write_image(tmp_path / "img" / "crop.png")
    (tmp_path / "m.csv").write_text(
        "path,angle_deg,class,x,y,w,h\nimg/frame.png,100,,10,20,30,90\nimg/crop.png,,7,,,,\nimg/crop.png,-45,,,,,\n"
    )
    crops = load_manifest(tmp_path / "m.csv", ModelConfig())
    assert crops.labels.tolist() == [2, 7, 7]
    np.testing.assert_allclose(crops.theta_deg, [100.0, 315.0, 315.0])


def test_manifests_without_labels_are_refused(tmp_path: Path) -> None:
    (tmp_path / "m.csv").write_text("path,weight\na.png,3\n")
    with pytest.raises(ValueError, match="angle_deg"):
        load_manifest(tmp_path / "m.csv", ModelConfig())


def test_mot_tracks_with_a_camera_position_give_walking_labels(tmp_path: Path) -> None:
    from facing.model.loaders import load_mot_labels

    # One person walking along −y at 1 m/s, 10 m in front of a camera at the origin looking
    # along +x: across the view to the image-right, so θ = 90°.
    rows = [f"{f},5,{100 + f},50,20,60,1,10.0,{-f / 7.0:.4f},0" for f in range(1, 15)]
    (tmp_path / "gt.txt").write_text("\n".join(rows) + "\n")
    labels = load_mot_labels(tmp_path / "gt.txt", camera_xy=(0.0, 0.0), fps=7.0)
    # The first and last samples have no window spanning 4 frames, so they stay unlabelled.
    assert labels.frame.tolist() == list(range(2, 14)) and set(labels.label.tolist()) == {2}
    assert len(load_mot_labels(tmp_path / "gt.txt", camera_xy=(0.0, 0.0), excluded=frozenset({5}))) == 0
    with pytest.raises(ValueError, match="not both"):
        load_mot_labels(tmp_path / "gt.txt")


def test_pets_is_one_case_of_the_mot_loader(pets_dir: Path) -> None:
    from facing.model import pets
    from facing.model.loaders import load_mot_labels

    generic = load_mot_labels(pets_dir / "gt.txt", calibration=pets_dir / "calibration_View_001.xml", excluded=pets.RESERVED_PERSONS)
    np.testing.assert_array_equal(generic.label, pets.load_labels(pets_dir).label)


def test_joint_manifests_follow_the_papers_rule(tmp_path: Path) -> None:
    from facing.model.loaders import load_joint_manifest

    write_image(tmp_path / "p.png")
    header = "path,neck_x,neck_y,neck_z,right_hip_x,right_hip_y,right_hip_z,left_hip_x,left_hip_y,left_hip_z"
    # Optical frame: a person 4 m ahead facing the camera (−z); their right hip is at image-left (−x).
    facing_camera = "p.png,0,-0.5,4,-0.15,0.05,4,0.15,0.05,4"
    # Facing image-right (+x): the right hip is nearer the camera (−z).
    facing_right = "p.png,0,-0.5,4,0,0.05,3.85,0,0.05,4.15"
    (tmp_path / "joints.csv").write_text(f"{header}\n{facing_camera}\n{facing_right}\n")
    crops = load_joint_manifest(tmp_path / "joints.csv", ModelConfig())
    np.testing.assert_allclose(crops.theta_deg, [0.0, 90.0], atol=1e-6)
    assert crops.labels.tolist() == [0, 2]


def test_training_data_is_told_apart_by_its_shape(tmp_path: Path) -> None:
    """``facing train --data``: class folders, an angle manifest or a joint manifest, each to its loader."""
    from facing.model.loaders import load_user_crops

    write_image(tmp_path / "folders" / "045" / "a.png")
    assert load_user_crops(tmp_path / "folders", ModelConfig()).labels.tolist() == [1]
    write_image(tmp_path / "p.png")
    (tmp_path / "angles.csv").write_text("path,angle_deg\np.png,180\n")
    assert load_user_crops(tmp_path / "angles.csv", ModelConfig()).labels.tolist() == [4]
    header = "path,neck_x,neck_y,neck_z,right_hip_x,right_hip_y,right_hip_z,left_hip_x,left_hip_y,left_hip_z"
    (tmp_path / "joints.csv").write_text(f"{header}\np.png,0,-0.5,4,-0.15,0.05,4,0.15,0.05,4\n")
    assert load_user_crops(tmp_path / "joints.csv", ModelConfig()).labels.tolist() == [0]
    (tmp_path / "notes.txt").write_text("hello")
    with pytest.raises(ValueError, match="class folders or a CSV manifest"):
        load_user_crops(tmp_path / "notes.txt", ModelConfig())
