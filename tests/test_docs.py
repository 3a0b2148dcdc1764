"""The README and the documentation site as a user reads them: every shell and Python block is run
by a test or says why not, the site builds with no broken link or anchor, the generated pages are
current, and what the pages state is what the code does. The examples themselves run against real
servers in tests/integration/test_docs_examples.py."""

from __future__ import annotations

import argparse
import importlib
import inspect
import os
import re
import shlex
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any, NoReturn

import pytest

from facing.service.config.settings import RENAMED, Settings
from facing.service.config.settings_doc import rows
from tests.docs import DOCS, README, REPO, RUNNABLE, Block, all_blocks, every_page_text, example, page, section

README_MAX_LINES = 300


def test_the_readme_is_a_front_door_of_at_most_300_lines() -> None:
    lines = README.read_text().splitlines()
    assert len(lines) <= README_MAX_LINES, f"README.md has {len(lines)} lines"
    for link in ("docs/serving.md", "docs/streams.md", "docs/client.md", "docs/robots.md", "docs/deployment.md", "docs/settings.md"):
        assert f"]({link}" in README.read_text(), link


def test_every_runnable_block_is_run_by_a_test_or_says_why_not() -> None:
    blocks = [b for b in all_blocks() if b.language in RUNNABLE]
    assert len(blocks) > 20  # the pages were read
    unmarked = [b.where for b in blocks if b.kind not in {"example", "parsed", "not run"}]
    assert not unmarked, f"shell or Python blocks with no marker (tests/docs.py): {unmarked}"
    unexplained = [b.where for b in blocks if b.kind in {"parsed", "not run"} and len(b.note) < 20]
    assert not unexplained, f"blocks that are not run without saying why: {unexplained}"


def test_every_example_is_asked_for_by_a_test() -> None:
    tests = "\n".join(p.read_text() for p in (REPO / "tests").rglob("test_*.py"))
    asked = set(re.findall(r"""example\(["']([\w-]+)["']\)""", tests))
    examples = {b.note for b in all_blocks() if b.kind == "example"}
    assert examples, "no examples found"
    assert not examples - asked, f"examples no test runs: {sorted(examples - asked)}"
    assert not asked - examples, f"tests ask for examples the pages no longer have: {sorted(asked - examples)}"
    outputs = {b.note for b in all_blocks() if b.kind == "example-output"}
    assert outputs <= examples


def test_copies_of_an_example_are_the_same_text() -> None:
    texts: dict[str, set[str]] = {}
    for block in all_blocks():
        if block.kind == "example":
            texts.setdefault(block.note, set()).add(block.text)
    assert not [name for name, copies in texts.items() if len(copies) > 1]


class Parsed(Exception):
    """Raised in place of running a program, once its arguments have parsed."""


def command_lines(block: Block) -> Iterator[list[str]]:
    """Each command of a block, as words: continuation lines joined, comments and variables dropped."""
    for line in block.text.replace("\\\n", " ").splitlines():
        words = shlex.split(line, comments=True)
        while words and re.fullmatch(r"[A-Z_]+=\S*", words[0]):
            words = words[1:]
        if words:
            yield words


def main_of(words: list[str]) -> tuple[Any, list[str]] | None:
    """The function a command line runs and its arguments; None for a script (checked apart)."""
    program = Path(words[0]).name
    if program in {"python", "python3"} and words[1:2] == ["-m"]:
        module = importlib.import_module(words[2] if words[2] != "facing.bench" else "facing.bench.__main__")
        return module.main, words[3:]
    if program == "facing":
        return importlib.import_module("facing.model.cli").main, words[1:]
    if program == "facing-client":
        return importlib.import_module("facing.client.cli").main, words[1:]
    return None


def only_parse(self: argparse.ArgumentParser, args: Any = None, namespace: Any = None) -> NoReturn:
    original_parse_known_args(self, args, namespace)  # exits 2, saying why, on a flag it does not take
    raise Parsed


original_parse_known_args = argparse.ArgumentParser.parse_known_args


@pytest.mark.parametrize("block", [b for b in all_blocks() if b.kind == "parsed"], ids=lambda b: b.where)
def test_every_command_too_long_to_run_is_one_its_program_takes(block: Block, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(argparse.ArgumentParser, "parse_known_args", only_parse)
    checked = 0
    for words in command_lines(block):
        target = main_of(words)
        if target is None:
            script = REPO / words[0]
            assert script.is_file() and os.access(script, os.X_OK), f"{block.where}: {words[0]} is not a script of the clone"
            checked += 1
            continue
        function, argv = target
        with pytest.raises(Parsed):
            function(argv)
        checked += 1
    assert checked


def test_the_site_builds_with_no_broken_link_or_anchor(tmp_path: Path) -> None:
    """The README's command as written, writing the site to a temporary folder instead of site/."""
    words = shlex.split(example("docs-site"))
    assert words[0] == ".venv/bin/mkdocs" and words[-2:] == ["--site-dir", "site"]
    mkdocs = Path(sys.executable).with_name("mkdocs")
    done = subprocess.run(
        [str(mkdocs), *words[1:-1], str(tmp_path / "site")],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "NO_MKDOCS_2_WARNING": "1"},
    )
    assert done.returncode == 0, done.stdout + done.stderr
    assert (tmp_path / "site" / "serving" / "index.html").is_file()


def test_every_page_is_in_the_navigation() -> None:
    config = (REPO / "mkdocs.yml").read_text()
    listed = set(re.findall(r":\s*([\w-]+\.md)\s*$", config, re.MULTILINE))
    assert {p.name for p in DOCS.glob("*.md")} == listed


def test_the_api_reference_is_current() -> None:
    from facing.service.serving.http.api_doc import api_markdown

    assert (DOCS / "api.md").read_text() == api_markdown(), "run: python -m facing.service.serving.http.api_doc > docs/api.md"


def test_every_setting_the_pages_name_is_one_the_service_reads() -> None:
    text = every_page_text()
    assert "(settings.md)" in page("configuration") and "(docs/settings.md)" in page("README")
    shown = list(rows(Settings))
    flags, variables = {row.flag for row in shown}, {row.variable for row in shown}
    groups = {f"--{name}" for name in Settings.model_fields} | {f"FACING_{name.upper()}" for name in Settings.model_fields}
    named_flags = set(re.findall(r"--[a-z]+\.[a-z.-]+[a-z]", text))
    named_variables = set(re.findall(r"FACING_[A-Z]+__[A-Z_]+[A-Z]", text))
    assert named_flags and named_variables
    assert named_flags <= flags | groups, f"the pages name flags the service does not have: {sorted(named_flags - flags)}"
    assert named_variables <= variables, f"the pages name variables the service does not read: {sorted(named_variables - variables)}"
    stale = [old for old in RENAMED if f"`FACING_{old.upper()}=" in text or f"`--{old.replace('_', '-')} " in text]
    assert not stale, f"the pages still use settings' old flat names: {stale}"


def test_the_pages_state_the_limits_the_code_enforces() -> None:
    from facing.core.boxes import MAX_BOX_SCALE
    from facing.service.config.memory import BODY_COPIES, FRAME_SLOT_MIB, IDLE_MIB
    from facing.service.serving.protocol import MAX_TIMESTAMP_S
    from facing.service.tracking.tracking import BACKWARD_TOLERANCE_S, MAX_GAP_S

    serving, streams, limits = (" ".join(page(name).split()) for name in ("serving", "streams", "limits"))
    assert f"at most {MAX_BOX_SCALE} times the image's longer side ({MAX_BOX_SCALE * 768} px on a 768×576 frame)" in serving
    assert MAX_TIMESTAMP_S == 1e10 and "within ±1e10 s" in streams
    assert f"at most {MAX_GAP_S:g} s forward and {BACKWARD_TOLERANCE_S:g} s back" in streams
    bound = f"idle + `limits.max_concurrent_frames` × {FRAME_SLOT_MIB} MiB + `limits.max_connections` × {BODY_COPIES} × `limits.max_request_bytes`"
    assert bound + " + 2 bytes × `planner.max_stored_cells` + `planner.grid_cache_bytes`" in limits
    assert f"idle, the server with the bundled models holds about {IDLE_MIB} MiB" in limits
    readme = " ".join(README.read_text().split())
    assert f"idle (about {IDLE_MIB} MiB) + {FRAME_SLOT_MIB} MiB per frame slot" in readme


def test_the_error_table_is_the_codes_and_statuses_the_server_answers() -> None:
    from facing.core import errors
    from facing.service.serving.http.errors import STATUS_OF

    table = section(page("serving"), "Errors")
    documented = {
        (int(status), code)
        for status, codes in re.findall(r"^\| (\d{3}) \| ([^|]+) \|", table, re.MULTILINE)
        for code in re.findall(r"`(\w+)`", codes)
    }
    served = {(status, cls.code) for cls, status in STATUS_OF.items()} | {(500, "internal_error")}
    assert served <= documented, f"answered but not documented: {sorted(served - documented)}"
    assert documented <= served | {(401, "unauthorized")}, f"documented but not answered: {sorted(documented - served)}"
    assert (422, errors.InvalidParameter.code) in documented and (400, errors.InvalidRequest.code) in documented


def test_what_the_examples_write_in_the_clone_is_ignored_by_git() -> None:
    examples = "\n".join(b.text for b in all_blocks() if b.kind == "example" and b.page.name != "training.md")
    written = set(re.findall(r"imwrite\('([^']+)'", examples)) | set(re.findall(r"--(?:out|annotate) (\S+)", examples))
    assert {"frame.jpg", "person1.png", "person2.jpg", "frame-drawn.jpg", "annotated.webm"} <= written, written
    ignored = subprocess.run(["git", "check-ignore", *sorted(written)], cwd=REPO, capture_output=True, text=True)
    assert set(ignored.stdout.split()) == written, f"not in .gitignore: {written - set(ignored.stdout.split())}"


def test_the_serving_page_lists_every_timing_a_frame_may_answer() -> None:
    from facing.service.perception.pipeline import analyse_frame

    source = inspect.getsource(analyse_frame)
    stages = set(re.findall(r'timings\["(\w+)"\]', source)) | {"decode", "total"}
    assert "landmarks" in stages
    (row,) = [line for line in page("serving").splitlines() if line.startswith("| `timings_ms` |")]
    assert set(re.findall(r"`(\w+)`", row)) - {"timings_ms", "landmark_people"} == stages, row


def test_the_development_page_gives_the_lock_refresh_command() -> None:
    text = page("development")
    assert "scripts/lock --upgrade " in text and "requirements-lock.txt" in text
    for script in ("serve", "test"):
        assert 'PIP_CONSTRAINT="$PWD/requirements-lock.txt"' in (REPO / "scripts" / script).read_text()
    assert "PIP_CONSTRAINT=/src/requirements-lock.txt" in (REPO / "docker" / "Dockerfile").read_text()


def test_the_readmes_figures_are_the_records_and_follow_them() -> None:
    import json

    from facing.bench import figures

    assert figures.main(["--check"]) == 0, "run: python -m facing.bench.figures"
    report = json.loads(figures.RECORDS.read_text())
    table = section(page("README"), "The main figures")
    assert "65.8 %" in table and report["robot_date"] in table  # the default route's top-1, and when it was measured
    for row in report["eyelevel"]:
        if row["route"] == "served":
            row["top-1 (all)"] = 0.5
    report["robot_machine"] = {**report["machine"], "cpus": 16}
    changed = figures.with_figures(page("README"), report)
    assert "50.0 % (" in changed and "16 CPUs" in changed and "65.8 %" not in changed
