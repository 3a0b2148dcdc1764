from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from model.config import ModelConfig
from model.loaders import folder_class, load_class_folders, load_manifest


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
