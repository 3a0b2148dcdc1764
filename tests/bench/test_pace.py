"""bench.pace's targets and bench.rereading's rule, read from rows built by hand."""

from __future__ import annotations

from typing import Any

from facing.bench.pace import targets
from facing.bench.rereading import chosen


def rows(answered_10: int, p95_10: float, answered_15: int, p95_15: float, paper_15: int, rest_ratio: float) -> list[dict[str, Any]]:
    def stream(server: str, fps: float, answered: int, p95: float) -> dict[str, Any]:
        sent = int(fps * 10)
        return {
            "server": server,
            "what": f"stream at {fps:g} fps for 10 s",
            "sent": sent,
            "answered": answered,
            "answered_per_s": answered / 10,
            "age_p95_ms": p95,
        }

    return [
        {"server": "default", "what": "POST /v1/frames, one client, PETS frames", "p50 against paper": rest_ratio},
        {"server": "paper", "what": "POST /v1/frames, one client, PETS frames", "p50 against paper": 1.0},
        stream("default", 10.0, answered_10, p95_10),
        stream("default", 15.0, answered_15, p95_15),
        stream("paper", 15.0, paper_15, 90.0),
    ]


def test_every_target_met_reads_yes_and_each_miss_reads_no() -> None:
    met = targets(rows(100, 110.0, 145, 140.0, 150, 1.05))
    assert [t["met"] for t in met] == ["yes"] * 6
    missed = targets(rows(99, 121.0, 139, 151.0, 150, 1.2))
    assert [t["met"] for t in missed] == ["**no**"] * 6
    assert missed[0]["measured"] == "99 of 100" and missed[4]["measured"] == "0.93"


def test_r2_is_served_only_above_r1() -> None:
    assert chosen({"R1": {"top-1": 0.60}, "R2": {"top-1": 0.61}}) == "R2"
    assert chosen({"R1": {"top-1": 0.60}, "R2": {"top-1": 0.60}}) == "R1"
