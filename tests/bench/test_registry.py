"""bench.registry: each benchmark declared once, in the page's order, its section empty without its records."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from facing.bench import registry, render
from facing.bench.registry import BENCHMARKS, Context


def test_every_benchmark_has_its_own_name_one_line_and_a_section_that_is_empty_without_its_records() -> None:
    names = [b.name for b in BENCHMARKS]
    assert len(names) == len(set(names))
    assert all(b.measures and "\n" not in b.measures for b in BENCHMARKS)
    assert {b.name: b.render({}) for b in BENCHMARKS} == dict.fromkeys(names, "")


def test_the_registry_lists_the_sections_in_the_pages_order() -> None:
    assert tuple(b.render for b in BENCHMARKS) == render.SECTIONS


def test_a_full_run_measures_what_it_always_has() -> None:
    full = {
        "detection",
        "classifier",
        "orientation",
        "eyelevel",
        "variants",
        "robot",
        "tracking",
        "rest",
        "stream",
        "ros2",
        "memory",
        "soak",
        "eyelevel_train",
        "confidence",
        "view",
        "view_scenes",
        "pace",
    }
    assert {b.name for b in BENCHMARKS if b.full_run} == full
    assert {b.name for b in BENCHMARKS if not b.full_run} == {
        "bag",
        "providers",
        "threads",
        "precision",
        "heads",
        "heads_prior",
        "rereading",
        "lighter",
    }


def test_the_shared_inputs_are_read_once_and_only_when_asked_for(monkeypatch: pytest.MonkeyPatch) -> None:
    reads: list[int] = []

    def pets_every(every: int) -> tuple[Any, dict[int, np.ndarray]]:
        reads.append(every)
        return None, {1: np.zeros((480, 640, 3), dtype=np.uint8), 2: np.zeros((480, 640, 3), dtype=np.uint8)}

    monkeypatch.setattr(registry, "pets_every", pets_every)
    context = Context(None, every=8)  # type: ignore[arg-type]  # no benchmark here reads the arguments
    assert reads == []
    assert len(context.jpegs) == 2 and context.jpegs[0][:2] == b"\xff\xd8"  # JPEGs
    assert context.pets is context.pets and reads == [8]
