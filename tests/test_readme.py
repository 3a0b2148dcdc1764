"""The README as a user reads it: the settings it names are real, the limits it states (its examples: tests/integration)."""

from __future__ import annotations

import inspect
import re
import subprocess
from pathlib import Path

from facing.service.config.settings import RENAMED, Settings
from facing.service.config.settings_doc import rows

README = Path(__file__).resolve().parents[1] / "README.md"


def test_every_setting_the_readme_names_is_one_the_service_reads() -> None:
    text = README.read_text()
    assert "(docs/settings.md)" in text  # the generated table of all of them
    shown = list(rows(Settings))
    flags, variables = {row.flag for row in shown}, {row.variable for row in shown}
    groups = {f"--{name}" for name in Settings.model_fields} | {f"FACING_{name.upper()}" for name in Settings.model_fields}
    named_flags = set(re.findall(r"--[a-z]+\.[a-z.-]+[a-z]", text))
    named_variables = set(re.findall(r"FACING_[A-Z]+__[A-Z_]+[A-Z]", text))
    assert named_flags and named_variables
    assert named_flags <= flags | groups, f"README names flags the service does not have: {sorted(named_flags - flags)}"
    assert named_variables <= variables, f"README names variables the service does not read: {sorted(named_variables - variables)}"
    stale = [old for old in RENAMED if f"`FACING_{old.upper()}=" in text or f"`--{old.replace('_', '-')} " in text]
    assert not stale, f"README still uses settings' old flat names: {stale}"


def test_readme_states_the_limits_the_code_enforces() -> None:
    from facing.core.boxes import MAX_BOX_SCALE
    from facing.service.serving.protocol import MAX_TIMESTAMP_S
    from facing.service.tracking.tracking import BACKWARD_TOLERANCE_S, MAX_GAP_S

    text = " ".join(README.read_text().split())
    assert f"at most {MAX_BOX_SCALE} times the image's longer side ({MAX_BOX_SCALE * 768} px on a 768×576 frame)" in text
    assert MAX_TIMESTAMP_S == 1e10 and "within ±1e10 s" in text
    assert f"at most {MAX_GAP_S:g} s forward and {BACKWARD_TOLERANCE_S:g} s back" in text
    from tests.integration.test_resilience import FRAME_MIB

    assert f"idle + `limits.max_concurrent_frames` × {FRAME_MIB} MiB + `limits.max_connections` × 3 × `limits.max_request_bytes`" in text


def usage_examples() -> str:
    """The README's shell and Python blocks up to the training side's (which write under runs/ and data/)."""
    text = README.read_text()
    usage = text[: text.index("\n## The model and the training side\n")]
    return "\n".join(re.findall(r"```(?:sh|python)\n(.*?)```", usage, re.DOTALL))


def test_what_the_readme_examples_write_in_the_clone_is_ignored_by_git() -> None:
    examples = usage_examples()
    written = set(re.findall(r"imwrite\('([^']+)'", examples)) | set(re.findall(r"--(?:out|annotate) (\S+)", examples))
    assert {"frame.jpg", "person1.png", "person2.jpg", "frame-drawn.jpg", "annotated.webm"} <= written, written
    ignored = subprocess.run(["git", "check-ignore", *sorted(written)], cwd=README.parent, capture_output=True, text=True)
    assert set(ignored.stdout.split()) == written, f"not in .gitignore: {written - set(ignored.stdout.split())}"


def test_the_readme_lists_every_timing_a_frame_may_answer() -> None:
    from facing.service.perception.pipeline import analyse_frame

    source = inspect.getsource(analyse_frame)
    stages = set(re.findall(r'timings\["(\w+)"\]', source)) | {"decode", "total"}
    assert "landmarks" in stages
    (row,) = [line for line in README.read_text().splitlines() if line.startswith("| `timings_ms` |")]
    assert set(re.findall(r"`(\w+)`", row)) - {"timings_ms", "landmark_people"} == stages, row


def test_the_readme_gives_the_lock_refresh_command() -> None:
    text = README.read_text()
    assert "scripts/lock --upgrade " in text and "requirements-lock.txt" in text
    for script in ("serve", "test"):
        assert 'PIP_CONSTRAINT="$PWD/requirements-lock.txt"' in (README.parent / "scripts" / script).read_text()
    assert "PIP_CONSTRAINT=/src/requirements-lock.txt" in (README.parent / "docker" / "Dockerfile").read_text()
