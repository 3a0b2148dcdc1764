"""bench.view: the declared rule, and the estimates' summary."""

from __future__ import annotations

import math

from facing.bench.view import chosen, chosen_for_streams, views_summary
from facing.core.geometry import CameraModel
from facing.service.perception.view import EYE_LEVEL, View


def rows(pets_v0: float, pets_v2: float, eye_v0: float, eye_v2: float) -> dict[str, dict[str, dict[str, float]]]:
    return {
        "V0": {"pets train": {"top-1": pets_v0}, "eye-level train": {"top-1": eye_v0}},
        "V2": {"pets train": {"top-1": pets_v2}, "eye-level train": {"top-1": eye_v2}},
    }


def test_v2_must_gain_on_pets_train_and_cost_the_eye_level_set_at_most_half_a_point() -> None:
    assert chosen(rows(0.465, 0.629, 0.576, 0.576)) == "V2"
    assert chosen(rows(0.465, 0.629, 0.576, 0.572)) == "V2"  # 0.4 points
    assert chosen(rows(0.465, 0.629, 0.576, 0.570)) == "V0"  # 0.6 points
    assert chosen(rows(0.465, 0.465, 0.576, 0.580)) == "V0"  # no gain where it is meant to help


def test_the_summary_counts_the_estimated_frames_and_their_error() -> None:
    views = [
        EYE_LEVEL,
        View("estimated", True, 7.5, 88.0, 4),
        View("estimated", True, 6.5, 88.0, 5),
        View("estimated", False, 1.5, 88.0, 3),
    ]
    truth = CameraModel(fx=200.0, fy=200.0, cx=384.0, cy=288.0, height_m=7.0, pitch_rad=math.radians(40.0))
    summary = views_summary(views, truth)
    assert summary["frames"] == 4 and summary["estimated"] == 3 and summary["elevated"] == 2
    assert summary["median height (m)"] == 6.5 and summary["median height error (m)"] == 0.5
    # the horizon 200 px above the centre at a focal length of 200 px: the axis 45° below it
    assert summary["median pitch (°)"] == 45.0 and summary["median pitch error (°)"] == 5.0


def test_v3_must_gain_on_pets_train_streamed_with_heights_no_worse() -> None:
    def rows(v2: float, v3: float, error_v2: float | None, error_v3: float | None) -> dict[str, dict[str, float | None]]:
        return {"V2": {"top-1": v2, "median height error (m)": error_v2}, "V3": {"top-1": v3, "median height error (m)": error_v3}}

    assert chosen_for_streams(rows(0.60, 0.62, 0.7, 0.6)) == "V3"
    assert chosen_for_streams(rows(0.60, 0.62, 0.7, 0.7)) == "V3"  # heights no worse
    assert chosen_for_streams(rows(0.60, 0.62, 0.7, 0.8)) == "V2"  # worse heights
    assert chosen_for_streams(rows(0.60, 0.60, 0.7, 0.5)) == "V2"  # no gain
    assert chosen_for_streams(rows(0.60, 0.62, None, 0.9)) == "V3"  # V2 estimated nothing
    assert chosen_for_streams(rows(0.60, 0.62, 0.7, None)) == "V2"  # V3 estimated nothing
