"""Maps as an attacker sends them, on a real server over loopback: bad fields are a 422 and never
stored, the operator's folder maps are read-only, parsing big maps leaves the event loop free, and
many robot radii do not grow the planner's memory past ``planner.grid_cache_bytes``."""

from __future__ import annotations

import io
import threading
from collections.abc import Iterator
from pathlib import Path

import httpx
import numpy as np
import pytest
import yaml
from PIL import Image

from facing.bench.probe import HealthProbes
from facing.service.planning.grid import OccupancyGrid, save_map_server
from tests.integration.conftest import running_server, start_server, stop, wait_ready

pytestmark = pytest.mark.slow

GOOD = {"resolution": 0.05, "origin": [0.0, 0.0, 0.0], "negate": 0, "occupied_thresh": 0.65, "free_thresh": 0.196}
# /healthz's p99 beside four big map uploads: 50 ms is the goal (docs/limits.md records what was
# measured); this shared 2-core machine runs the uploads, the server and the poller at once.
HEALTHZ_P99_MS = 150.0


def png(side: int) -> bytes:
    """A free map of side × side cells with a wall across it: a 4096² one is about 10 KB of PNG."""
    pixels = np.full((side, side), 254, dtype=np.uint8)
    pixels[:, side // 2] = 0
    out = io.BytesIO()
    Image.fromarray(pixels).save(out, format="PNG")
    return out.getvalue()


def files(meta: dict[str, object], image: bytes) -> dict[str, tuple[str, bytes]]:
    return {"yaml": ("map.yaml", yaml.safe_dump({"image": "map.png", **meta}).encode()), "image": ("map.png", image)}


@pytest.mark.parametrize(
    ("field", "value"),
    [("resolution", 0), ("resolution", float("nan")), ("resolution", -1), ("origin", [float("inf"), 0, 0]), ("origin", [0, 0])]
    + [("origin", 5), ("free_thresh", "abc")],
)
def test_a_bad_map_field_is_a_422_and_nothing_is_stored(http: httpx.Client, field: str, value: object) -> None:
    response = http.put("/v1/maps/attack", files=files({**GOOD, field: value}, png(40)))
    assert response.status_code == 422, response.text
    assert field in response.json()["error"]["message"] and response.json()["error"]["code"] == "invalid_parameter"
    assert http.get("/v1/maps/attack").status_code == 404
    plan = {"person": {"x": 1.0, "y": 1.0, "facing_yaw": 0.0}, "robot": {"x": 0.5, "y": 0.5}}
    assert http.post("/v1/plan", json=plan).status_code == 200


@pytest.fixture(scope="module")
def folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    directory = tmp_path_factory.mktemp("maps")
    save_map_server(OccupancyGrid(0.1, (0.0, 0.0, 0.0), np.zeros((40, 40), dtype=np.int8)), directory / "kitchen.yaml")
    return directory


def test_the_maps_folder_is_read_only_to_clients(folder: Path) -> None:
    with running_server(["--planner.maps-dir", str(folder)]) as url:
        put = httpx.put(f"{url}/v1/maps/kitchen", files=files(GOOD, png(40)))
        assert put.status_code == 409 and "read-only" in put.json()["error"]["message"], put.text
        delete = httpx.delete(f"{url}/v1/maps/kitchen")
        assert delete.status_code == 409, delete.text
        assert httpx.get(f"{url}/v1/maps/kitchen").json()["width"] == 40  # still the operator's map
        assert httpx.put(f"{url}/v1/maps/mine", files=files(GOOD, png(40))).status_code == 201  # other ids as before


def test_the_maps_folder_may_be_replaced_where_the_operator_says_so(folder: Path) -> None:
    with running_server(["--planner.maps-dir", str(folder)], env={"FACING_PLANNER__REPLACE_FOLDER_MAPS": "true"}) as url:
        assert httpx.put(f"{url}/v1/maps/kitchen", files=files(GOOD, png(40))).status_code == 200
        assert httpx.delete(f"{url}/v1/maps/kitchen").status_code == 204


def test_big_map_uploads_leave_healthz_answering(http: httpx.Client, server_url: str) -> None:
    big = png(4096)
    statuses: list[int] = []

    def upload(k: int) -> None:
        with httpx.Client(base_url=server_url, timeout=120) as client:
            for _ in range(2):
                statuses.append(client.put(f"/v1/maps/big-{k}", files=files(GOOD, big)).status_code)

    uploaders = [threading.Thread(target=upload, args=(k,)) for k in range(4)]
    try:
        with HealthProbes(server_url) as probes:
            for thread in uploaders:
                thread.start()
            for thread in uploaders:
                thread.join(timeout=300)
    finally:
        for k in range(4):
            http.delete(f"/v1/maps/big-{k}")
    p99 = probes.p99_ms()
    print(f"four {len(big)}-byte 4096² map uploads, twice each: /healthz p99 {p99:.1f} ms over {len(probes.latencies_ms)} probes")
    assert probes.failures == 0
    assert sorted(set(statuses)) in ([200, 201], [201]) and len(statuses) == 8, statuses
    assert p99 <= HEALTHZ_P99_MS, f"/healthz p99 {p99:.0f} ms beside the uploads"


def rss_bytes(pid: int) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) * 1024
    raise AssertionError("no VmRSS")


@pytest.fixture(scope="module")
def small_cache_server() -> Iterator[tuple[str, int]]:
    bound = 128 * 1024 * 1024  # two 4096² maps' regions (64 MB each)
    process, url = start_server([], env={"FACING_PLANNER__GRID_CACHE_BYTES": str(bound)})
    try:
        wait_ready(process, url)
        yield url, process.pid
    finally:
        stop(process)


def test_twelve_robot_radii_do_not_grow_memory_past_the_cache_bound(small_cache_server: tuple[str, int]) -> None:
    url, pid = small_cache_server
    bound = 128 * 1024 * 1024
    with httpx.Client(base_url=url, timeout=120) as client:
        assert client.put("/v1/maps/big", files=files(GOOD, png(4096))).status_code == 201

        def plan(radius: float) -> None:
            body = {"person": {"x": 50.0, "y": 50.0, "facing_yaw": 0.0}, "robot": {"x": 40.0, "y": 50.0}, "map_id": "big"}
            assert client.post("/v1/plan", json={**body, "robot_radius_m": radius}).status_code == 200

        plan(0.2)
        before = rss_bytes(pid)
        for k in range(12):
            plan(0.25 + k * 0.05)
        grown = rss_bytes(pid) - before
    # Without the bound each radius kept 64 MB: twelve grew the server by 768 MB. The slack is the
    # planner's scratch of one plan, which the allocator may keep.
    print(f"twelve radii on a 4096² map grew the server's RSS by {grown / 2**20:.0f} MiB (bound {bound / 2**20:.0f} MiB)")
    assert grown <= bound + 256 * 1024 * 1024


def inline_plan(side: int) -> bytes:
    """A plan's JSON with an inline ``side`` × ``side`` map of free cells (each cell "0," in JSON)."""
    grid = {"resolution": 0.05, "origin": [-side * 0.025, -side * 0.025, 0.0], "width": side, "height": side, "data": [0] * (side * side)}
    import json

    body = {"person": {"x": 1.0, "y": 0.0, "facing_yaw": 3.1}, "robot": {"x": 0.0, "y": 0.0, "yaw": 0.0}, "map": grid}
    return json.dumps(body, separators=(",", ":")).encode()


def test_an_inline_map_past_the_json_limit_is_refused_and_plans_within_it_leave_healthz_answering(
    http: httpx.Client, server_url: str
) -> None:
    """JSON parses holding Python's lock, so its size is what bounds the stall: a 5.9 MB inline map
    raised /healthz's p99 past 0.5 s four at a time; one past limits.max_json_bytes is refused."""
    limit = 512 * 1024
    too_big = inline_plan(1400)  # 3.9 MB
    refused = http.post("/v1/plan", content=too_big, headers={"Content-Type": "application/json"})
    assert refused.status_code == 413 and "yaml and image" in refused.json()["error"]["message"]
    side = int(((limit - 400) / 2) ** 0.5)  # about two bytes a cell: the largest square map within the limit
    within = inline_plan(side)
    assert len(within) <= limit
    statuses: list[int] = []

    def plan() -> None:
        with httpx.Client(base_url=server_url, timeout=120) as client:
            for _ in range(3):
                statuses.append(client.post("/v1/plan", content=within, headers={"Content-Type": "application/json"}).status_code)

    planners = [threading.Thread(target=plan) for _ in range(4)]
    with HealthProbes(server_url) as probes:
        for thread in planners:
            thread.start()
        for thread in planners:
            thread.join(timeout=300)
    p99 = probes.p99_ms()
    print(
        f"four plans with a {side}² inline map ({len(within)} bytes), three each: /healthz p99 {p99:.1f} ms over {len(probes.latencies_ms)} probes"
    )
    assert probes.failures == 0
    assert statuses == [200] * 12, statuses
    assert p99 <= HEALTHZ_P99_MS, f"/healthz p99 {p99:.0f} ms beside the plans"
