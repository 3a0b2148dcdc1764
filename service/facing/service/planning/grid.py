"""Occupancy grids as ROS keeps them: ``nav_msgs/OccupancyGrid`` in JSON, or map_server's YAML + PGM.

Cell values: 0 free, 100 occupied, −1 unknown (0…100 in between is an occupancy probability;
anything above ``free_below`` counts as blocked, and so does unknown). Row 0 of ``data`` is the
row at the map's origin, and rows grow toward +y; a PGM image has its top row at the far +y
edge, so loading and saving flip it. The origin is the pose of cell (0, 0)'s outer corner in
the map frame, with a yaw.
"""

from __future__ import annotations

import io
import itertools
import math
import threading
import weakref
from collections import OrderedDict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import yaml
from numpy.typing import NDArray
from PIL import Image

FREE, OCCUPIED, UNKNOWN = 0, 100, -1


class MapError(ValueError):
    """A map that cannot be read: the message says what is wrong."""


class MapFieldError(MapError):
    """A map field whose value is refused: its name, the value and what it must be (the API's 422)."""

    def __init__(self, name: str, value: object, must_be: str) -> None:
        shown = repr(value)
        super().__init__(f"{name} must be {must_be}, not {shown if len(shown) <= 80 else shown[:77] + '...'}")
        self.name = name


MAX_RESOLUTION_M = 10.0  # metres per cell: a cell wider than any robot plans nothing


REGION_BAND_ROWS = 256  # rows of a map's distances compared at once in float64: 8 MiB of a 4096-wide map


class RegionCache:
    """The free regions of the planner's grids by (grid, robot radius), least recently used out once
    they hold more than ``max_bytes``: a stored 4096² map keeps 64 MB per radius asked for, and a
    client asking for a new radius each time would otherwise fill the server's memory. Regions larger
    than the whole bound are computed and not kept. Shared by every thread that plans."""

    def __init__(self, max_bytes: int) -> None:
        self.max_bytes = max_bytes
        self.entries: OrderedDict[tuple[int, float], NDArray[np.int32]] = OrderedDict()
        self.bytes = 0
        self.lock = threading.Lock()

    def resize(self, max_bytes: int) -> None:
        with self.lock:
            self.max_bytes = max_bytes
            self._evict()

    def get(self, key: tuple[int, float]) -> NDArray[np.int32] | None:
        with self.lock:
            regions = self.entries.get(key)
            if regions is not None:
                self.entries.move_to_end(key)
            return regions

    def put(self, key: tuple[int, float], regions: NDArray[np.int32]) -> None:
        with self.lock:
            if regions.nbytes > self.max_bytes:
                return
            old = self.entries.pop(key, None)
            self.bytes += regions.nbytes - (0 if old is None else old.nbytes)
            self.entries[key] = regions
            self._evict()

    def forget(self, grid_key: int) -> None:
        """Every radius of a grid that is gone."""
        with self.lock:
            for key in [k for k in self.entries if k[0] == grid_key]:
                self.bytes -= self.entries.pop(key).nbytes

    def _evict(self) -> None:
        while self.bytes > self.max_bytes and self.entries:
            _, regions = self.entries.popitem(last=False)
            self.bytes -= regions.nbytes


# The server sizes it from ``planner.grid_cache_bytes`` as it starts (serving/http/app.py).
REGION_CACHE = RegionCache(256 * 1024 * 1024)
_grid_keys = itertools.count()


@dataclass(frozen=True)
class OccupancyGrid:
    resolution: float  # metres per cell
    origin: tuple[float, float, float]  # x, y, yaw of cell (0, 0)'s corner in the map frame
    cells: NDArray[np.int8]  # height × width, row 0 at the origin
    # Free regions per robot radius are kept in REGION_CACHE under this key, bounded there by bytes:
    # a stored map is planned on many times, but not with every radius a client may send.
    _key: int = field(default_factory=lambda: next(_grid_keys), compare=False, repr=False)
    _masks: dict[str, NDArray[np.bool_]] = field(default_factory=dict, compare=False, repr=False)

    def __post_init__(self) -> None:
        # A grid deleted (or a plan's inline map done with) takes its regions out of the cache with it.
        weakref.finalize(self, REGION_CACHE.forget, self._key)

    @property
    def width(self) -> int:
        return int(self.cells.shape[1])

    @property
    def height(self) -> int:
        return int(self.cells.shape[0])

    def to_cell(self, x: float, y: float) -> tuple[int, int]:
        """(row, column) of the cell holding map point (x, y); may lie outside the grid."""
        ox, oy, yaw = self.origin
        dx, dy = x - ox, y - oy
        c, s = math.cos(yaw), math.sin(yaw)
        gx, gy = c * dx + s * dy, -s * dx + c * dy
        return math.floor(gy / self.resolution), math.floor(gx / self.resolution)

    def to_point(self, row: int, column: int) -> tuple[float, float]:
        """Map coordinates of a cell's centre."""
        ox, oy, yaw = self.origin
        gx, gy = (column + 0.5) * self.resolution, (row + 0.5) * self.resolution
        c, s = math.cos(yaw), math.sin(yaw)
        return ox + c * gx - s * gy, oy + s * gx + c * gy

    def contains(self, row: int, column: int) -> bool:
        return 0 <= row < self.height and 0 <= column < self.width

    def blocked(self) -> NDArray[np.bool_]:
        """Cells a robot may not enter or see through: occupied (≥ 50) or unknown. Kept once made."""
        if "blocked" not in self._masks:
            self._masks["blocked"] = (self.cells < 0) | (self.cells >= 50)
        return self._masks["blocked"]

    def free_regions(self, robot_radius_m: float) -> NDArray[np.int32]:
        """Connected regions (4-connected, labels ≥ 1) of the cells where the robot's centre may be:
        blocked cells inflated by its radius. 0 marks cells too close to something blocked."""
        cached = REGION_CACHE.get((self._key, robot_radius_m))
        if cached is None:
            # OpenCV's exact Euclidean transform gives scipy's distances (to 1e-5 px) in a quarter
            # of the time, which keeps the first plan on a new 400×400 map under 5 ms.
            clearance_px = cv2.distanceTransform((~self.blocked()).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
            # In float64, as scipy's were: cells exactly one radius away fall as they always did. A
            # band of rows at a time, and each array dropped once used: a whole float64 copy of a
            # 4096² map's distances was 128 MiB, and the first plan on it peaked at 224 MiB.
            inside = np.empty(clearance_px.shape, dtype=np.uint8)
            for row in range(0, clearance_px.shape[0], REGION_BAND_ROWS):
                band = clearance_px[row : row + REGION_BAND_ROWS]
                inside[row : row + REGION_BAND_ROWS] = band.astype(np.float64) * self.resolution > robot_radius_m
            del clearance_px
            _, regions = cv2.connectedComponents(inside, connectivity=4, ltype=cv2.CV_32S)
            cached = np.asarray(regions, dtype=np.int32)
            REGION_CACHE.put((self._key, robot_radius_m), cached)
        return cached

    def to_json(self) -> dict[str, Any]:
        return {
            "resolution": self.resolution,
            "origin": list(self.origin),
            "width": self.width,
            "height": self.height,
            "data": self.cells.reshape(-1).astype(int).tolist(),
        }


OPEN_FLOOR_SIDE_CELLS = 1000  # so an open floor holds at most a million cells
OPEN_FLOOR_SPAN_M = 1000.0  # the farthest apart the points of an open floor may be


def open_floor(points: list[tuple[float, float]], margin_m: float = 3.0, resolution: float = 0.05) -> OccupancyGrid:
    """A free rectangle around ``points`` (the person and the robot) with ``margin_m`` all round:
    the map of a plan that gives none. Coarser cells for far-apart points keep each side within
    ``OPEN_FLOOR_SIDE_CELLS`` (a bound on the area alone let a long thin floor take 10¹¹ cells);
    points more than ``OPEN_FLOOR_SPAN_M`` apart, where a cell would outgrow the robot, are a MapError."""
    xs, ys = [p[0] for p in points], [p[1] for p in points]
    span_m = max(max(xs) - min(xs), max(ys) - min(ys))
    if not span_m <= OPEN_FLOOR_SPAN_M:
        raise MapError(
            f"the person and the robot are {span_m:.4g} m apart; without a map they may be at most {OPEN_FLOOR_SPAN_M:g} m apart"
        )
    width_m, height_m = max(xs) - min(xs) + 2 * margin_m, max(ys) - min(ys) + 2 * margin_m
    resolution = max(resolution, width_m / OPEN_FLOOR_SIDE_CELLS, height_m / OPEN_FLOOR_SIDE_CELLS)
    shape = (int(math.ceil(height_m / resolution)), int(math.ceil(width_m / resolution)))
    return OccupancyGrid(resolution, (min(xs) - margin_m, min(ys) - margin_m, 0.0), np.zeros(shape, dtype=np.int8))


def _number(name: str, value: object) -> float:
    """A map field as a finite float, or a MapFieldError naming it. map_server reads its YAML with
    yaml-cpp, which takes ``1e-2`` as a number where PyYAML gives the string '1e-2': a string that
    parses as a number is taken as one."""
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise MapFieldError(name, value, "a number")
    try:
        number = float(value)
    except (ValueError, OverflowError):
        raise MapFieldError(name, value, "a number") from None
    if not math.isfinite(number):
        raise MapFieldError(name, value, "a finite number")
    return number


def check_resolution(value: object) -> float:
    resolution = _number("resolution", value)
    if not 0 < resolution <= MAX_RESOLUTION_M:
        raise MapFieldError("resolution", value, f"in (0, {MAX_RESOLUTION_M:g}] metres per cell")
    return resolution


def check_origin(value: object) -> tuple[float, float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        raise MapFieldError("origin", value, "[x, y, yaw]: exactly three finite numbers")
    x, y, yaw = (_number(f"origin[{i}]", v) for i, v in enumerate(value))
    return x, y, yaw


def trinary_thresholds(meta: dict[Any, Any]) -> tuple[bool, float, float]:
    """negate, free_thresh and occupied_thresh as map_server takes them: negate 0 or 1, the
    thresholds in [0, 1] with free below occupied (map_server refuses the rest too)."""
    negate = meta.get("negate", 0)
    if isinstance(negate, bool) or negate not in (0, 1):
        raise MapFieldError("negate", negate, "0 or 1")
    free, occupied = (_number(k, meta.get(k, d)) for k, d in (("free_thresh", 0.196), ("occupied_thresh", 0.65)))
    for name, threshold in (("free_thresh", free), ("occupied_thresh", occupied)):
        if not 0 <= threshold <= 1:
            raise MapFieldError(name, meta.get(name), "in [0, 1]")
    if not free < occupied:
        raise MapFieldError("free_thresh", meta.get("free_thresh"), f"below occupied_thresh ({occupied:g})")
    return bool(negate), free, occupied


def grid_from_message(message: dict[str, Any], max_cells: int) -> OccupancyGrid:
    """A grid from a ``nav_msgs/OccupancyGrid``-shaped dict (already type-checked by the API)."""
    width, height, data = int(message["width"]), int(message["height"]), message["data"]
    if width <= 0 or height <= 0:
        raise MapError(f"width and height must be positive, not {width}×{height}")
    if width * height > max_cells:
        raise MapError(f"the map has {width * height} cells; at most {max_cells} are accepted")
    if len(data) != width * height:
        raise MapError(f"data has {len(data)} cells but width × height is {width * height}")
    cells = np.asarray(data, dtype=np.int64)
    if ((cells < -1) | (cells > 100)).any():
        raise MapError("cells must be −1 (unknown) or 0…100 (occupancy)")
    origin = check_origin(message.get("origin", (0.0, 0.0, 0.0)))
    resolution = check_resolution(message["resolution"])
    return OccupancyGrid(resolution, origin, cells.reshape(height, width).astype(np.int8))


def grid_from_map_server(yaml_text: str, image_bytes: bytes, max_cells: int) -> OccupancyGrid:
    """A grid from map_server's YAML and its image (PGM or PNG), in its 'trinary' mode. Every field
    is checked before the image is decoded, so a bad one costs nothing and never reaches a plan."""
    try:
        meta = yaml.safe_load(yaml_text)
    except yaml.YAMLError as exc:
        raise MapError(f"the map YAML does not parse: {exc}") from exc
    if not isinstance(meta, dict) or "resolution" not in meta or "origin" not in meta:
        raise MapError("the map YAML needs at least 'resolution' and 'origin'")
    resolution, origin = check_resolution(meta["resolution"]), check_origin(meta["origin"])
    negate, free_thresh, occupied_thresh = trinary_thresholds(meta)
    try:
        with Image.open(io.BytesIO(image_bytes)) as image:
            if image.width * image.height > max_cells:
                raise MapError(f"the map has {image.width * image.height} cells; at most {max_cells} are accepted")
            pixels = np.asarray(image.convert("L"), dtype=np.uint8)
    except (OSError, ValueError, Image.DecompressionBombError) as exc:
        raise MapError(f"the map image does not decode: {exc}") from exc
    # One cell value per grey level, looked up: the image's 16 M pixels of a 4096² map never become
    # floats (that took 384 MB and most of a second).
    levels = np.arange(256, dtype=np.float64)
    occupancy = levels / 255.0 if negate else (255.0 - levels) / 255.0
    table = np.full(256, UNKNOWN, dtype=np.int8)
    table[occupancy > occupied_thresh] = OCCUPIED
    table[occupancy < free_thresh] = FREE
    return OccupancyGrid(resolution, origin, np.ascontiguousarray(table[pixels][::-1]))


def load_map_server(yaml_path: Path, max_cells: int = 4096 * 4096) -> OccupancyGrid:
    """A map_server map from its YAML file (and the image it names, beside it unless absolute)."""
    try:
        text = yaml_path.read_text()
        meta = yaml.safe_load(text)
        if not isinstance(meta, dict) or not isinstance(meta.get("image"), str):
            raise MapError("the map YAML needs 'image': the image file's name")
        image = Path(meta["image"])
        image_path = image if image.is_absolute() else yaml_path.parent / image
        return grid_from_map_server(text, image_path.read_bytes(), max_cells)
    except MapError as exc:
        raise MapError(f"{yaml_path}: {exc}") from exc
    except (OSError, ValueError, yaml.YAMLError) as exc:
        raise MapError(f"{yaml_path} is not a readable map_server map: {exc}") from exc


def map_picture(grid: OccupancyGrid) -> NDArray[np.uint8]:
    """The map as map_server draws it: free white (254), occupied black (0), unknown grey (205),
    the top row at the far +y edge (the grid's last row)."""
    pixels = np.full(grid.cells.shape, 205, dtype=np.uint8)
    pixels[grid.cells == FREE] = 254
    pixels[grid.cells >= 65] = 0
    return np.ascontiguousarray(pixels[::-1])


def save_map_server(grid: OccupancyGrid, yaml_path: Path) -> None:
    """map_server's files: ``map_picture`` as PGM, and its YAML."""
    image_path = yaml_path.with_suffix(".pgm")
    Image.fromarray(map_picture(grid)).save(image_path)
    meta = {
        "image": image_path.name,
        "resolution": grid.resolution,
        "origin": list(grid.origin),
        "negate": 0,
        "occupied_thresh": 0.65,
        "free_thresh": 0.196,
        "mode": "trinary",
    }
    yaml_path.write_text(yaml.safe_dump(meta, sort_keys=False))


def robot_region(grid: OccupancyGrid, row: int, column: int, robot_radius_m: float) -> int:
    """The label in ``grid.free_regions(robot_radius_m)`` of the region a robot at (row, column) can
    drive in; 0 when there is none. A robot parked closer to a wall than its radius may still
    drive away from it: it gets the region nearest to it within its radius."""
    if not grid.contains(row, column):
        return 0
    regions = grid.free_regions(robot_radius_m)
    label = int(regions[row, column])
    if label == 0:
        reach = int(math.ceil(robot_radius_m / grid.resolution)) + 1
        window = regions[max(0, row - reach) : row + reach + 1, max(0, column - reach) : column + reach + 1]
        near = window[window > 0]
        label = int(np.bincount(near).argmax()) if len(near) else 0
    return label


def reachable_from(grid: OccupancyGrid, row: int, column: int, robot_radius_m: float) -> NDArray[np.bool_]:
    """Cells the robot's centre can reach from (row, column) without its body touching a blocked
    cell: blocked cells inflated by the robot's radius, then the robot's region of what is left."""
    label = robot_region(grid, row, column, robot_radius_m)
    reachable = grid.free_regions(robot_radius_m) == label if label else np.zeros(grid.cells.shape, dtype=np.bool_)
    if grid.contains(row, column):
        reachable[row, column] = True
    return np.asarray(reachable, dtype=np.bool_)


def bresenham(r0: int, c0: int, r1: int, c1: int) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """The cells of the grid line from (r0, c0) to (r1, c1), both ends included."""
    rows, columns = [], []
    dr, dc = abs(r1 - r0), -abs(c1 - c0)
    step_r, step_c = (1 if r0 < r1 else -1), (1 if c0 < c1 else -1)
    error = dr + dc
    r, c = r0, c0
    while True:
        rows.append(r)
        columns.append(c)
        if r == r1 and c == c1:
            break
        twice = 2 * error
        if twice >= dc:
            error += dc
            r += step_r
        if twice <= dr:
            error += dr
            c += step_c
    return np.array(rows), np.array(columns)


def line_of_sight(grid: OccupancyGrid, blocked: NDArray[np.bool_], start: tuple[float, float], end: tuple[float, float]) -> bool:
    """True when no blocked cell (occupied or unknown) lies on the line between two map points."""
    r0, c0 = grid.to_cell(*start)
    r1, c1 = grid.to_cell(*end)
    if not (grid.contains(r0, c0) and grid.contains(r1, c1)):
        return False
    rows, columns = bresenham(r0, c0, r1, c1)
    return not bool(blocked[rows, columns].any())
