"""Issue 39's R0–R2: which people a stream's frame reads landmarks for, as ``docs/variants.md`` declares.

    python -m facing.bench --only rereading        # about five minutes

All 795 PETS09-S2L1 frames as one stream at the video's 7 fps through ``StreamFrames`` (the
scheduler, the perception path with landmarks and the tracker, as the WebSocket and ROS streams
run them), in process, every frame detected whole and no camera model: R0 reads everyone every
frame; R1 and R2 a share of ``SHARE`` a frame, in turn or by how due each track is. Scored frame by
frame on the PETS persons' labels: the track's smoothed θ on the boxes that match a labelled one
(IoU ≥ 0.5); R2 against R1 on the train persons chooses, then the val persons are measured once,
with MOTA and IDF1 over every person.
"""

from __future__ import annotations

import time
from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import NDArray
from tqdm import tqdm

from facing.bench.tracking import PETS_FPS, TrackedFrame, identity_metrics, orientation_of_tracked
from facing.model import pets
from facing.service.config.settings import load_settings
from facing.service.frames.networks import Networks
from facing.service.frames.stream import StreamFrames

SHARE = 2  # readings a frame for R1 and R2: a third of vtest.avi's six people
UNHURRIED_MS = 1e6  # a budget no frame reaches: the share is what the variant says, not the machine's load
VARIANTS: dict[str, tuple[str, str, int | None]] = {
    "R0": ("everyone every frame", "turn", None),
    "R1": (f"{SHARE} a frame, the tallest in turn (as landed)", "turn", SHARE),
    "R2": (f"{SHARE} a frame, the most due first", "due", SHARE),
}


def stream_replay(
    frames: dict[int, NDArray[np.uint8]], networks: Networks, order: str, share: int | None
) -> tuple[list[TrackedFrame], float]:
    """Every frame in order through one stream reading ``share`` people's landmarks a frame
    (None: everyone) chosen by ``order``; its tracked frames and the landmarks read per frame."""
    stream = StreamFrames(networks, budget_ms=UNHURRIED_MS)
    stream.perceiver = replace(stream.perceiver, stream_order=order)
    stream.scheduler.detect_every = 1
    if share is not None:
        stream.scheduler.landmarks.people = share
    tracked, read = [], 0
    for number in tqdm(sorted(frames), desc=f"stream ({order}, {share or 'all'})", unit="frame", leave=False):
        answer = stream.process(frames[number], number / PETS_FPS)
        people = answer.persons
        read += sum(p.seen.person.orientation.landmark_confidence is not None for p in people)
        tracked.append(
            TrackedFrame(
                number,
                np.array([p.seen.person.box for p in people], dtype=np.float64).reshape(-1, 4),
                [p.track.track_id for p in people],
                np.array([p.seen.person.orientation.continuous_deg for p in people]),
                np.array([p.track.smoothed_deg for p in people]),
                np.array([p.track.fused_deg for p in people]),
            )
        )
    return tracked, read / max(len(frames), 1)


def smoothed_row(tracked: list[TrackedFrame], labels: pets.Labels) -> dict[str, Any]:
    """The track's smoothed θ on the labelled boxes it covers (``orientation_of_tracked``'s row)."""
    row = next(r for r in orientation_of_tracked(tracked, labels) if r["orientation"].startswith("smoothed"))
    return {k: v for k, v in row.items() if k != "orientation"}


def chosen(train: dict[str, dict[str, Any]]) -> str:
    """The declared rule: R2 if its top-1 on the train persons is above R1's."""
    return "R2" if train["R2"]["top-1"] > train["R1"]["top-1"] else "R1"


def bench_rereading() -> dict[str, Any]:
    started = time.perf_counter()
    networks = Networks.load(load_settings(["--landmarks.view-frames", "1"]))  # the view as each frame says it: one less thing moving
    gt = pets.load_ground_truth(pets.default_data_dir() / "gt.txt")
    frames = pets.read_frames(pets.default_video_path(), set(range(1, int(gt.frame.max()) + 1)))
    labels = pets.load_labels()
    train_labels, val_labels = pets.split_labels(labels, "train"), pets.split_labels(labels, "val")
    replays = {name: stream_replay(frames, networks, order, share) for name, (_, order, share) in VARIANTS.items()}
    train = {name: smoothed_row(tracked, train_labels) for name, (tracked, _) in replays.items()}
    choice = chosen(train)
    rows = []
    for name, (description, _, _) in VARIANTS.items():
        tracked, read = replays[name]
        identity = identity_metrics(tracked, gt)
        rows.append(
            {
                "variant": name,
                "description": description,
                "landmarks read a frame": round(read, 2),
                "train top-1": train[name]["top-1"],
                "train within one": train[name]["within one class"],
                "val top-1": smoothed_row(tracked, val_labels)["top-1"],
                "val within one": smoothed_row(tracked, val_labels)["within one class"],
                "MOTA": identity["MOTA"],
                "IDF1": identity["IDF1"],
            }
        )
    return {
        "rereading": rows,
        "rereading_notes": {"chosen": choice, "share": SHARE, "frames": len(frames), "seconds": round(time.perf_counter() - started, 1)},
    }
