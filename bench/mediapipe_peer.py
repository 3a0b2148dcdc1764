"""The keypoint peer: MediaPipe Pose's torso yaw on the same crops, run in MediaPipe's own venv.

MediaPipe 0.10.14 pins protobuf < 5, which conflicts with onnx, so ``python -m bench`` runs
this file with another interpreter (``--mediapipe-python``) on crops it saved:

    /path/to/mediapipe-venv/bin/python bench/mediapipe_peer.py crops.npz answers.json

It needs only numpy and mediapipe (and this repository's ``core/orientation.py``, pure numpy).
θ follows orientation.md's joint rule: the torso normal from the neck (the shoulders' midpoint)
and the hips of the world landmarks, which share the camera's axes (x right, y down, z away),
turned into a z-up frame with the camera in front of the person.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from facing.core.orientation import optical_to_z_up, theta_from_joints  # noqa: E402

LEFT_SHOULDER, RIGHT_SHOULDER, LEFT_HIP, RIGHT_HIP = 11, 12, 23, 24
CAMERA_Z_UP = np.array([-10.0, 0.0, 0.0])  # the camera, 10 m in front along −z (optical) of the hips


def main(crops_path: str, out_path: str) -> None:
    import mediapipe as mp

    data = np.load(crops_path)
    images = data["images"]
    thetas: list[float | None] = []
    times = []
    with mp.solutions.pose.Pose(static_image_mode=True, model_complexity=1) as pose:
        pose.process(images[0])  # warm up
        for image in images:
            started = time.perf_counter()
            result = pose.process(image)
            times.append((time.perf_counter() - started) * 1000)
            if result.pose_world_landmarks is None:
                thetas.append(None)
                continue
            points = np.array([[p.x, p.y, p.z] for p in result.pose_world_landmarks.landmark])
            z_up = optical_to_z_up(points)
            neck = (z_up[LEFT_SHOULDER] + z_up[RIGHT_SHOULDER]) / 2
            thetas.append(float(theta_from_joints(neck, z_up[RIGHT_HIP], z_up[LEFT_HIP], CAMERA_Z_UP)))
    Path(out_path).write_text(json.dumps({"theta_deg": thetas, "ms": times, "mediapipe": mp.__version__}))


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
