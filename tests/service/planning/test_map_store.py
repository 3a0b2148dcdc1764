"""The maps folder as the server loads it at start: every field checked as an upload's are, and its
ids remembered as the operator's (read-only to clients: tests/integration/test_attacks_maps.py)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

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
