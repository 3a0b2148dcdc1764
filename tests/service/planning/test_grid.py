from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from facing.service.planning.grid import (
    OCCUPIED,
    OPEN_FLOOR_SIDE_CELLS,
    OPEN_FLOOR_SPAN_M,
    UNKNOWN,
    MapError,
    OccupancyGrid,
    bresenham,
    grid_from_message,
    line_of_sight,
    load_map_server,
    open_floor,
    reachable_from,
    save_map_server,
)


def test_cells_and_points_agree_also_with_a_rotated_origin() -> None:
    grid = OccupancyGrid(0.1, (1.0, 2.0, math.pi / 2), np.zeros((50, 40), dtype=np.int8))
    # Rotated a quarter turn: the grid's x axis points along the map's +y.
    assert grid.to_cell(1.0 - 0.25, 2.0 + 0.35) == (2, 3)
    x, y = grid.to_point(2, 3)
    assert (x, y) == pytest.approx((1.0 - 0.25, 2.0 + 0.35))


def test_map_server_files_round_trip(tmp_path: Path) -> None:
    cells = np.zeros((30, 20), dtype=np.int8)
    cells[0, :] = OCCUPIED  # the row at the origin
    cells[10:12, 5:8] = UNKNOWN
    grid = OccupancyGrid(0.05, (-1.0, -0.5, 0.0), cells)
    save_map_server(grid, tmp_path / "home.yaml")
    loaded = load_map_server(tmp_path / "home.yaml")
    assert loaded.resolution == 0.05 and loaded.origin == (-1.0, -0.5, 0.0)
    assert np.array_equal(loaded.cells, cells)


def test_json_messages_are_checked() -> None:
    good = {"resolution": 0.1, "origin": [0, 0, 0], "width": 2, "height": 2, "data": [0, 100, -1, 0]}
    assert grid_from_message(good, 100).cells.tolist() == [[0, 100], [-1, 0]]
    assert grid_from_message(good, 100).to_json()["data"] == [0, 100, -1, 0]
    with pytest.raises(MapError, match="width × height"):
        grid_from_message({**good, "data": [0, 0, 0]}, 100)
    with pytest.raises(MapError, match="at most"):
        grid_from_message(good, 3)
    with pytest.raises(MapError, match="−1"):
        grid_from_message({**good, "data": [0, 0, 0, 101]}, 100)


def test_reachability_inflates_walls_by_the_robot_radius() -> None:
    grid = open_floor([(0.0, 0.0)], margin_m=2.0, resolution=0.1)
    cells = grid.cells.copy()
    cells[:, 20] = OCCUPIED  # a wall at x = 0 splitting the floor …
    cells[18:22, 20] = 0  # … with a 0.4 m door
    narrow = OccupancyGrid(grid.resolution, grid.origin, cells)
    robot = narrow.to_cell(-1.0, 0.0)
    far_side = narrow.to_cell(1.0, 0.0)
    assert reachable_from(narrow, *robot, robot_radius_m=0.1)[far_side]
    assert not reachable_from(narrow, *robot, robot_radius_m=0.3)[far_side]  # 0.6 m robot, 0.4 m door


def test_unknown_cells_block() -> None:
    grid = open_floor([(0.0, 0.0)], margin_m=1.0, resolution=0.1)
    cells = grid.cells.copy()
    cells[:, 10] = UNKNOWN
    unknown_wall = OccupancyGrid(grid.resolution, grid.origin, cells)
    assert not reachable_from(unknown_wall, 10, 2, 0.05)[10, 17]
    assert not line_of_sight(unknown_wall, unknown_wall.blocked(), (-0.5, 0.0), (0.5, 0.0))
    assert line_of_sight(unknown_wall, unknown_wall.blocked(), (-0.5, 0.0), (-0.2, 0.3))


def test_bresenham_walks_from_end_to_end_without_gaps() -> None:
    rows, columns = bresenham(0, 0, 3, 7)
    assert (rows[0], columns[0]) == (0, 0) and (rows[-1], columns[-1]) == (3, 7)
    steps = np.abs(np.diff(np.stack([rows, columns]), axis=1))
    assert steps.max() == 1 and len(rows) == 8


@pytest.mark.parametrize("radius_m", [0.1, 0.3, 0.45])
def test_free_regions_match_scipy_distances_and_labels(radius_m: float) -> None:
    from scipy import ndimage

    rng = np.random.default_rng(int(radius_m * 100))
    cells = np.where(rng.random((120, 90)) < 0.03, 100, 0).astype(np.int8)
    cells[40:44, :70] = 100  # a wall that splits the floor
    cells[rng.random(cells.shape) < 0.01] = -1
    grid = OccupancyGrid(0.05, (0.0, 0.0, 0.0), cells)
    reference, count = ndimage.label(ndimage.distance_transform_edt(~grid.blocked()) * grid.resolution > radius_m)
    regions = grid.free_regions(radius_m)
    assert np.array_equal(regions > 0, reference > 0)
    # The same partition, whatever the numbering: each region maps to exactly one of scipy's.
    pairs = {(int(a), int(b)) for a, b in zip(regions[regions > 0], reference[reference > 0])}
    assert len(pairs) == count == len({a for a, _ in pairs})


finite = st.floats(allow_nan=False, allow_infinity=False)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(finite, finite), min_size=1, max_size=3))
def test_an_open_floor_holds_its_points_in_at_most_a_million_cells_or_says_why_not(points: list[tuple[float, float]]) -> None:
    # Found by schemathesis: a person 7e16 m from the robot along x made a 1 × 10¹¹ floor (99 GiB).
    xs, ys = [p[0] for p in points], [p[1] for p in points]
    if max(max(xs) - min(xs), max(ys) - min(ys)) > OPEN_FLOOR_SPAN_M:
        with pytest.raises(MapError, match="apart"):
            open_floor(points)
        return
    floor = open_floor(points)
    assert floor.width * floor.height <= OPEN_FLOOR_SIDE_CELLS**2
    assert all(floor.contains(*floor.to_cell(x, y)) for x, y in points)
