"""perception.view: a given camera wins, the estimate where the people say it, eye level otherwise."""

from __future__ import annotations

import numpy as np

from facing.core.geometry import CameraModel
from facing.core.view import ViewEvidence
from facing.service.perception.view import EYE_LEVEL, frame_view

PETS_LIKE = np.array([[100.0, 150.0, 30.0, 75.0], [300.0, 250.0, 40.0, 100.0], [500.0, 380.0, 52.0, 130.0], [200.0, 480.0, 62.0, 155.0]])


def test_a_given_camera_model_wins_over_the_estimate() -> None:
    level = CameraModel(fx=800, fy=800, cx=384, cy=288, height_m=1.2, pitch_rad=0.0)
    view = frame_view(level, PETS_LIKE, estimate=True)
    assert view.source == "given" and not view.elevated and view.camera_height_m == 1.2


def test_people_seen_from_above_make_the_frame_elevated_only_when_asked() -> None:
    view = frame_view(None, PETS_LIKE, estimate=True)
    assert view.source == "estimated" and view.elevated and view.people == 4
    assert view.camera_height_m is not None and view.camera_height_m > 2.5
    assert frame_view(None, PETS_LIKE, estimate=False) == EYE_LEVEL
    assert frame_view(None, PETS_LIKE[:2], estimate=True) == EYE_LEVEL  # too few to say


def test_people_at_eye_level_keep_it() -> None:
    # Heads on one row (the horizon), feet lower as they come nearer: a camera at a person's height.
    feet = np.array([300.0, 360.0, 440.0, 560.0])
    heads = np.full(4, 250.0)
    boxes = np.stack([np.arange(4) * 100.0, heads, (feet - heads) * 0.4, feet - heads], axis=1)
    view = frame_view(None, boxes, estimate=True)
    assert view.source == "estimated" and not view.elevated and view.camera_height_m is not None and view.camera_height_m < 2.5


def test_a_stream_s_earlier_people_say_the_view_beside_the_frame_s_own() -> None:
    evidence = ViewEvidence()
    for box in PETS_LIKE[:3]:
        evidence.add(box[None], (768, 576))
    alone = frame_view(None, PETS_LIKE[3:], estimate=True, earlier=None, size=(768, 576))
    assert alone == EYE_LEVEL  # one person alone cannot say
    view = frame_view(None, PETS_LIKE[3:], estimate=True, earlier=evidence, size=(768, 576))
    assert view.source == "estimated" and view.elevated and view.people == 4 and view.frames == 4
    one_frame = frame_view(None, PETS_LIKE, estimate=True, size=(768, 576))  # the same four people in one frame
    assert one_frame.frames == 1 and view.camera_height_m == one_frame.camera_height_m and view.horizon_y == one_frame.horizon_y
    assert frame_view(None, PETS_LIKE[3:], estimate=True, earlier=evidence, size=(640, 480)) == EYE_LEVEL  # another camera's frames
    assert frame_view(None, PETS_LIKE[3:], estimate=False, earlier=evidence, size=(768, 576)) == EYE_LEVEL
