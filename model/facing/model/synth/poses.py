"""A small pose library: rotation vectors per bone, in the rest body's world-aligned axes.

Rest body: z up, facing −y, left side at +x, arms in an A-pose about 48° below horizontal
with the forearms bent about 50° forward, legs splayed (feet 34 cm apart). Signs (checked
against the rest skeleton): a rotation about −x swings a limb forward; about +y lowers the left
arm and raises the right one, and brings the left leg in (−y the right); +45° about x
straightens a forearm.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from facing.model.synth.style import PeopleStyle

Pose = dict[str, NDArray[np.float64]]
AXES = {"x": np.array([1.0, 0.0, 0.0]), "y": np.array([0.0, 1.0, 0.0]), "z": np.array([0.0, 0.0, 1.0])}


def rot(*steps: tuple[str, float]) -> NDArray[np.float64]:
    """Rotation vector of the steps (axis, degrees) applied in order."""
    total = Rotation.identity()
    for axis, degrees in steps:
        total = Rotation.from_rotvec(np.deg2rad(degrees) * AXES[axis]) * total
    return np.asarray(total.as_rotvec(), dtype=np.float64)


def arms_down(rng: np.random.Generator, pose: Pose, spread: float = 8.0) -> None:
    """Arms hanging by the sides, elbows slightly bent."""
    pose["upperarm01.L"] = rot(("y", 38 + rng.uniform(-spread, spread)))
    pose["upperarm01.R"] = rot(("y", -38 + rng.uniform(-spread, spread)))
    pose["lowerarm01.L"] = rot(("x", rng.uniform(30, 48)))
    pose["lowerarm01.R"] = rot(("x", rng.uniform(30, 48)))


def standing(rng: np.random.Generator) -> Pose:
    pose: Pose = {}
    arms_down(rng, pose)
    return pose


def walking(rng: np.random.Generator) -> Pose:
    phase = rng.uniform(0, 2 * np.pi)
    stride = rng.uniform(15, 30)
    swing = np.sin(phase)
    pose: Pose = {
        "upperleg01.L": rot(("x", -stride * swing)),
        "upperleg01.R": rot(("x", stride * swing)),
        "lowerleg01.L": rot(("x", max(0.0, -np.cos(phase)) * 40)),
        "lowerleg01.R": rot(("x", max(0.0, np.cos(phase)) * 40)),
    }
    pose["upperarm01.L"] = rot(("y", 38), ("x", stride * 0.7 * swing))
    pose["upperarm01.R"] = rot(("y", -38), ("x", -stride * 0.7 * swing))
    pose["lowerarm01.L"] = rot(("x", rng.uniform(15, 40)))
    pose["lowerarm01.R"] = rot(("x", rng.uniform(15, 40)))
    return pose


def sitting(rng: np.random.Generator) -> Pose:
    pose: Pose = {}
    arms_down(rng, pose)
    hip = rng.uniform(75, 95)
    pose["upperleg01.L"] = rot(("x", -hip), ("z", rng.uniform(-10, 0)))
    pose["upperleg01.R"] = rot(("x", -hip), ("z", rng.uniform(0, 10)))
    pose["lowerleg01.L"] = rot(("x", hip + rng.uniform(-10, 10)))
    pose["lowerleg01.R"] = rot(("x", hip + rng.uniform(-10, 10)))
    # Hands on the thighs.
    pose["upperarm01.L"] = rot(("y", 38), ("x", -25))
    pose["upperarm01.R"] = rot(("y", -38), ("x", -25))
    pose["lowerarm01.L"] = rot(("x", rng.uniform(-10, 10)))
    pose["lowerarm01.R"] = rot(("x", rng.uniform(-10, 10)))
    return pose


def waving(rng: np.random.Generator) -> Pose:
    pose = standing(rng)
    pose["upperarm01.R"] = rot(("y", rng.uniform(90, 130)))
    pose["lowerarm01.R"] = rot(("y", rng.uniform(20, 60)))
    return pose


def on_the_phone(rng: np.random.Generator) -> Pose:
    pose = standing(rng)
    pose["upperarm01.R"] = rot(("y", -38), ("x", -rng.uniform(20, 40)), ("z", 20))
    pose["lowerarm01.R"] = rot(("x", -rng.uniform(70, 95)))
    return pose


def pointing(rng: np.random.Generator) -> Pose:
    pose = standing(rng)
    side = "R" if rng.random() < 0.5 else "L"
    sign = -1 if side == "R" else 1
    pose[f"upperarm01.{side}"] = rot(("y", sign * 38), ("x", -rng.uniform(60, 95)))
    pose[f"lowerarm01.{side}"] = rot(("x", rng.uniform(35, 50)))
    return pose


def arms_crossed(rng: np.random.Generator) -> Pose:
    pose: Pose = {
        "upperarm01.L": rot(("y", 35), ("x", -rng.uniform(15, 25))),
        "upperarm01.R": rot(("y", -35), ("x", -rng.uniform(15, 25))),
        "lowerarm01.L": rot(("x", -rng.uniform(30, 50)), ("z", -rng.uniform(50, 70))),
        "lowerarm01.R": rot(("x", -rng.uniform(30, 50)), ("z", rng.uniform(50, 70))),
    }
    return pose


POSES: dict[str, Callable[[np.random.Generator], Pose]] = {
    "standing": standing,
    "walking": walking,
    "sitting": sitting,
    "waving": waving,
    "on_the_phone": on_the_phone,
    "pointing": pointing,
    "arms_crossed": arms_crossed,
}
# Walking and standing dominate what a robot sees; the rest keep the net honest.
POSE_WEIGHTS = {
    "standing": 0.25,
    "walking": 0.35,
    "sitting": 0.12,
    "waving": 0.07,
    "on_the_phone": 0.07,
    "pointing": 0.07,
    "arms_crossed": 0.07,
}


def sample_pose(rng: np.random.Generator, style: PeopleStyle) -> tuple[str, Pose]:
    """A named pose with head and spine jitter. The torso keeps facing −y within a few degrees,
    so the label (the torso's facing) stays exact."""
    names = list(POSE_WEIGHTS)
    name = str(rng.choice(names, p=np.array([POSE_WEIGHTS[n] for n in names])))
    pose = POSES[name](rng)
    if style.leg_inward_deg is not None and name != "sitting":
        inward = rng.uniform(*style.leg_inward_deg)
        for side, sign in (("L", 1.0), ("R", -1.0)):
            bone = f"upperleg01.{side}"
            swing = Rotation.from_rotvec(pose.get(bone, np.zeros(3)))
            pose[bone] = np.asarray((swing * Rotation.from_rotvec(rot(("y", sign * inward)))).as_rotvec(), dtype=np.float64)
    pose["spine03"] = rot(("x", rng.uniform(-8, 5)), ("y", rng.uniform(-5, 5)), ("z", rng.uniform(-4, 4)))
    pose["neck01"] = rot(("x", rng.uniform(-10, 15)), ("z", rng.uniform(-25, 25)))
    return name, pose
