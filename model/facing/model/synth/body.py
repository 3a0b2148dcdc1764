"""Bodies from anny (the CC0 MakeHuman mesh, rig and skinning weights), posed by linear blend skinning.

The rest body stands at the origin facing −y with z up and its left side at +x; poses are
rotations per bone in world-aligned axes (anny's "local-ref" parameterisation).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import torch
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

# Where each vertex belongs, for dressing: by the bone that moves it most.
REGIONS = ("head", "eyes", "neck", "torso", "upper_arm", "lower_arm", "hand", "hips", "upper_leg", "lower_leg", "foot")


def region_of_bone(name: str) -> str:
    base = name.split(".")[0]
    if base == "head":
        return "head"
    if base == "eye":
        return "eyes"
    if base.startswith("neck"):
        return "neck"
    if base.startswith(("spine", "clavicle", "shoulder")):
        return "torso"
    if base.startswith("upperarm"):
        return "upper_arm"
    if base.startswith("lowerarm"):
        return "lower_arm"
    if base.startswith(("wrist", "finger", "metacarpal")):
        return "hand"
    if base in ("root", "pelvis"):
        return "hips"
    if base.startswith("upperleg"):
        return "upper_leg"
    if base.startswith("lowerleg"):
        return "lower_leg"
    return "foot"  # foot and toes


@dataclass(frozen=True)
class PosedBodies:
    vertices: NDArray[np.float32]  # B × V × 3, feet on z = 0
    bone_heads: NDArray[np.float32]  # B × bones × 3, same frame


class BodyModel:
    """The anny full-body model, loaded once per process."""

    def __init__(self) -> None:
        import anny

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            self.model = anny.Anny()
        self.model.eval()
        self.bone_labels: list[str] = list(self.model.bone_labels)
        self.phenotype_labels: list[str] = list(self.model.phenotype_labels)
        self.faces: NDArray[np.int32] = self.model.get_triangular_faces().numpy().astype(np.int32)
        weights = self.model.vertex_bone_weights.numpy()
        indices = self.model.vertex_bone_indices.numpy()
        dominant = indices[np.arange(len(indices)), np.argmax(weights, axis=1)]
        region_index = {r: i for i, r in enumerate(REGIONS)}
        self.vertex_region: NDArray[np.int64] = np.array([region_index[region_of_bone(self.bone_labels[b])] for b in dominant])
        self.bone_index = {name: i for i, name in enumerate(self.bone_labels)}

    def pose(self, phenotypes: NDArray[np.float64], rotations: list[dict[str, NDArray[np.float64]]]) -> PosedBodies:
        """Pose B bodies: phenotypes B × P in [0, 1], and per body a rotation vector per bone."""
        batch = len(rotations)
        deltas = np.tile(np.eye(4, dtype=np.float32), (batch, len(self.bone_labels), 1, 1))
        for b, bone_rotations in enumerate(rotations):
            for bone, rotvec in bone_rotations.items():
                deltas[b, self.bone_index[bone], :3, :3] = Rotation.from_rotvec(rotvec).as_matrix()
        with torch.no_grad():
            out = self.model(pose_parameters=torch.from_numpy(deltas), phenotype_kwargs=torch.from_numpy(phenotypes.astype(np.float32)))
        vertices = out["vertices"].numpy()
        heads = out["bone_poses"][:, :, :3, 3].numpy()
        floor = vertices[:, :, 2].min(axis=1)[:, None]
        vertices[:, :, 2] -= floor
        heads[:, :, 2] -= floor
        return PosedBodies(vertices.astype(np.float32), heads.astype(np.float32))


@lru_cache(maxsize=1)
def body_model() -> BodyModel:
    return BodyModel()
