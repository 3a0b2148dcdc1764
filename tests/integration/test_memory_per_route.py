"""What one request costs in memory on each route, at the largest input the settings accept, against
a real server on loopback: its resident set's peak during the request over what it held before it
(the peak reset first, through ``/proc/PID/clear_refs``). Each must stay within the bound that
docs/limits.md and the README state per request: ``FRAME_SLOT_MIB`` for what one frame slot holds."""

from __future__ import annotations

import json
from collections.abc import Callable, Iterator
from pathlib import Path

import cv2
import httpx
import pytest

from facing.bench.memory import rss_mib
from facing.service.config.memory import FRAME_SLOT_MIB
from tests.frames import frame_rgb
from tests.integration.conftest import start_server, stop, wait_ready
from tests.integration.test_attacks_maps import GOOD, files, inline_plan, png

pytestmark = pytest.mark.slow

SIDE = 4096  # limits.max_pixels and planner.max_map_cells are 4096² by default


@pytest.fixture(scope="module")
def server() -> Iterator[tuple[httpx.Client, int]]:
    process, url = start_server([])
    try:
        wait_ready(process, url)
        with httpx.Client(base_url=url, timeout=300) as client:
            yield client, process.pid
    finally:
        stop(process)


def peak_rise_mib(pid: int, request: Callable[[], httpx.Response]) -> float:
    """The request's peak resident memory over the server's resident memory before it."""
    Path(f"/proc/{pid}/clear_refs").write_text("5")  # the high-water mark back to what is resident now
    before = rss_mib(pid)
    response = request()
    assert response.status_code in (200, 201), response.text
    return rss_mib(pid, "VmHWM") - before


def camera_jpeg(side: int) -> bytes:
    """A vtest.avi frame blown up to ``side`` × ``side``: a camera's JPEG at the largest size accepted."""
    return cv2.imencode(".jpg", cv2.resize(frame_rgb(), (side, side)), [cv2.IMWRITE_JPEG_QUALITY, 90])[1].tobytes()


def test_each_route_costs_at_most_one_frame_slot_s_bound_per_request(server: tuple[httpx.Client, int]) -> None:
    client, pid = server
    frame = camera_jpeg(SIDE)
    crop = camera_jpeg(SIDE // 2)  # four of them: the summed bound of /v1/crops, one frame's pixels
    limit = 512 * 1024  # limits.max_json_bytes
    side = int(((limit - 400) / 2) ** 0.5)
    json_map = json.loads(inline_plan(side))["map"]
    plan = {"person": {"x": 50.0, "y": 50.0, "facing_yaw": 0.0}, "robot": {"x": 40.0, "y": 50.0}, "map_id": "big"}
    requests: dict[str, Callable[[], httpx.Response]] = {
        "POST /v1/frames, a 4096² JPEG": lambda: client.post("/v1/frames", content=frame, headers={"Content-Type": "image/jpeg"}),
        "POST /v1/crops, four 2048² JPEGs": lambda: client.post("/v1/crops", files=[("images", ("c.jpg", crop, "image/jpeg"))] * 4),
        "PUT /v1/maps, a 4096² map_server map": lambda: client.put("/v1/maps/big", files=files(GOOD, png(SIDE))),
        "POST /v1/plan, first on that map": lambda: client.post("/v1/plan", json=plan),
        "POST /v1/plan, an inline map within max_json_bytes": lambda: client.post(
            "/v1/plan", content=inline_plan(side), headers={"Content-Type": "application/json"}
        ),
        "PUT /v1/maps, a JSON map within max_json_bytes": lambda: client.put("/v1/maps/json", json=json_map),
    }
    rises = {what: peak_rise_mib(pid, request) for what, request in requests.items()}
    for what, rise in rises.items():
        print(f"{what}: peak {rise:.0f} MiB over the server's resident set before it")
    assert all(rise <= FRAME_SLOT_MIB for rise in rises.values()), rises
