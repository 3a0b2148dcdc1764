from __future__ import annotations

import numpy as np
import pytest

from facing.client.draw import arrow_vector, draw_persons, place_person_labels
from facing.client.results import Orientation, Person


@pytest.mark.parametrize(("theta", "vector"), [(0.0, (0.0, 1.0)), (90.0, (1.0, 0.0)), (180.0, (0.0, -1.0)), (270.0, (-1.0, 0.0))])
def test_arrows_point_where_orientation_md_says(theta: float, vector: tuple[float, float]) -> None:
    assert arrow_vector(theta) == pytest.approx(vector, abs=1e-9)


def test_persons_are_drawn_on_a_copy() -> None:
    frame = np.zeros((120, 160, 3), dtype=np.uint8)
    person = Person((40.0, 20.0, 30.0, 80.0), 1.0, Orientation(2, 90.0, 90.0, (0.0,) * 8), track_id=3)
    drawn = draw_persons(frame, [person], latency_ms=42.0)
    assert frame.sum() == 0 and drawn.sum() > 0
    assert drawn[20, 40:70].any()  # the box's top edge


def test_sure_keypoints_are_joined_and_unsure_ones_are_not() -> None:
    frame = np.zeros((200, 200, 3), dtype=np.uint8)
    keypoints = {
        "left_shoulder": (150.0, 60.0, 0.9),
        "right_shoulder": (50.0, 60.0, 0.9),
        "left_hip": (140.0, 150.0, 0.1),
        "right_hip": (60.0, 150.0, 0.9),
    }
    person = Person((10.0, 10.0, 180.0, 180.0), 0.9, Orientation(2, 90.0, 90.0, (0.0,) * 8), keypoints=keypoints)  # arrow to the right
    drawn = draw_persons(frame, [person])
    assert drawn[60, 70:130].any()  # the shoulders' bone
    assert not drawn[150, 70:130].any()  # the left hip is unsure: no hip bone


def test_neighbours_labels_are_drawn_apart_as_the_one_layout_places_them() -> None:
    """Two people side by side (the --annotate of a crowded frame): their labels get two rows, and
    the drawing writes each where the layout put it."""
    frame = np.zeros((240, 320, 3), dtype=np.uint8)
    near = Person((100.0, 100.0, 40.0, 120.0), 1.0, Orientation(2, 90.0, 91.0, (0.0,) * 8), track_id=1)
    beside = Person((112.0, 102.0, 40.0, 118.0), 1.0, Orientation(4, 180.0, 178.0, (0.0,) * 8), track_id=2)
    first, second = place_person_labels([near, beside], frame.shape[0])
    assert not first.overlaps(second) and first.y != second.y
    assert first.y == 96.0  # the taller keeps the row above its box
    drawn = draw_persons(frame, [near, beside])
    for where in (first, second):  # each label's dark backing and its text are where the layout put them
        inside = drawn[int(where.y - where.height + 3) : int(where.y), int(where.x) + 2 : int(where.x + where.width) - 2]
        assert inside.any()
