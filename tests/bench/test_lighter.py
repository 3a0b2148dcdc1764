"""Issue 39's S and L rules (``facing.bench.lighter``): the side S1 gives a frame, and the fits."""

from __future__ import annotations

import numpy as np
import pytest

from facing.bench.eyelevel import Persons
from facing.bench.lighter import fit_l, mixed, side_for, under_rule


@pytest.mark.parametrize(
    ("shortest_px", "long_side_px", "tall_px", "side"),
    [
        (300.0, 1280, 96, 416),  # 96 × 1280 / 300 = 409.6, up to the next multiple of 32
        (600.0, 1280, 96, 256),  # tall enough at any side: the smallest
        (60.0, 768, 96, 512),  # too short at 512 already: 512, never more
        (192.0, 512, 96, 256),  # exactly 96 px at 256
    ],
)
def test_s1_gives_the_smallest_side_that_keeps_the_shortest_person_tall_enough(
    shortest_px: float, long_side_px: int, tall_px: float, side: int
) -> None:
    assert side_for(shortest_px, long_side_px, tall_px) == side


def persons(heights: list[float], labels: list[int], images: list[str] | None = None) -> Persons:
    n = len(heights)
    return Persons(
        tuple(images or [f"i{k}" for k in range(n)]),
        np.array([[0.0, 0.0, h / 2, h] for h in heights]),
        np.array(labels, dtype=np.float64) * 45.0,
        np.array(labels, dtype=np.int64),
        np.ones(n, dtype=bool),
    )


def test_each_image_is_scored_at_the_side_the_rule_gave_it() -> None:
    people = persons([100.0, 200.0, 300.0], [0, 0, 0], ["a", "a", "b"])
    found = {512: np.array([True, True, True]), 256: np.array([False, True, False])}
    ms = {512: {"a": 40.0, "b": 40.0}, 256: {"a": 10.0, "b": 10.0}}
    row = under_rule(people, found, ms, {"a": 256, "b": 512})
    assert row == {"recall": pytest.approx(2 / 3), "detector ms an image": 25.0, "images below 512": 1}


def test_l1_takes_lite_below_the_height_and_is_fitted_to_the_highest_height_that_costs_no_top_1() -> None:
    heights = [70.0, 100.0, 150.0, 300.0]
    labels = [1, 2, 3, 4]
    full = np.array([1, 2, 3, 4])
    lite = np.array([1, 2, 0, 0])  # as good as full below 120 px, wrong above
    assert mixed(full, lite, np.array(heights), 120.0).tolist() == [1, 2, 3, 4]
    assert mixed(full, lite, np.array(heights), 160.0).tolist() == [1, 2, 0, 4]
    fit = fit_l([(persons(heights, labels), full, lite)], full_ms=10.0, lite_ms=5.0)
    assert fit["H_L"] == 120 and fit["kept"]
    assert [r["persons below"] for r in fit["rows"]] == [1, 2, 3, 3]
    slower = fit_l([(persons(heights, labels), full, lite)], full_ms=10.0, lite_ms=8.0)
    assert slower["H_L"] == 120 and not slower["kept"]  # fitted, but not cheap enough to keep
    worse = fit_l([(persons(heights, labels), full, np.array([0, 0, 0, 0]))], full_ms=10.0, lite_ms=5.0)
    assert worse["H_L"] is None and not worse["kept"]
