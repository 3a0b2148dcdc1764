"""The planner's regions, kept by (grid, radius) and bounded by bytes: least recently used out."""

from __future__ import annotations

import gc
from collections.abc import Iterator

import numpy as np
import pytest

from facing.service.planning import grid as grid_module
from facing.service.planning.grid import OccupancyGrid, RegionCache


@pytest.fixture
def cache(monkeypatch: pytest.MonkeyPatch) -> Iterator[RegionCache]:
    """A small cache in place of the server's (each 20 × 20 grid's regions take 1600 bytes)."""
    small = RegionCache(3 * 1600)
    monkeypatch.setattr(grid_module, "REGION_CACHE", small)
    yield small


def walled() -> OccupancyGrid:
    cells = np.zeros((20, 20), dtype=np.int8)
    cells[:, 10] = 100
    return OccupancyGrid(0.1, (0.0, 0.0, 0.0), cells)


def test_radii_beyond_the_bound_push_out_the_least_recently_used(cache: RegionCache) -> None:
    grid = walled()
    first = grid.free_regions(0.1)
    for radius in (0.2, 0.3):
        grid.free_regions(radius)
    assert grid.free_regions(0.1) is first  # kept, and now the most recent
    grid.free_regions(0.4)  # a fourth: 0.2, the least recently used, goes
    assert cache.bytes <= cache.max_bytes and len(cache.entries) == 3
    assert {radius for _, radius in cache.entries} == {0.1, 0.3, 0.4}
    again = grid.free_regions(0.2)
    assert np.array_equal(again, walled().free_regions(0.2))  # recomputed, the same


def test_many_radii_never_hold_more_than_the_bound(cache: RegionCache) -> None:
    grid = walled()
    for k in range(1, 40):
        grid.free_regions(k / 100)
        assert cache.bytes <= cache.max_bytes
    assert cache.bytes == sum(r.nbytes for r in cache.entries.values())


def test_regions_larger_than_the_whole_bound_are_computed_and_not_kept(cache: RegionCache) -> None:
    cache.resize(100)
    assert cache.entries == {} and cache.bytes == 0
    grid = walled()
    assert grid.free_regions(0.1).shape == (20, 20)
    assert cache.bytes == 0


def test_a_grid_gone_takes_its_regions_with_it(cache: RegionCache) -> None:
    grid = walled()
    grid.free_regions(0.1)
    assert cache.bytes == 1600
    del grid
    gc.collect()
    assert cache.bytes == 0 and not cache.entries
