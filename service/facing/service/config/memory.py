"""The server's memory bound at given settings: what docs/limits.md states, as a figure for the
start-up log, the manifests' test and the tests that hold the server to it."""

from __future__ import annotations

from facing.service.config.settings import Settings

MIB = 2**20
IDLE_MIB = 325  # the server with the bundled models after start (/proc/PID/status; docs/limits.md)
# What one request may cost above idle while it holds a frame slot, on every route at its largest
# input: a 4096² frame peaked at 161 MiB, the first plan on a 4096² map at 193 MiB (80 of them kept
# as the stored map's mask and the cached regions, which their own bounds count too).
# tests/integration/test_memory_per_route.py measures each route against it.
FRAME_SLOT_MIB = 200
BODY_COPIES = 3  # a request's body as received, joined and parsed


def memory_bound_mib(settings: Settings, idle_mib: float = IDLE_MIB) -> float:
    """Idle, plus every frame slot at its bound, every request slot holding its body in three copies,
    the stored maps at two bytes a cell and the planner's cache of regions."""
    limits, planner = settings.limits, settings.planner
    return (
        idle_mib
        + limits.max_concurrent_frames * FRAME_SLOT_MIB
        + limits.max_connections * BODY_COPIES * limits.max_request_bytes / MIB
        + 2 * planner.max_stored_cells / MIB
        + planner.grid_cache_bytes / MIB
    )
