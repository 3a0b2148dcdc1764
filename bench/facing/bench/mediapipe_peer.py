"""The keypoint peer: MediaPipe Pose's torso yaw on the same crops, run in MediaPipe's own venv.

MediaPipe 0.10.14 pins protobuf < 5, which conflicts with onnx, so ``python -m facing.bench`` runs
this file with another interpreter (``--mediapipe-python``) on crops it saved:

    /path/to/mediapipe-venv/bin/python bench/facing/bench/mediapipe_peer.py crops.npz answers.json [model_complexity]

It needs only numpy and mediapipe (and this repository's ``core/facing/core/orientation.py``, pure numpy).
The world landmarks share the camera's axes (x right, y down, z away); θ is read from them twice,
with the camera in front of the person: ``theta_deg`` by orientation.md's joints rule (the torso
normal from the neck, the shoulders' midpoint, and the hips), and ``theta_shoulders_deg`` by the
shoulder line (``core.orientation.shoulder_theta``, the rule the service reads its own BlazePose
landmarks by), so the peer can be read by either rule. ``model_complexity`` is 1 (full, the
default) or 2 (heavy, whose model the wheel lacks: ``bench/facing/bench/eyelevel.py`` puts it in place).
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "core"))  # facing.core alone: torch-free, numpy only
from facing.core.orientation import CAMERA_AHEAD_Z_UP, optical_to_z_up, shoulder_theta, theta_from_joints  # noqa: E402

LEFT_SHOULDER, RIGHT_SHOULDER, LEFT_HIP, RIGHT_HIP = 11, 12, 23, 24


def joints_theta(world_optical: np.ndarray) -> float:
    """orientation.md's joints rule on the 33 world landmarks: the neck (the shoulders' midpoint) and the hips."""
    z_up = optical_to_z_up(world_optical)
    neck = (z_up[LEFT_SHOULDER] + z_up[RIGHT_SHOULDER]) / 2
    return float(theta_from_joints(neck, z_up[RIGHT_HIP], z_up[LEFT_HIP], CAMERA_AHEAD_Z_UP))


def main(crops_path: str, out_path: str, model_complexity: int = 1) -> None:
    import mediapipe as mp

    data = np.load(crops_path)
    images = data["images"]
    joints: list[float | None] = []
    shoulders: list[float | None] = []
    times = []
    with mp.solutions.pose.Pose(static_image_mode=True, model_complexity=model_complexity) as pose:
        pose.process(images[0])  # warm up
        for image in images:
            started = time.perf_counter()
            result = pose.process(image)
            times.append((time.perf_counter() - started) * 1000)
            if result.pose_world_landmarks is None:
                joints.append(None)
                shoulders.append(None)
                continue
            points = np.array([[p.x, p.y, p.z] for p in result.pose_world_landmarks.landmark])
            joints.append(joints_theta(points))
            shoulders.append(shoulder_theta(points))
    answers = {"theta_deg": joints, "theta_shoulders_deg": shoulders, "ms": times, "mediapipe": mp.__version__}
    Path(out_path).write_text(json.dumps(answers))


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], *(int(a) for a in sys.argv[3:4]))
