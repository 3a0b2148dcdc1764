"""bench.faces: BlazeFace's anchors and squares, and question G's turn of θ by the face."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from facing.bench.faces import (
    FACE_INPUT,
    MIN_HEAD_SQUARE_PX,
    face_anchors,
    face_turned_theta,
    head_square,
)
from facing.service.perception.landmarks import Region


def test_the_anchors_are_mediapipes_896_in_its_order() -> None:
    anchors = face_anchors()
    assert anchors.shape == (896, 2)
    assert anchors[0] == pytest.approx([0.5 / 16, 0.5 / 16]) and anchors[1] == pytest.approx(anchors[0])  # 2 a cell on the 16 grid
    assert anchors[2] == pytest.approx([1.5 / 16, 0.5 / 16])
    assert anchors[512] == pytest.approx([0.5 / 8, 0.5 / 8]) and np.all(anchors[512:518] == anchors[512])  # 6 a cell on the 8 grid
    assert anchors[-1] == pytest.approx([7.5 / 8, 7.5 / 8])


@given(
    st.floats(-500, 1500),
    st.floats(-500, 1500),
    st.floats(4, 800),
    st.lists(st.floats(0, FACE_INPUT), min_size=2, max_size=2),
)
def test_a_square_maps_the_frame_to_the_input_and_back(cx: float, cy: float, side: float, point: list[float]) -> None:
    square = Region(cx, cy, side)
    forward = square.to_input(FACE_INPUT)
    frame_point = square.to_frame(np.array([point]), FACE_INPUT)[0]
    assert forward[:, :2] @ frame_point + forward[:, 2] == pytest.approx(point, abs=1e-6)
    assert square.to_frame(np.array([[FACE_INPUT / 2, FACE_INPUT / 2]]), FACE_INPUT)[0] == pytest.approx([cx, cy])


def test_the_head_square_is_centred_on_the_face_landmarks_and_sized_by_the_box() -> None:
    xy = np.zeros((33, 2))
    xy[:11] = [[100.0, 50.0]] * 10 + [[122.0, 72.0]]
    xy[11:] = [[0.0, 900.0]]  # the body does not move the square
    square = head_square(xy, 300.0)
    assert (square.centre_x, square.centre_y, square.side) == pytest.approx((102.0, 52.0, 120.0))


@pytest.mark.parametrize(
    ("theta", "score", "side", "converse", "expected"),
    [
        (170.0, 0.9, 100.0, False, 10.0),  # a face on a back: the front, the same side
        (225.0, 0.9, 100.0, False, 315.0),
        (10.0, 0.9, 100.0, False, 10.0),  # a face on a front: nothing to undo
        (90.0, 0.9, 100.0, False, 90.0),  # a true side view is neither behind nor in front
        (170.0, 0.2, 100.0, False, 170.0),  # no face: G2 leaves a back alone
        (30.0, 0.2, 100.0, False, 30.0),  # … and a front
        (30.0, 0.2, 100.0, True, 150.0),  # G3: no face on a front in a large square: the back
        (30.0, 0.2, MIN_HEAD_SQUARE_PX - 1, True, 30.0),  # … not where the square is too small to show one
        (200.0, 0.2, 100.0, True, 200.0),
    ],
)
def test_the_face_turns_theta_only_as_declared(theta: float, score: float, side: float, converse: bool, expected: float) -> None:
    assert face_turned_theta(theta, score, side, converse) == pytest.approx(expected)


@given(st.floats(0, 359.999), st.floats(0, 1), st.floats(0, 400), st.booleans())
def test_a_turn_keeps_the_shoulder_line_and_lands_in_range(theta: float, score: float, side: float, converse: bool) -> None:
    turned = face_turned_theta(theta, score, side, converse)
    assert 0 <= turned < 360
    # θ and 180° − θ share the shoulder line: the same sine, so the same side of the camera.
    assert np.sin(np.radians(turned)) == pytest.approx(np.sin(np.radians(theta)), abs=1e-9)
