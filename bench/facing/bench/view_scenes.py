"""The view estimate (``core.view``, V2) against known cameras: synthetic scenes of anny bodies on a
floor, seen by cameras 0.5 to 8 m up.

    python -m facing.bench --only view_scenes        # about a minute

PETS gives one real camera (7 m up); this gives many, each with its height and pitch known. Each
scene stands 3 to 8 posed anny bodies (``facing synth``'s body model, phenotypes and poses) at
random places and yaws on the floor the camera sees, and takes each body's box from its projected
mesh: the estimate reads boxes, so no pixels are rendered, and a detector's errors are not in these
numbers (PETS measures those). Nothing is fitted here: the constants are the ones declared with V2.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from facing.core.view import estimate_view
from facing.service.perception.landmark_orientation import ELEVATED_CAMERA_M

CAMERA_HEIGHTS_M = (0.5, 1.0, 1.5, 2.5, 4.0, 6.0, 8.0)
SCENES_PER_HEIGHT = 40
WIDTH, HEIGHT = 768, 576  # PETS's frame
PEOPLE = (3, 8)  # a scene's people, inclusive
NEAREST_M, FARTHEST_M = 2.0, 30.0
SEED = 38


def camera_pose(rng: np.random.Generator, height_m: float) -> tuple[float, float, float]:
    """A camera this high: its vertical field of view, pitch below the horizontal (looking at a
    floor point 5 to 25 m ahead) and a slight roll, all radians."""
    fov = math.radians(rng.uniform(45.0, 65.0))
    pitch = math.atan2(height_m, rng.uniform(5.0, 25.0))
    roll = math.radians(rng.normal(0.0, 2.0))
    return fov, pitch, roll


def camera_for(height_m: float, fov: float, pitch: float, roll: float) -> Any:
    """The synth camera (``facing.model.synth.camera.Camera``) at the origin's x, y, ``height_m`` up,
    looking along +y, pitched down by ``pitch``."""
    from facing.model.synth.camera import Camera

    eye = np.array([0.0, 0.0, height_m])
    target = eye + np.array([0.0, math.cos(pitch), -math.sin(pitch)])
    return Camera(eye=eye, target=target, fov_y_deg=math.degrees(fov), roll_deg=math.degrees(roll), width=WIDTH, height=HEIGHT)


def floor_point(rng: np.random.Generator, height_m: float, fov: float, pitch: float) -> NDArray[np.float64] | None:
    """A floor point the camera sees: a random pixel below the horizon cast onto the floor (roll
    ignored here; the whole-box check below keeps only bodies in the frame)."""
    f = HEIGHT / 2 / math.tan(fov / 2)
    a, b = (rng.uniform(0, WIDTH) - WIDTH / 2) / f, (rng.uniform(0, HEIGHT) - HEIGHT / 2) / f
    # The pixel's ray: a along +x (the image's right), b along the image's down, 1 along the axis.
    ray = np.array([a, math.cos(pitch) - b * math.sin(pitch), -math.sin(pitch) - b * math.cos(pitch)])
    if ray[2] >= -1e-3:  # at or above the horizon
        return None
    point = -height_m / ray[2] * ray[:2]
    if not NEAREST_M <= point[1] <= FARTHEST_M:
        return None
    return np.asarray(point, dtype=np.float64)


def scene_boxes(
    camera: Any, bodies: Sequence[NDArray[np.float32]], places: Sequence[NDArray[np.float64]], yaws: Sequence[float]
) -> NDArray[np.float64]:
    """Each body (V × 3, feet on z = 0) turned by its yaw and stood at its floor place, as the camera
    sees it: its projected mesh's tight box [x, y, w, h]; bodies not wholly in front of the camera
    and inside the frame are left out, as a detector's whole-person boxes would be."""
    boxes = []
    view = camera.view()
    for vertices, place, yaw in zip(bodies, places, yaws):
        c, s = math.cos(yaw), math.sin(yaw)
        world = vertices.astype(np.float64) @ np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
        world[:, :2] += place
        depth = -(np.c_[world, np.ones(len(world))] @ view.T)[:, 2]
        if depth.min() < 0.5:
            continue
        pixels = camera.project(world)
        x0, y0 = pixels.min(axis=0)
        x1, y1 = pixels.max(axis=0)
        if x0 < 0 or y0 < 0 or x1 > WIDTH or y1 > HEIGHT:
            continue
        boxes.append([x0, y0, x1 - x0, y1 - y0])
    return np.array(boxes, dtype=np.float64).reshape(-1, 4)


def estimate_row(height_m: float, results: Sequence[tuple[float, float, float | None, float | None]]) -> dict[str, Any]:
    """One camera height's scenes: (true pitch, focal length px, estimated height or None, its horizon row or None) each."""
    estimated = [(p, f, h, y) for p, f, h, y in results if h is not None and y is not None]
    heights = np.array([h for _, _, h, _ in estimated], dtype=np.float64)
    pitch_error = np.array([abs(math.degrees(math.atan2(HEIGHT / 2 - y, f) - p)) for p, f, _, y in estimated])
    truth_elevated = height_m >= ELEVATED_CAMERA_M
    # A scene left at eye level is read as not elevated, as the service reads it.
    called = [(h is not None and h >= ELEVATED_CAMERA_M) == truth_elevated for _, _, h, _ in results]
    return {
        "camera height (m)": height_m,
        "scenes": len(results),
        "estimated": len(estimated),
        "elevated called right": round(float(np.mean(called)), 3),
        "median height (m)": round(float(np.median(heights)), 2) if len(heights) else None,
        "median height error (%)": round(float(100 * np.median(np.abs(heights - height_m)) / height_m), 1) if len(heights) else None,
        "median pitch error (°)": round(float(np.median(pitch_error)), 1) if len(pitch_error) else None,
    }


def bench_view_scenes() -> dict[str, Any]:
    from facing.model.synth.body import body_model
    from facing.model.synth.generate import sample_phenotypes
    from facing.model.synth.poses import standing, walking

    started = time.perf_counter()
    body = body_model()
    rng = np.random.default_rng(SEED)
    rows = []
    for height_m in CAMERA_HEIGHTS_M:
        results: list[tuple[float, float, float | None, float | None]] = []
        for _ in range(SCENES_PER_HEIGHT):
            fov, pitch, roll = camera_pose(rng, height_m)
            camera = camera_for(height_m, fov, pitch, roll)
            wanted = int(rng.integers(PEOPLE[0], PEOPLE[1] + 1))
            places = [p for p in (floor_point(rng, height_m, fov, pitch) for _ in range(8 * wanted)) if p is not None][:wanted]
            if not places:
                continue
            phenotypes = np.stack([sample_phenotypes(rng, body.phenotype_labels) for _ in places])
            poses = [walking(rng) if rng.random() < 0.5 else standing(rng) for _ in places]
            posed = body.pose(phenotypes, poses)
            yaws = rng.uniform(0, 2 * math.pi, len(places))
            boxes = scene_boxes(camera, list(posed.vertices), places, list(yaws))
            found = estimate_view(boxes)
            f = HEIGHT / 2 / math.tan(fov / 2)
            results.append((pitch, f, None if found is None else found.camera_height_m, None if found is None else found.horizon_y))
        rows.append(estimate_row(height_m, results))
    return {
        "view_scenes": rows,
        "view_scenes_notes": {
            "scenes_per_height": SCENES_PER_HEIGHT,
            "people": f"{PEOPLE[0]}–{PEOPLE[1]}",
            "seed": SEED,
            "seconds": round(time.perf_counter() - started, 1),
        },
    }
