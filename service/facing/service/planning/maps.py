"""The maps the planner plans on, stored in memory by id (``PUT /v1/maps/{id}``, ``--planner.maps-dir``)."""

from __future__ import annotations

import re
import threading
from dataclasses import dataclass, field
from pathlib import Path

from facing.core import errors
from facing.service.planning.grid import MapError, OccupancyGrid, load_map_server

MAP_ID_PATTERN = r"^[A-Za-z0-9_.-]{1,64}$"


def check_map_id(map_id: str) -> None:
    if not re.fullmatch(MAP_ID_PATTERN, map_id):
        raise errors.InvalidParameter("a map id is 1–64 letters, digits, '.', '_' or '-'")


@dataclass
class MapStore:
    """Maps by id, in memory; at most ``limit`` of them, and at most ``max_stored_cells`` cells
    together. A stored map holds two bytes a cell (its cells, and the blocked-cells mask the planner
    makes once), so the cells bound the store's memory where the count alone did not: 32 maps of
    4096 × 4096 cells, 10 KB of PNG each, are 1 GiB."""

    limit: int
    max_cells: int
    max_stored_cells: int = 4 * 4096 * 4096
    maps: dict[str, OccupancyGrid] = field(default_factory=dict)
    lock: threading.Lock = field(default_factory=threading.Lock)
    # The ids loaded from the maps folder: the operator's maps, which clients may not replace or
    # delete unless ``planner.replace_folder_maps`` lets them (the HTTP layer answers 409).
    folder_ids: set[str] = field(default_factory=set)

    @classmethod
    def loaded(cls, limit: int, max_cells: int, directory: Path | None = None, max_stored_cells: int = 4 * 4096 * 4096) -> MapStore:
        """The store, with the maps of ``directory`` in it; a bad map file, or maps past the store's
        bounds, raise MapError."""
        store = cls(limit, max_cells, max_stored_cells)
        if directory is not None:
            store.load_directory(directory)
        return store

    def __contains__(self, map_id: object) -> bool:
        return map_id in self.maps

    def from_folder(self, map_id: str) -> bool:
        return map_id in self.folder_ids

    def put(self, map_id: str, grid: OccupancyGrid) -> bool:
        """Store a map; True when it replaced one of the same id."""
        with self.lock:
            replaced = map_id in self.maps
            if not replaced and len(self.maps) >= self.limit:
                raise errors.MapsFull(f"{self.limit} maps are stored already (planner.max_maps); delete one first")
            others = sum(stored.cells.size for key, stored in self.maps.items() if key != map_id)
            if others + grid.cells.size > self.max_stored_cells:
                raise errors.MapsFull(
                    f"the stored maps hold {others} cells and this one {grid.cells.size}; together they may hold "
                    f"{self.max_stored_cells} (planner.max_stored_cells): delete a map first"
                )
            self.maps[map_id] = grid
            return replaced

    def get(self, map_id: str) -> OccupancyGrid:
        grid = self.maps.get(map_id)
        if grid is None:
            raise errors.NotFound(f"no map {map_id!r}: store it with PUT /v1/maps/{map_id}")
        return grid

    def delete(self, map_id: str) -> None:
        self.get(map_id)
        with self.lock:
            self.maps.pop(map_id, None)

    def sorted_items(self) -> list[tuple[str, OccupancyGrid]]:
        with self.lock:
            return sorted(self.maps.items())

    def load_directory(self, directory: Path) -> list[str]:
        """Every map_server YAML in ``directory``, by file stem."""
        loaded = []
        for path in sorted(directory.glob("*.yaml")):
            try:
                self.put(path.stem, load_map_server(path, self.max_cells))
            except errors.MapsFull as exc:
                raise MapError(f"{path}: {exc}") from None
            self.folder_ids.add(path.stem)
            loaded.append(path.stem)
        return loaded
