from __future__ import annotations

import numpy as np
import pytest

from service.boxes import parse_boxes
from service.errors import InvalidBoxes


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
        ("[" + "[" * 5000 + "]" * 5000 + "]", "JSON list"),
        ("[[1, 2, 3, 4]]".replace("[[1, 2, 3, 4]]", "[" + ",".join(["[1, 2, 3, 4]"] * 9) + "]"), "at most 8"),
    ],
)
def test_malformed_boxes_are_refused_with_the_reason(text: str, reason: str) -> None:
    with pytest.raises(InvalidBoxes, match=reason):
        parse_boxes(text, 100, 100, 8)
