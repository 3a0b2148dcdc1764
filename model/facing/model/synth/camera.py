"""Cameras around a synthetic person, and the θ label each one sees.

The person stands at the origin facing −y (z up). A camera at azimuth φ (counter-clockwise
from +x, seen from above) and elevation ε looks at the person's middle; the label is θ of
``facing.core.orientation`` computed from the camera's ground position, so it cannot drift from the
convention.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from facing.core.orientation import theta_from_facing

FACING = np.array([0.0, -1.0])  # the rest body's facing on the ground plane


@dataclass(frozen=True)
class Camera:
    eye: NDArray[np.float64]  # camera centre, metres
    target: NDArray[np.float64]  # the point it looks at
    fov_y_deg: float
    roll_deg: float
    width: int
    height: int

    @property
    def theta_deg(self) -> float:
        return float(theta_from_facing(np.zeros(2), FACING, self.eye[:2]))

    def view(self) -> NDArray[np.float64]:
        """World → camera (OpenGL: x right, y up, looking down −z)."""
        forward = self.target - self.eye
        forward /= np.linalg.norm(forward)
        right = np.cross(forward, [0.0, 0.0, 1.0])
        right /= np.linalg.norm(right)
        up = np.cross(right, forward)
        roll = np.deg2rad(self.roll_deg)
        right, up = np.cos(roll) * right + np.sin(roll) * up, -np.sin(roll) * right + np.cos(roll) * up
        view = np.eye(4)
        view[0, :3], view[1, :3], view[2, :3] = right, up, -forward
        view[:3, 3] = -view[:3, :3] @ self.eye
        return view

    def projection(self, near: float = 0.1, far: float = 100.0) -> NDArray[np.float64]:
        f = 1.0 / np.tan(np.deg2rad(self.fov_y_deg) / 2)
        aspect = self.width / self.height
        return np.array(
            [
                [f / aspect, 0, 0, 0],
                [0, f, 0, 0],
                [0, 0, (far + near) / (near - far), 2 * far * near / (near - far)],
                [0, 0, -1, 0],
            ]
        )

    def project(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        """World points N × 3 → pixel coordinates N × 2 (x right, y down, as an image reads)."""
        homogeneous = np.c_[points, np.ones(len(points))] @ (self.projection() @ self.view()).T
        ndc = homogeneous[:, :2] / homogeneous[:, 3:4]
        return np.asarray(np.c_[(ndc[:, 0] + 1) / 2 * self.width, (1 - ndc[:, 1]) / 2 * self.height], dtype=np.float64)


def sample_camera(rng: np.random.Generator, person_height: float, width: int, height: int) -> Camera:
    """Yaw uniform over 360°, elevation from eye level to about 40° down, varied distance,
    focal length (the person fills 50–75 % of the frame's height) and a slight roll."""
    azimuth = rng.uniform(0, 2 * np.pi)
    elevation = np.deg2rad(rng.uniform(0, 40))
    distance = rng.uniform(2.0, 8.0)
    middle = np.array([0.0, 0.0, person_height * rng.uniform(0.45, 0.55)])
    eye_height = max(0.4, 1.1 + distance * np.tan(elevation)) if rng.random() < 0.5 else middle[2] + distance * np.tan(elevation)
    eye = np.array([distance * np.cos(azimuth), distance * np.sin(azimuth), eye_height])
    fill = rng.uniform(0.5, 0.75)
    fov = 2 * np.rad2deg(np.arctan(person_height / fill / 2 / np.linalg.norm(eye - middle)))
    jitter = rng.normal(0, 0.03, 3) * person_height
    return Camera(eye=eye, target=middle + jitter, fov_y_deg=float(fov), roll_deg=float(rng.normal(0, 3)), width=width, height=height)
