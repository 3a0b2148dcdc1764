"""The scripts in scripts/ name only what exists: a layout change cannot leave one pointing nowhere."""

from __future__ import annotations

import re
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def test_every_test_path_the_timing_rerun_names_exists() -> None:
    script = (REPO / "scripts" / "rerun-timing-tests").read_text()
    named = re.findall(r"\btests/[\w/]+\.py\b", script)
    assert len(named) >= 10
    missing = [path for path in named if not (REPO / path).is_file()]
    assert not missing, f"scripts/rerun-timing-tests names tests that do not exist: {missing}"


def test_every_script_the_scripts_call_exists() -> None:
    for script in sorted((REPO / "scripts").iterdir()):
        for called in (m.rstrip(".") for m in re.findall(r"\bscripts/([\w.-]+)", script.read_text(errors="ignore"))):
            assert (REPO / "scripts" / called).is_file(), f"{script.name} calls scripts/{called}, which does not exist"
