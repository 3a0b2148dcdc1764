"""``python -m facing.bench``: the command line comes from the registry, and each mode writes what it did."""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path
from typing import Any

import pytest

from facing.bench import __main__ as bench_main
from facing.bench.registry import BENCHMARKS, Benchmark, Context

DOCS = Path(__file__).resolve().parents[2] / "docs"


def only_choices(parser: argparse.ArgumentParser) -> list[str]:
    (only,) = [a for a in parser._actions if "--only" in a.option_strings]
    return list(only.choices or [])


def fake(name: str, full_run: bool, measured: list[str]) -> Benchmark:
    def measure(context: Context) -> dict[str, Any]:
        measured.append(name)
        return {f"{name}_rows": [{"every": context.every}]}

    return Benchmark(name, f"what {name} measures", measure, lambda report: "", full_run)


def test_only_takes_exactly_the_registrys_names() -> None:
    assert only_choices(bench_main.parser()) == [b.name for b in BENCHMARKS]


def test_a_benchmark_added_to_the_registry_is_an_only_choice_and_nothing_else_is() -> None:
    extra = fake("extra", False, [])
    assert bench_main.parser([*BENCHMARKS, extra]).parse_args(["--only", "extra", "--only", "bag"]).only == ["extra", "bag"]
    with pytest.raises(SystemExit):
        bench_main.parser().parse_args(["--only", "extra"])


def test_list_prints_each_benchmark_and_what_it_measures(capsys: pytest.CaptureFixture[str]) -> None:
    bench_main.main(["--list"])
    lines = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in lines] == [b.name for b in BENCHMARKS]
    assert all(b.measures in line for b, line in zip(BENCHMARKS, lines))
    assert "(--only)" in lines[[b.name for b in BENCHMARKS].index("bag")]


def test_render_only_rewrites_the_page_from_the_json(tmp_path: Path) -> None:
    shutil.copy(DOCS / "benchmarks.json", tmp_path)
    bench_main.main(["--render-only", "--out", str(tmp_path)])
    assert (tmp_path / "benchmarks.md").read_text() == (DOCS / "benchmarks.md").read_text()


def test_only_measures_those_benchmarks_once_and_records_their_command(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    measured: list[str] = []
    monkeypatch.setattr(bench_main, "BENCHMARKS", (*BENCHMARKS, fake("one", False, measured), fake("two", True, measured)))
    shutil.copy(DOCS / "benchmarks.json", tmp_path)
    argv = ["--only", "two", "--only", "one", "--only", "two", "--out", str(tmp_path)]
    bench_main.main(argv)
    report = json.loads((tmp_path / "benchmarks.json").read_text())
    assert measured == ["two", "one"]
    assert report["one_rows"] == [{"every": report["every"]}]  # alone, on the full run's frames
    assert report["two_command"] == report["one_command"] == " ".join(["python -m facing.bench", *argv]) and report["two_date"]
    assert (tmp_path / "benchmarks.md").read_text() == (DOCS / "benchmarks.md").read_text()  # the fakes have no section


def test_the_full_run_measures_the_full_run_benchmarks_and_says_how(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    measured: list[str] = []
    monkeypatch.setattr(bench_main, "BENCHMARKS", (fake("one", False, measured), fake("two", True, measured)))
    bench_main.main(["--every", "2", "--out", str(tmp_path / "docs")])
    report = json.loads((tmp_path / "docs" / "benchmarks.json").read_text())
    assert measured == ["two"] and report["two_rows"] == [{"every": 2}] and "one_rows" not in report
    assert report["command"] == "python -m facing.bench --every 2" and report["machine"]["cpus"]
    assert (tmp_path / "docs" / "benchmarks.md").read_text().startswith("# Benchmarks\n\nMade by `python -m facing.bench --every 2`")
