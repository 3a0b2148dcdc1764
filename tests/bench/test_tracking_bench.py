from __future__ import annotations

import numpy as np

from facing.bench.tracking import TrackedFrame, identity_metrics, orientation_of_tracked
from facing.model.pets import GroundTruth, Labels

BOXES = np.array([[0.0, 0.0, 30.0, 80.0], [200.0, 0.0, 30.0, 80.0]])


def ground_truth(frames: int) -> GroundTruth:
    return GroundTruth(
        frame=np.repeat(np.arange(1, frames + 1), 2),
        person=np.tile([7, 8], frames),
        box=np.tile(BOXES, (frames, 1)),
        world_xy=np.zeros((2 * frames, 2)),
    )


def tracked(ids_per_frame: list[list[int]]) -> list[TrackedFrame]:
    angles = np.array([90.0, 180.0])
    return [TrackedFrame(i + 1, BOXES, ids, angles, angles, angles + 10) for i, ids in enumerate(ids_per_frame)]


def test_perfect_tracks_score_mota_one() -> None:
    report = identity_metrics(tracked([[1, 2]] * 5), ground_truth(5))
    assert report["MOTA"] == 1.0 and report["ID switches"] == 0 and report["persons"] == 2


def test_swapped_ids_count_as_switches() -> None:
    report = identity_metrics(tracked([[1, 2], [1, 2], [2, 1], [2, 1]]), ground_truth(4))
    assert report["ID switches"] == 2 and report["MOTA"] == 0.75  # 1 − 2 switches / 8 boxes


def test_orientation_is_scored_on_the_covered_labelled_boxes() -> None:
    labels = Labels(
        frame=np.array([1, 2, 9]),
        person=np.array([7, 8, 7]),
        box=np.array([BOXES[0], BOXES[1], BOXES[0]]),
        theta_deg=np.array([90.0, 180.0, 0.0]),
        label=np.array([2, 4, 0]),
        speed_mps=np.ones(3),
    )
    rows = {r["orientation"].split(" ")[0]: r for r in orientation_of_tracked(tracked([[1, 2]] * 2), labels)}
    assert rows["the"]["boxes"] == "2 of 3"  # frame 9 was not tracked
    assert rows["the"]["top-1"] == 1.0 and rows["the"]["MAE continuous (°)"] == 0.0
    fused = next(r for r in orientation_of_tracked(tracked([[1, 2]] * 2), labels) if "fused" in r["orientation"])
    assert fused["MAE continuous (°)"] == 10.0


def test_angle_scores_count_classes_and_errors() -> None:
    from facing.bench.tracking import angle_scores

    scores = angle_scores(np.array([0.0, 50.0, 180.0]), np.array([10.0, 0.0, 0.0]))
    assert scores == {"top-1": round(1 / 3, 3), "within one class": round(2 / 3, 3), "MAE continuous (°)": round((10 + 50 + 180) / 3, 1)}


def test_square_crops_for_the_pose_peer_are_square_and_fixed_size() -> None:
    from facing.bench.orientation import PEER_SIZE, square_crops
    from facing.model import pets

    labels = pets.split_labels(pets.load_labels(), "val")
    crops = square_crops(labels.select(np.arange(len(labels)) < 3))
    assert crops.shape == (3, PEER_SIZE, PEER_SIZE, 3)


def test_movenet_keypoints_follow_the_walking_labels_of_val_persons() -> None:
    from facing.bench.orientation import fused, keypoints_in_crops, keypoints_in_frames
    from facing.model import pets

    labels = pets.split_labels(pets.load_labels(), "val")
    some = labels.select(np.arange(len(labels)) % 40 == 0)  # 18 boxes across the three val persons
    in_crops, ms = keypoints_in_crops(some)
    in_frames = keypoints_in_frames(some)
    assert len(in_crops) == len(in_frames) == len(some) and ms > 0
    answered = np.array([t is not None for t in in_crops])
    assert answered.mean() > 0.8
    errors = np.abs((np.array([t for t in in_crops if t is not None]) - some.theta_deg[answered] + 180) % 360 - 180)
    assert np.median(errors) < 45  # far better than chance (90°)
    flat = np.full((len(some), 8), 1 / 8)
    weighed = fused(flat, in_frames, kappa=2.0)
    for row, theta in zip(weighed, in_frames):  # no keypoints: the net's answer untouched
        assert abs(row.sum() - 1) < 1e-9
        assert (row == flat[0]).all() == (theta is None)
