"""The maps folder as the server loads it at start: every field checked as an upload's are, and its
ids remembered as the operator's (read-only to clients: tests/integration/test_attacks_maps.py)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from facing.core import errors
from facing.service.planning.grid import MapError, OccupancyGrid, save_map_server
from facing.service.planning.maps import MapStore


def folder_with(tmp_path: Path, **fields: object) -> Path:
    save_map_server(OccupancyGrid(0.1, (0.0, 0.0, 0.0), np.zeros((20, 20), dtype=np.int8)), tmp_path / "kitchen.yaml")
    meta = yaml.safe_load((tmp_path / "kitchen.yaml").read_text())
    (tmp_path / "kitchen.yaml").write_text(yaml.safe_dump({**meta, **fields}))
    return tmp_path


def test_the_folder_s_maps_are_loaded_and_remembered_as_the_operator_s(tmp_path: Path) -> None:
    store = MapStore.loaded(8, 10_000, folder_with(tmp_path))
    assert "kitchen" in store and store.from_folder("kitchen") and not store.from_folder("other")


@pytest.mark.parametrize(
    ("field", "value"),
    [("resolution", 0.0), ("resolution", float("nan")), ("origin", [float("inf"), 0.0, 0.0]), ("origin", [0, 0]), ("free_thresh", "abc")]
    + [("negate", 3), ("image", 5), ("image", "")],
)
def test_a_bad_field_in_the_folder_is_a_map_error_naming_file_and_field(tmp_path: Path, field: str, value: object) -> None:
    with pytest.raises(MapError, match=rf"kitchen\.yaml.*{field}|kitchen\.yaml.*not a readable"):
        MapStore.loaded(8, 10_000, folder_with(tmp_path, **{field: value}))


def grid_of(side: int) -> OccupancyGrid:
    return OccupancyGrid(0.1, (0.0, 0.0, 0.0), np.zeros((side, side), dtype=np.int8))


def test_the_store_holds_at_most_its_cells_together_and_a_replacement_counts_once() -> None:
    store = MapStore(8, 10_000, max_stored_cells=250)
    store.put("a", grid_of(10))
    store.put("b", grid_of(10))
    assert store.put("b", grid_of(12))  # 100 + 144 of 250: its old 100 cells are not counted twice
    with pytest.raises(errors.MapsFull, match=r"hold 244 cells and this one 100; together they may hold 250 \(planner.max_stored_cells\)"):
        store.put("c", grid_of(10))
    assert "c" not in store
    store.delete("a")
    store.put("c", grid_of(10))


def test_the_store_holds_at_most_its_count_of_maps() -> None:
    store = MapStore(2, 10_000)
    store.put("a", grid_of(2))
    store.put("b", grid_of(2))
    with pytest.raises(errors.MapsFull, match=r"2 maps are stored already \(planner.max_maps\)"):
        store.put("c", grid_of(2))
    store.put("b", grid_of(3))  # replacing one is not one more


def test_a_folder_past_the_store_s_cells_stops_the_start_naming_its_file(tmp_path: Path) -> None:
    with pytest.raises(MapError, match=r"kitchen\.yaml: .*planner\.max_stored_cells"):
        MapStore.loaded(8, 10_000, folder_with(tmp_path), max_stored_cells=100)
