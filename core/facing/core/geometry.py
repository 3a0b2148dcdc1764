"""Camera geometry: where on the floor a person stands, from their box and the camera model.

Frames follow ROS REP-103: the robot's base frame has x forward, y left, z up, metres and
radians; the floor is the plane z = 0. The camera centre sits at (``x_m``, ``y_m``, ``height_m``)
in the base frame. Its *level frame* (x forward, y left, z up, as the camera_link of a ROS
robot) is turned from the base frame by the ZYX Euler angles ``yaw_rad``, ``pitch_rad`` and
``roll_rad``: R_base_level = Rz(yaw) · Ry(pitch) · Rx(roll), so a positive pitch looks down, a
positive yaw looks left and a positive roll puts the image's right side down. The image's
optical frame (x right, y down, z forward) is the level frame with its axes renamed. A pixel's
ray goes optical → level → base, after the lens distortion (OpenCV / ROS plumb_bob or
rational_polynomial coefficients) is undone. A box's bottom centre is the person's foot point.

Left at their defaults (no roll, yaw, offset or distortion), the new parts are skipped rather
than applied as identities, so that every answer is the same float for float as the pitch-only
model's was: a rotation by 0 or an offset of 0 could still flip the sign of a zero.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray
from pydantic import BaseModel, Field, field_validator
from scipy.spatial.transform import Rotation

from facing.core.orientation import wrap_deg

DISTORTION_LENGTHS = (0, 4, 5, 8)  # k1, k2, p1, p2 [, k3 [, k4, k5, k6]]: what cv2 and ROS's CameraInfo.D take
# Undistortion is a fixed-point iteration in cv2; its default (5 rounds) leaves a corner pixel of
# a barrel lens (k1 ≈ −0.3) a quarter to half a pixel off, which would break ground_point ∘
# project_ground. These stop when the point redistorts to within 1e-9 px of the pixel.
UNDISTORT_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 200, 1e-9)
# optical (x right, y down, z forward) → level (x forward, y left, z up)
LEVEL_FROM_OPTICAL = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


def _is_zero(value: float) -> bool:
    return value == 0.0


def _is_empty(value: list[float]) -> bool:
    return not value


# The pose and lens fields are left out of a dump where they are at their defaults, so that a
# pitch-only camera is written back (the stream's config acknowledgement, records) byte for byte
# as before those fields existed.
class CameraModel(BaseModel):
    """Pinhole intrinsics in pixels, the lens's distortion, and the camera's pose on the robot; the
    pose and lens fields are written out only where they are not at their defaults."""

    fx: float = Field(gt=0, description="focal length along x, pixels")
    fy: float = Field(gt=0, description="focal length along y, pixels")
    cx: float = Field(description="principal point x, pixels")
    cy: float = Field(description="principal point y, pixels")
    height_m: float = Field(gt=0, le=50, description="camera centre above the floor, metres")
    pitch_rad: float = Field(0.0, ge=-math.pi / 2, le=math.pi / 2, description="downward tilt, radians (positive looks down)")
    roll_rad: float = Field(
        0.0,
        ge=-math.pi,
        le=math.pi,
        description="roll about the forward axis, radians (positive: the image's right side down)",
        exclude_if=_is_zero,
    )
    yaw_rad: float = Field(
        0.0,
        ge=-math.pi,
        le=math.pi,
        description="heading in the base frame, radians (positive looks left, counter-clockwise from above)",
        exclude_if=_is_zero,
    )
    x_m: float = Field(
        0.0, ge=-50, le=50, description="camera centre ahead of the base frame's origin (its x), metres", exclude_if=_is_zero
    )
    y_m: float = Field(0.0, ge=-50, le=50, description="camera centre left of the base frame's origin (its y), metres", exclude_if=_is_zero)
    distortion: list[float] = Field(
        [],
        description="lens distortion in OpenCV / ROS order k1, k2, p1, p2[, k3[, k4, k5, k6]] (plumb_bob or rational_polynomial): "
        "0, 4, 5 or 8 numbers; empty: none",
        exclude_if=_is_empty,
    )

    @field_validator("distortion")
    @classmethod
    def _distortion_is_opencvs(cls, value: list[float]) -> list[float]:
        """cv2 and CameraInfo take exactly these lengths; any other is a mistake worth saying, not guessing."""
        if len(value) not in DISTORTION_LENGTHS:
            raise ValueError(f"distortion must have 0, 4, 5 or 8 coefficients (k1, k2, p1, p2[, k3[, k4, k5, k6]]), not {len(value)}")
        if not all(math.isfinite(k) for k in value):
            raise ValueError("distortion coefficients must be finite")
        return value


def camera_rotation(camera: CameraModel) -> NDArray[np.float64]:
    """R_base_level = Rz(yaw) · Ry(pitch) · Rx(roll): the camera's level frame (x forward, y left,
    z up) in the base frame; its columns are the camera's forward, left and up."""
    return np.asarray(Rotation.from_euler("ZYX", [camera.yaw_rad, camera.pitch_rad, camera.roll_rad]).as_matrix(), dtype=np.float64)


def _pitch_matrix(camera: CameraModel) -> NDArray[np.float64]:
    c, s = math.cos(camera.pitch_rad), math.sin(camera.pitch_rad)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])  # about +y: positive tips forward down


def _turned(camera: CameraModel) -> bool:
    """Whether the camera rolls or yaws: else the pitch alone turns it, with the pitch-only model's exact operations."""
    return camera.roll_rad != 0.0 or camera.yaw_rad != 0.0


def _camera_matrix(camera: CameraModel) -> NDArray[np.float64]:
    return np.array([[camera.fx, 0.0, camera.cx], [0.0, camera.fy, camera.cy], [0.0, 0.0, 1.0]])


def _distorted(camera: CameraModel) -> bool:
    return any(k != 0.0 for k in camera.distortion)


def normalised(camera: CameraModel, u: float, v: float) -> tuple[float, float]:
    """Pixel (u, v) on the ideal (undistorted) image plane at z = 1 of the optical frame. Where the
    distortion has no inverse (beyond the radius where its curve folds back, which a calibration
    leaves outside the image), cv2 answers the pixel as if undistorted; ``ground_point`` checks."""
    if not _distorted(camera):
        return (u - camera.cx) / camera.fx, (v - camera.cy) / camera.fy
    pixel = np.array([[[u, v]]], dtype=np.float64)
    ideal = cv2.undistortPointsIter(pixel, _camera_matrix(camera), np.array(camera.distortion), np.eye(3), np.eye(3), UNDISTORT_CRITERIA)
    return float(ideal[0, 0, 0]), float(ideal[0, 0, 1])


def _distort(camera: CameraModel, optical: NDArray[np.float64]) -> tuple[float, float]:
    """The pixel of a point in the optical frame, through the lens's distortion."""
    pixels, _ = cv2.projectPoints(optical.reshape(1, 1, 3), np.zeros(3), np.zeros(3), _camera_matrix(camera), np.array(camera.distortion))
    return float(pixels[0, 0, 0]), float(pixels[0, 0, 1])


def _ray(camera: CameraModel, a: float, b: float) -> NDArray[np.float64]:
    optical = np.array([a, b, 1.0])
    level = np.array([optical[2], -optical[0], -optical[1]])  # optical (x right, y down, z forward) → z up
    rotation = camera_rotation(camera) if _turned(camera) else _pitch_matrix(camera)
    return np.asarray(rotation @ level, dtype=np.float64)


def pixel_ray(camera: CameraModel, u: float, v: float) -> NDArray[np.float64]:
    """The ray through pixel (u, v) in the base frame (x forward, y left, z up), from the camera centre."""
    return _ray(camera, *normalised(camera, u, v))


def ground_point(camera: CameraModel, u: float, v: float) -> tuple[float, float] | None:
    """Where the ray through (u, v) from the camera centre meets the floor (base frame), or None at
    or above the horizon, or where the lens's distortion has no inverse (``normalised``): a floor
    point that does not project back onto the pixel (within 1e-6 px) would be a wrong one."""
    a, b = normalised(camera, u, v)
    if _distorted(camera) and math.dist(_distort(camera, np.array([a, b, 1.0])), (u, v)) > 1e-6:
        return None
    ray = _ray(camera, a, b)
    if ray[2] >= -1e-9:
        return None
    t = camera.height_m / -ray[2]
    x, y = float(t * ray[0]), float(t * ray[1])
    if camera.x_m != 0.0 or camera.y_m != 0.0:
        x, y = x + camera.x_m, y + camera.y_m
    return x, y


def project_ground(camera: CameraModel, x: float, y: float) -> tuple[float, float]:
    """The pixel of floor point (x, y) (base frame), lens distortion included: the inverse of
    ``ground_point``."""
    base = np.array([x - camera.x_m, y - camera.y_m, -camera.height_m])
    if _turned(camera):
        level = camera_rotation(camera).T @ base
    else:
        c, s = math.cos(camera.pitch_rad), math.sin(camera.pitch_rad)
        level = np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]]) @ base  # undo the pitch
    optical = np.array([-level[1], -level[2], level[0]])
    if _distorted(camera):
        return _distort(camera, optical)
    return float(camera.fx * optical[0] / optical[2] + camera.cx), float(camera.fy * optical[1] / optical[2] + camera.cy)


def _clip(angle: float, limit: float) -> float:
    """An Euler angle into the model's bounds: scipy's may pass them by a rounding error."""
    return max(-limit, min(limit, angle))


def camera_model_from_pose(
    fx: float,
    fy: float,
    cx: float,
    cy: float,
    rotation_base_optical: ArrayLike,
    translation_base_optical: ArrayLike,
    distortion: Sequence[float] = (),
) -> CameraModel:
    """The camera model of an optical frame posed in the base frame, as tf2 gives
    base_frame ← camera_optical_frame (the rotation's columns are the optical x, y, z in the base
    frame; the translation is the camera centre), with CameraInfo's K and D.

    The level frame is the optical one with its axes renamed (the ROS optical rotation
    (-0.5, 0.5, -0.5, 0.5) x, y, z, w is level ← optical), and its ZYX Euler angles are the yaw,
    pitch and roll. ZYX keeps the pitch within [-π/2, π/2] (a camera tipped back past straight up
    reads as yawed by π and rolled by π, the same rotation), so only rounding can put it out of
    range. Looking straight down, yaw and roll turn about one axis and scipy's split of them
    (it warns of gimbal lock) is as good as any: the model's rotation is the same.

    Raises ``ValueError`` for a camera at or below the floor, a rotation that is not one, or a
    pose the model's bounds refuse (pydantic's ``ValidationError`` is a ``ValueError``)."""
    rotation = np.asarray(rotation_base_optical, dtype=np.float64)
    translation = np.asarray(translation_base_optical, dtype=np.float64)
    if rotation.shape != (3, 3) or translation.shape != (3,):
        raise ValueError(f"the rotation must be 3 × 3 and the translation 3 long, not {rotation.shape} and {translation.shape}")
    if not (np.isfinite(rotation).all() and np.isfinite(translation).all()):
        raise ValueError("the camera's pose must be finite")
    if not np.allclose(rotation @ rotation.T, np.eye(3), atol=1e-6) or np.linalg.det(rotation) <= 0:
        raise ValueError("rotation_base_optical is not a rotation (orthonormal, determinant +1)")
    x, y, z = (float(v) for v in translation)
    if not z > 0:
        raise ValueError(f"the camera is at or below the floor: its optical frame is {z:g} m above the base frame's z = 0")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # gimbal lock: see the docstring
        yaw, pitch, roll = (float(a) for a in Rotation.from_matrix(rotation @ LEVEL_FROM_OPTICAL.T).as_euler("ZYX"))
    if abs(pitch) > math.pi / 2 + 1e-9:
        raise ValueError(f"the camera's pitch {pitch:g} rad is past straight up or down")
    return CameraModel(
        fx=fx,
        fy=fy,
        cx=cx,
        cy=cy,
        height_m=z,
        pitch_rad=_clip(pitch, math.pi / 2),
        roll_rad=_clip(roll, math.pi),
        yaw_rad=_clip(yaw, math.pi),
        x_m=x,
        y_m=y,
        distortion=[float(k) for k in distortion],
    )


@dataclass(frozen=True)
class FloorPosition:
    """A person on the floor in the robot's base frame (REP-103: x forward, y left)."""

    x: float
    y: float
    range_m: float  # from the base frame's origin
    facing_yaw: float  # where the person faces, radians counter-clockwise from +x, in (−π, π]


def bearing_to_camera(camera: CameraModel, x: float, y: float) -> float:
    """The bearing (radians, base frame) from floor point (x, y) to the camera's floor point
    (``x_m``, ``y_m``): the direction θ is measured from (orientation.md). Written as −(p − c) so
    that with the camera at the origin it is atan2(−y, −x) exactly, signed zeros and all."""
    return math.atan2(-(y - camera.y_m), -(x - camera.x_m))


def person_position(camera: CameraModel, box: tuple[float, float, float, float], theta_deg: float) -> FloorPosition | None:
    """A person's floor position, range and facing yaw in the base frame, from their box's foot
    point and their θ (orientation.md: the facing yaw is the bearing from person to camera plus θ)."""
    x, y, w, h = box
    point = ground_point(camera, x + w / 2, y + h)
    if point is None:
        return None
    px, py = point
    facing = math.radians(float(wrap_deg(math.degrees(bearing_to_camera(camera, px, py)) + theta_deg)))
    if facing > math.pi:
        facing -= 2 * math.pi
    return FloorPosition(round(px, 3), round(py, 3), round(math.hypot(px, py), 3), round(facing, 4))
