"""The bag benchmark's rows (its section: tests/bench/test_render.py)."""

from __future__ import annotations

import pytest

from facing.bench.bags import bench_bags


@pytest.mark.slow
def test_the_bag_benchmark_runs_every_storage_and_image_type() -> None:
    rows = bench_bags(frames=2)
    assert len(rows) == 9 and all(r["frames"] == 2 and r["fps"] > 0 for r in rows)
    bags, in_turn, streams = rows[:4], rows[4:7], rows[7:]
    assert {r["run"].split(", ")[-1] for r in bags} == {"mcap", "sqlite3"}
    one_at_a_time = "one frame at a time (--stream.pipeline false)"
    assert [r["run"].endswith(one_at_a_time) for r in in_turn] == [True, False, True] and in_turn[1]["run"] == bags[0]["run"]
    assert all(r["persons"] == bags[0]["persons"] for r in in_turn)
    assert all(r["run"].startswith("stream:") and r["persons"] > 0 for r in streams)
