from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from facing.core.boxes import MAX_BOX_SCALE, clip_boxes, parse_boxes
from facing.core.errors import InvalidBoxes


def test_boxes_parse_in_order() -> None:
    boxes = parse_boxes("[[10, 20, 30, 60], [0.5, 1.5, 12.25, 40]]", 100, 100, 8)
    np.testing.assert_array_equal(boxes, [[10, 20, 30, 60], [0.5, 1.5, 12.25, 40]])


def test_an_empty_list_is_no_boxes() -> None:
    assert parse_boxes("[]", 100, 100, 8).shape == (0, 4)


def test_boxes_may_reach_over_the_edge() -> None:
    assert parse_boxes("[[-5, 90, 20, 30]]", 100, 100, 8).shape == (1, 4)


@pytest.mark.parametrize(
    ("text", "reason"),
    [
        ("not json", "JSON list"),
        ('{"x": 1}', "JSON list"),
        ("[[1, 2, 3]]", "four numbers"),
        ('[[1, 2, "3", 4]]', "finite numbers"),
        ("[[1, 2, true, 4]]", "finite numbers"),
        ("[[1, 2, NaN, 4]]", "finite numbers"),
        ("[[1, 2, 0, 4]]", "at least 1 pixel"),
        ("[[1, 2, -10, 4]]", "at least 1 pixel"),
        ("[[200, 20, 10, 10]]", "outside"),
        ("[[-50, 20, 10, 10]]", "outside"),
        ("[[0, 0, 15000, 15000]]", "at most 4× the image's longer side"),
        ("[[0, 0, 1e12, 1e12]]", "at most 4× the image's longer side"),
        ("[[0, 0, 10, 1e400]]", "finite numbers"),
        ("[" + "[" * 5000 + "]" * 5000 + "]", "JSON list"),
        ("[[1, 2, 3, 4]]".replace("[[1, 2, 3, 4]]", "[" + ",".join(["[1, 2, 3, 4]"] * 9) + "]"), "at most 8"),
    ],
)
def test_malformed_boxes_are_refused_with_the_reason(text: str, reason: str) -> None:
    with pytest.raises(InvalidBoxes, match=reason):
        parse_boxes(text, 100, 100, 8)


def test_the_largest_box_accepted_is_four_times_the_longer_side() -> None:
    assert MAX_BOX_SCALE == 4  # the README states it
    assert parse_boxes("[[-100, -50, 400, 400]]", 100, 60, 8).shape == (1, 4)
    with pytest.raises(InvalidBoxes, match="400 px"):
        parse_boxes("[[-100, -50, 400.5, 10]]", 100, 60, 8)


@settings(max_examples=300, deadline=None)
@given(
    boxes=st.lists(st.tuples(*[st.floats(-1e9, 1e9)] * 2, *[st.floats(-10, 1e9)] * 2), max_size=6),
    size=st.tuples(st.integers(1, 2000), st.integers(1, 2000)),
)
def test_clipped_boxes_lie_inside_the_frame_and_say_how_much_of_them_did(
    boxes: list[tuple[float, float, float, float]], size: tuple[int, int]
) -> None:
    array = np.array(boxes, dtype=np.float64).reshape(-1, 4)
    clipped, share = clip_boxes(array, *size)
    width, height = size
    assert np.all(clipped[:, 0] >= 0) and np.all(clipped[:, 1] >= 0) and np.all(clipped[:, 2:] >= 0)
    assert np.all(clipped[:, 0] + clipped[:, 2] <= width) and np.all(clipped[:, 1] + clipped[:, 3] <= height)
    assert np.all((share >= 0) & (share <= 1 + 1e-9))
    inside = (array[:, 0] >= 0) & (array[:, 1] >= 0) & (array[:, 0] + array[:, 2] <= width) & (array[:, 1] + array[:, 3] <= height)
    inside &= (array[:, 2] >= 1e-3) & (array[:, 3] >= 1e-3)  # smaller sizes vanish in x + w
    np.testing.assert_allclose(share[inside], 1.0)
