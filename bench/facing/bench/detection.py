"""Person detection on PETS09-S2L1: every detector the service has, and the public ACF detections."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from facing.bench.box_calibration import detection_f1
from facing.model import pets
from facing.service.config.settings import load_settings
from facing.service.frames.networks import detector_for, detectors_for


def bench_detection(frames: dict[int, np.ndarray], gt: pets.GroundTruth, data_dir: Path) -> list[dict[str, Any]]:
    truth = [gt.box[gt.frame == f] for f in sorted(frames)]
    rows = []
    detectors = detectors_for(load_settings([]))
    # MoveNet's default 256 px input is for a robot's close views; PETS's small people want 512.
    detectors["movenet (--detectors.movenet.size 512)"] = detector_for(
        load_settings([]).changed({"detectors": {"movenet": {"size": 512}}}), "movenet"
    )
    # The same boxes; what finding every person's keypoints again on their own crop costs.
    refining = load_settings([]).changed({"detectors": {"movenet": {"size": 512, "refine_people": 6}}})
    detectors["movenet (--detectors.movenet.size 512 --detectors.movenet.refine-people 6)"] = detector_for(refining, "movenet")
    for name, detector in detectors.items():
        found, started = [], time.perf_counter()
        for f in sorted(frames):
            found.append(detector.detect(frames[f]).boxes)
        ms = (time.perf_counter() - started) * 1000 / len(frames)
        rows.append({"detector": name, **detection_f1(found, truth), "ms_per_frame": round(ms, 1)})
    acf = np.loadtxt(data_dir / "det_acf.txt", delimiter=",", ndmin=2)
    acf = acf[acf[:, 6] >= 32.65]
    found = [acf[acf[:, 0] == f, 2:6] for f in sorted(frames)]
    rows.append({"detector": "ACF (public detections, score ≥ 32.65)", **detection_f1(found, truth), "ms_per_frame": None})
    return rows


def detection_report(gt: pets.GroundTruth, frames: dict[int, np.ndarray], every: int) -> dict[str, Any]:
    """The detection table, and the frames it was measured on (which its heading states)."""
    return {"every": every, "frames": len(frames), "detection": bench_detection(frames, gt, pets.default_data_dir())}
