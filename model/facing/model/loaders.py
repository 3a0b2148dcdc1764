"""Loaders for people crops the users bring: class folders and CSV manifests.

Both give a ``CropSet`` cut by the model config's crop policy, so the net sees user data
exactly as it sees the service's detector crops. (PETS09-S2L1 lives in ``model.pets``;
synthetic sets in ``model.synth.generate``; the paper's 3D-joint rule in
``facing.core.orientation.theta_from_joints``.)

- Class folders: ``ROOT/<k>/*.png|jpg`` with k in 0…7, or ``ROOT/<degrees>/…`` with the class
  centre in degrees (``000``, ``045``, … ``315``). Each image is one person crop.
- CSV manifest: columns ``path`` and ``angle_deg`` or ``class``; optional ``x, y, w, h`` cut a
  person box out of a bigger image. Paths are relative to the manifest's folder.
- Joint manifest (Human3.6M style): images with neck and hip positions, labelled by the paper's rule.
- MOTChallenge tracks with ground-plane positions: labels by walking direction.

``facing train --data PATH`` trains on the first three (``load_user_crops`` tells them apart).
"""

from __future__ import annotations

import csv
from pathlib import Path

import cv2
import numpy as np
from numpy.typing import NDArray

from facing.core.config import ModelConfig
from facing.core.crop import cut_crop, cut_whole
from facing.core.orientation import angle_to_class, class_to_angle, optical_to_z_up, theta_from_joints
from facing.model.dataset import CropSet
from facing.model.pets import Labels, load_camera_centre, load_ground_truth, walking_labels

IMAGE_SUFFIXES = {".png", ".jpg", ".jpeg"}


def read_rgb(path: Path) -> NDArray[np.uint8]:
    bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if bgr is None:
        raise ValueError(f"{path}: not a readable image")
    return np.asarray(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), dtype=np.uint8)


def folder_class(name: str) -> int:
    if not name.isdigit():
        raise ValueError(f"class folder {name!r} must be a class 0…7 or a centre in degrees (000, 045, …)")
    value = int(name)
    if 0 <= value <= 7 and len(name) == 1:
        return value
    if value % 45 == 0 and value < 360:
        return value // 45
    raise ValueError(f"class folder {name!r} is neither a class 0…7 nor a multiple of 45 below 360")


def load_class_folders(root: Path, config: ModelConfig) -> CropSet:
    """Every image under ``root/<class>/``; θ is the class centre (the label has no finer angle)."""
    images, labels = [], []
    for folder in sorted(p for p in root.iterdir() if p.is_dir()):
        k = folder_class(folder.name)
        for path in sorted(folder.iterdir()):
            if path.suffix.lower() in IMAGE_SUFFIXES:
                image = read_rgb(path)
                images.append(cut_whole(image, config))
                labels.append(k)
    if not images:
        raise ValueError(f"{root}: no images in class folders")
    label_array = np.asarray(labels, dtype=np.int64)
    return CropSet(np.stack(images), label_array, class_to_angle(label_array))


def load_manifest(path: Path, config: ModelConfig) -> CropSet:
    """Rows of a CSV manifest: an image, its angle or class, optionally a person box in it."""
    images, thetas = [], []
    with open(path, newline="") as handle:
        reader = csv.DictReader(handle)
        columns = set(reader.fieldnames or [])
        if "path" not in columns or not columns & {"angle_deg", "class"}:
            raise ValueError(f"{path}: needs a 'path' column and an 'angle_deg' or 'class' column, has {sorted(columns)}")
        has_box = {"x", "y", "w", "h"} <= columns
        for line, row in enumerate(reader, start=2):
            image = read_rgb(path.parent / row["path"])
            given = row.get("angle_deg", "")
            theta = float(given) if given != "" else float(class_to_angle(int(row["class"])))
            if has_box and row["w"] != "":
                box = tuple(float(row[k]) for k in ("x", "y", "w", "h"))
                crop = cut_crop(image, box, config)  # type: ignore[arg-type]
            else:
                crop = cut_whole(image, config)
            if not np.isfinite(theta):
                raise ValueError(f"{path}:{line}: angle {row.get('angle_deg')!r} is not a number")
            images.append(crop)
            thetas.append(theta)
    if not images:
        raise ValueError(f"{path}: no rows")
    theta_array = np.mod(np.asarray(thetas, dtype=np.float64), 360.0)
    return CropSet(np.stack(images), angle_to_class(theta_array), theta_array)


def load_mot_labels(
    gt_path: Path,
    camera_xy: tuple[float, float] | None = None,
    calibration: Path | None = None,
    fps: float = 7.0,
    excluded: frozenset[int] = frozenset(),
) -> Labels:
    """Walking-direction labels from MOTChallenge-style tracks (``frame,id,x,y,w,h,conf,world_x,world_y,…``
    with world positions in metres) and the camera's ground position: given directly, or as the
    centre of a Tsai calibration XML (PETS's format). PETS09-S2L1 is ``model.pets.load_labels``."""
    if (camera_xy is None) == (calibration is None):
        raise ValueError("give the camera's ground position or a calibration file, not both or neither")
    centre = np.asarray(camera_xy, dtype=np.float64) if camera_xy is not None else load_camera_centre(calibration)[:2]  # type: ignore[arg-type]
    return walking_labels(load_ground_truth(gt_path), centre, fps=fps, excluded=excluded)


JOINTS = ("neck", "right_hip", "left_hip")


def load_joint_manifest(path: Path, config: ModelConfig) -> CropSet:
    """Human3.6M-style labels by the paper's rule: a CSV of images (``path``, optional person box
    ``x, y, w, h``) and 3D joints ``neck_x … left_hip_z`` in the camera's optical frame (x right,
    y down, z forward), or in any z-up frame with the camera centre as ``camera_x, camera_y, camera_z``."""
    images, thetas = [], []
    with open(path, newline="") as handle:
        reader = csv.DictReader(handle)
        columns = set(reader.fieldnames or [])
        needed = {f"{j}_{a}" for j in JOINTS for a in "xyz"} | {"path"}
        if not needed <= columns:
            raise ValueError(f"{path}: missing columns {sorted(needed - columns)}")
        z_up = {"camera_x", "camera_y", "camera_z"} <= columns
        has_box = {"x", "y", "w", "h"} <= columns
        for row in reader:
            joints = np.array([[float(row[f"{j}_{a}"]) for a in "xyz"] for j in JOINTS])
            if z_up:
                camera = np.array([float(row[f"camera_{a}"]) for a in "xyz"])
            else:
                joints, camera = optical_to_z_up(joints), np.zeros(3)
            thetas.append(float(theta_from_joints(joints[0], joints[1], joints[2], camera)))
            image = read_rgb(path.parent / row["path"])
            if has_box and row["w"] != "":
                images.append(cut_crop(image, tuple(float(row[k]) for k in ("x", "y", "w", "h")), config))  # type: ignore[arg-type]
            else:
                images.append(cut_whole(image, config))
    if not images:
        raise ValueError(f"{path}: no rows")
    theta_array = np.asarray(thetas, dtype=np.float64)
    return CropSet(np.stack(images), angle_to_class(theta_array), theta_array)


def load_user_crops(path: Path, config: ModelConfig) -> CropSet:
    """The crops ``facing train --data`` takes: a folder of class folders, or a CSV manifest of
    angles or classes, or of 3D joints (told apart by its ``neck_x`` column)."""
    if path.is_dir():
        return load_class_folders(path, config)
    if path.suffix.lower() != ".csv" or not path.is_file():
        raise ValueError(f"{path}: give a folder of class folders or a CSV manifest")
    with open(path, newline="") as handle:
        header = next(csv.reader(handle), [])
    return load_joint_manifest(path, config) if "neck_x" in header else load_manifest(path, config)
