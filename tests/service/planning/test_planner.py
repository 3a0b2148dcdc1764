from __future__ import annotations

import math
import time

import numpy as np
import pytest

from facing.service.planning.grid import OCCUPIED, OccupancyGrid, open_floor, reachable_from
from facing.service.planning.planner import (
    ORIENTATION_MULTIPLIER,
    RADIUS_MULTIPLIER,
    Pose2D,
    distance_terms,
    facing_from_observation,
    observed_class,
    plan,
    quaternion_from_yaw,
)


def with_cells(grid: OccupancyGrid, rows: slice, columns: slice, value: int = OCCUPIED) -> OccupancyGrid:
    cells = grid.cells.copy()
    cells[rows, columns] = value
    return OccupancyGrid(grid.resolution, grid.origin, cells)


def test_the_papers_tables() -> None:
    assert [ORIENTATION_MULTIPLIER[k] for k in range(8)] == [10.0, 1.0, 0.1, 0.01, 0.001, 0.01, 0.1, 1.0]
    assert RADIUS_MULTIPLIER == {0.5: 0.5, 1.0: 0.8, 1.5: 0.8, 2.0: 1.0}


def test_the_class_seen_from_in_front_is_0_and_from_behind_4() -> None:
    assert observed_class((3.0, 0.0), (2.0, 0.0), facing_yaw=0.0) == 0
    assert observed_class((1.0, 0.0), (2.0, 0.0), facing_yaw=0.0) == 4
    assert observed_class((2.0, 1.0), (2.0, 0.0), facing_yaw=0.0) == 6  # on their left: θ = 270°


def test_facing_from_what_the_robot_saw() -> None:
    # The robot at the origin sees a person at (2, 0) face on (θ = 0): they face the robot.
    assert facing_from_observation((2.0, 0.0), (0.0, 0.0), 0.0) == pytest.approx(math.pi)
    # Seen from behind (θ = 180°), they face away, along +x.
    assert math.cos(facing_from_observation((2.0, 0.0), (0.0, 0.0), 180.0)) == pytest.approx(1.0)


def test_nearer_candidates_score_more_and_the_farthest_is_not_zero() -> None:
    terms = distance_terms([(1.0, 0.0), (3.0, 0.0), (5.0, 0.0)], (0.0, 0.0))
    assert terms[0] > terms[1] > terms[2] > 0


def test_on_open_floor_the_robot_goes_in_front_of_the_person() -> None:
    person = Pose2D(2.0, 0.0, yaw=0.0)  # facing away from the robot
    result = plan(person, Pose2D(0.0, 0.0), open_floor([(2.0, 0.0)]))
    assert result.goal is not None and result.goal.observed_class == 0
    assert result.goal.x > 2.5 and abs(result.goal.y) < 0.01
    assert math.cos(result.goal.yaw) == pytest.approx(-1.0)  # looking back at the person
    assert len(result.candidates) == 4 * 16
    q = quaternion_from_yaw(result.goal.yaw)
    assert q["z"] ** 2 + q["w"] ** 2 == pytest.approx(1.0)


def test_a_wall_in_front_of_the_person_sends_the_robot_to_a_free_side() -> None:
    floor = open_floor([(2.0, 0.0)], margin_m=4.0, resolution=0.05)
    column = floor.to_cell(2.7, 0.0)[1]
    walled = with_cells(floor, slice(None), slice(column, column + 4))  # a wall 0.7 m in front, from x = 2.7 on
    result = plan(Pose2D(2.0, 0.0, yaw=0.0), Pose2D(0.0, 0.0), walled)
    assert result.goal is not None
    assert result.goal.x < 2.7 - 0.3  # never inside or behind the wall
    row, col = walled.to_cell(result.goal.x, result.goal.y)
    assert reachable_from(walled, *walled.to_cell(0.0, 0.0), 0.3)[row, col]
    assert result.goal.observed_class in (1, 7, 2, 6)  # the best that the wall leaves


def test_a_person_in_a_corner_facing_out_is_seen_from_in_front() -> None:
    floor = open_floor([(0.0, 0.0)], margin_m=3.0, resolution=0.05)
    corner = with_cells(with_cells(floor, slice(0, 20), slice(None)), slice(None), slice(0, 20))  # walls below y = −2, left of x = −2
    person = Pose2D(-1.6, -1.6, yaw=math.pi / 4)  # in the corner, facing out diagonally
    result = plan(person, Pose2D(1.5, -1.5), corner)
    assert result.goal is not None and result.goal.observed_class == 0
    assert not corner.blocked()[corner.to_cell(result.goal.x, result.goal.y)]


def test_no_reachable_candidate_is_a_clear_answer() -> None:
    floor = open_floor([(0.0, 0.0)], margin_m=3.0, resolution=0.05)
    # The robot is shut in a small room around (−2, −2), the person is elsewhere.
    room = with_cells(floor, slice(0, 30), slice(28, 30))
    room = with_cells(room, slice(28, 30), slice(0, 30))
    result = plan(Pose2D(1.5, 1.5, 0.0), Pose2D(-2.5, -2.5), room)
    assert result.goal is None and result.reason == "no_reachable_candidate" and result.score == 0.0
    assert all(c.occupancy == 0.0 for c in result.candidates)


def test_a_pillar_hides_the_person_from_the_candidates_behind_it() -> None:
    floor = open_floor([(0.0, 0.0)], margin_m=3.0, resolution=0.05)
    r, c = floor.to_cell(1.0, 0.0)
    pillar = with_cells(floor, slice(r - 2, r + 3), slice(c - 2, c + 3))
    result = plan(Pose2D(0.0, 0.0, yaw=0.0), Pose2D(-2.0, 0.0), pillar)
    behind = [cand for cand in result.candidates if cand.y == pytest.approx(0.0, abs=1e-9) and cand.x > 1.2]
    assert behind and all(cand.line_of_sight == 0.0 for cand in behind)
    assert result.goal is not None and result.goal.line_of_sight == 1.0


def test_planning_a_400_by_400_grid_is_fast_enough_to_measure() -> None:
    # Not a timing test (see bench); it checks that the size is handled and prints the time.
    grid = open_floor([(0.0, 0.0)], margin_m=10.0, resolution=0.05)
    assert grid.cells.shape == (400, 400)
    started = time.perf_counter()
    plan(Pose2D(1.0, 1.0, 0.3), Pose2D(-3.0, 2.0), grid)
    first = time.perf_counter()
    result = plan(Pose2D(-1.0, 2.0, 2.0), Pose2D(3.0, -2.0), grid)  # the map's free regions are kept
    print(f"plan on 400×400: first {(first - started) * 1000:.1f} ms, then {(time.perf_counter() - first) * 1000:.1f} ms")
    assert result.goal is not None and np.isfinite(result.score)
