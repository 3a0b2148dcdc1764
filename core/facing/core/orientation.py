"""Body-orientation maths in the project's one angle convention, ``docs/orientation.md``.

Pure numpy: the service, the planner, the labellers and the tests all read angles through
these functions, so there is exactly one place where a sign can be wrong.

θ is the yaw of the direction the torso faces, measured on the ground plane from the
direction person → camera, counter-clockwise seen from above (z up), in degrees [0, 360).
"""

from __future__ import annotations

from typing import Final

import numpy as np
from numpy.typing import ArrayLike, NDArray

NUM_CLASSES: Final = 8
CLASS_WIDTH_DEG: Final = 360.0 / NUM_CLASSES

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


def wrap_deg(angle_deg: ArrayLike) -> FloatArray:
    """Angles in degrees wrapped to [0, 360)."""
    wrapped = np.mod(np.asarray(angle_deg, dtype=np.float64), 360.0)
    # np.mod(-1e-17, 360) == 360.0 in floating point; fold that back onto 0.
    return np.where(wrapped >= 360.0, 0.0, wrapped)


def class_centres_deg() -> FloatArray:
    """Centre of each class: class k is centred on 45k degrees."""
    return np.arange(NUM_CLASSES, dtype=np.float64) * CLASS_WIDTH_DEG


def angle_to_class(theta_deg: ArrayLike) -> IntArray:
    """Class k covers θ in [45k − 22.5°, 45k + 22.5°) modulo 360."""
    shifted = wrap_deg(np.asarray(theta_deg, dtype=np.float64) + CLASS_WIDTH_DEG / 2.0)
    return (np.floor(shifted / CLASS_WIDTH_DEG).astype(np.int64)) % NUM_CLASSES


def class_to_angle(class_index: ArrayLike) -> FloatArray:
    """The centre angle of a class, in degrees."""
    return wrap_deg(np.asarray(class_index, dtype=np.float64) * CLASS_WIDTH_DEG)


def mirror_angle(theta_deg: ArrayLike) -> FloatArray:
    """A left–right flip of the crop maps θ to (360° − θ) mod 360."""
    return wrap_deg(-np.asarray(theta_deg, dtype=np.float64))


def mirror_class(class_index: ArrayLike) -> IntArray:
    """A left–right flip of the crop maps class k to (8 − k) mod 8."""
    return (NUM_CLASSES - np.asarray(class_index, dtype=np.int64)) % NUM_CLASSES


def circular_difference_deg(a_deg: ArrayLike, b_deg: ArrayLike) -> FloatArray:
    """Signed smallest difference a − b, in [−180, 180)."""
    diff = np.asarray(a_deg, dtype=np.float64) - np.asarray(b_deg, dtype=np.float64)
    return wrap_deg(diff + 180.0) - 180.0


def circular_mean_deg(angles_deg: ArrayLike, weights: ArrayLike | None = None, axis: int = -1) -> FloatArray:
    """Weighted circular mean along ``axis``, in [0, 360).

    With class probabilities as weights and class centres as angles this is the service's
    ``continuous_deg``: the direction of the probability-weighted sum of unit vectors.
    """
    radians = np.deg2rad(np.asarray(angles_deg, dtype=np.float64))
    w = np.ones_like(radians) if weights is None else np.asarray(weights, dtype=np.float64)
    sin_sum = np.sum(w * np.sin(radians), axis=axis)
    cos_sum = np.sum(w * np.cos(radians), axis=axis)
    return wrap_deg(np.rad2deg(np.arctan2(sin_sum, cos_sum)))


def angle_from_probabilities(probabilities: ArrayLike) -> FloatArray:
    """Continuous θ from class probabilities (..., 8): their circular mean over class centres."""
    p = np.asarray(probabilities, dtype=np.float64)
    if p.shape[-1] != NUM_CLASSES:
        raise ValueError(f"expected {NUM_CLASSES} class probabilities, got shape {p.shape}")
    return circular_mean_deg(np.broadcast_to(class_centres_deg(), p.shape), weights=p, axis=-1)


def pooled_probabilities(first: ArrayLike, second: ArrayLike, weight: float) -> FloatArray:
    """Two routes' class probabilities (..., 8) pooled log-linearly, ``second`` weighing ``weight``
    and ``first`` 1 − ``weight``: a product of experts, so a class either rules out stays out."""
    a = np.clip(np.asarray(first, dtype=np.float64), 1e-9, None)
    b = np.clip(np.asarray(second, dtype=np.float64), 1e-9, None)
    if not 0.0 <= weight <= 1.0:
        raise ValueError(f"the second route's weight must be within 0…1, got {weight}")
    log = (1.0 - weight) * np.log(a) + weight * np.log(b)
    pooled = np.exp(log - log.max(axis=-1, keepdims=True))
    out: FloatArray = pooled / pooled.sum(axis=-1, keepdims=True)
    return out


def signed_angle_deg(from_xy: ArrayLike, to_xy: ArrayLike) -> FloatArray:
    """Counter-clockwise angle from one ground-plane vector to another, in [0, 360)."""
    a = np.asarray(from_xy, dtype=np.float64)
    b = np.asarray(to_xy, dtype=np.float64)
    cross = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    dot = a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1]
    return wrap_deg(np.rad2deg(np.arctan2(cross, dot)))


def theta_from_facing(person_xy: ArrayLike, facing_xy: ArrayLike, camera_xy: ArrayLike) -> FloatArray:
    """θ of a person at ``person_xy`` whose torso faces ``facing_xy`` (a ground-plane vector)."""
    to_camera = np.asarray(camera_xy, dtype=np.float64) - np.asarray(person_xy, dtype=np.float64)
    return signed_angle_deg(to_camera, facing_xy)


def theta_from_walking(person_xy: ArrayLike, velocity_xy: ArrayLike, camera_xy: ArrayLike) -> FloatArray:
    """θ of a walking person, who faces where they walk (the PETS labelling rule)."""
    return theta_from_facing(person_xy, velocity_xy, camera_xy)


def torso_facing_vector(neck: ArrayLike, right_hip: ArrayLike, left_hip: ArrayLike) -> FloatArray:
    """f = (neck → right hip) × (neck → left hip): where the torso faces, in a z-up frame."""
    n = np.asarray(neck, dtype=np.float64)
    return np.cross(np.asarray(right_hip, dtype=np.float64) - n, np.asarray(left_hip, dtype=np.float64) - n)


def theta_from_joints(neck: ArrayLike, right_hip: ArrayLike, left_hip: ArrayLike, camera: ArrayLike) -> FloatArray:
    """The paper's label rule: θ from 3D joints and the camera centre, all in one z-up frame.

    Both the torso normal and person → camera are projected onto the ground plane (drop z);
    the person's ground position is taken at the neck.
    """
    facing = torso_facing_vector(neck, right_hip, left_hip)
    n = np.asarray(neck, dtype=np.float64)
    return theta_from_facing(n[..., :2], facing[..., :2], np.asarray(camera, dtype=np.float64)[..., :2])


def optical_to_z_up(points_optical: ArrayLike) -> FloatArray:
    """Camera optical frame (x right, y down, z forward) → z-up frame: (x, y, z) → (z, −x, −y)."""
    p = np.asarray(points_optical, dtype=np.float64)
    return np.stack([p[..., 2], -p[..., 0], -p[..., 1]], axis=-1)


# BlazePose's (MediaPipe Pose's) 33-landmark topology: the shoulders.
BLAZEPOSE_SHOULDERS: Final = (11, 12)  # left, right
BLAZEPOSE_HIPS: Final = (23, 24)  # left, right
# θ from world landmarks is taken with the camera straight in front of the person along the
# optical axis, as the model saw them: 10 m along −z (optical) from the hips, in the z-up frame.
CAMERA_AHEAD_Z_UP: Final = np.array([-10.0, 0.0, 0.0])


def shoulder_theta(world_optical: ArrayLike, pair: tuple[int, int] = BLAZEPOSE_SHOULDERS) -> float | None:
    """θ in degrees, [0, 360), from 33 BlazePose world landmarks in the camera's optical axes
    (x right, y down, z away): the ground-plane normal of the shoulder line (or of another
    left/right ``pair``, such as ``BLAZEPOSE_HIPS``), with the camera straight in front
    (``CAMERA_AHEAD_Z_UP``); None where the two coincide on the ground plane."""
    left, right = pair
    z_up = optical_to_z_up(world_optical)
    across = z_up[right] - z_up[left]
    if float(np.hypot(across[0], across[1])) < 1e-3:
        return None
    # up × (left → right shoulder) points where the chest faces (z up, right-handed).
    facing = np.cross(np.array([0.0, 0.0, 1.0]), across)
    shoulders = (z_up[left] + z_up[right]) / 2
    return float(theta_from_facing(shoulders[:2], facing[:2], CAMERA_AHEAD_Z_UP[:2]))
