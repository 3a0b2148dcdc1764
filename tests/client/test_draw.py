from __future__ import annotations

import numpy as np
import pytest

from client.draw import arrow_vector, draw_persons
from client.results import Orientation, Person


@pytest.mark.parametrize(("theta", "vector"), [(0.0, (0.0, 1.0)), (90.0, (1.0, 0.0)), (180.0, (0.0, -1.0)), (270.0, (-1.0, 0.0))])
def test_arrows_point_where_orientation_md_says(theta: float, vector: tuple[float, float]) -> None:
    assert arrow_vector(theta) == pytest.approx(vector, abs=1e-9)


def test_persons_are_drawn_on_a_copy() -> None:
    frame = np.zeros((120, 160, 3), dtype=np.uint8)
    person = Person((40.0, 20.0, 30.0, 80.0), 1.0, Orientation(2, 90.0, 90.0, (0.0,) * 8), track_id=3)
    drawn = draw_persons(frame, [person], latency_ms=42.0)
    assert frame.sum() == 0 and drawn.sum() > 0
    assert drawn[20, 40:70].any()  # the box's top edge
