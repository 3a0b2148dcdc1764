"""docs/settings.md is made from the settings' fields, and every row it shows is one the settings read."""

from __future__ import annotations

from pathlib import Path

import pytest
from pydantic import ValidationError

from facing.service.config.settings import Settings, load_settings
from facing.service.config.settings_doc import markdown, rows

DOC = Path(__file__).resolve().parents[3] / "docs" / "settings.md"


def test_the_settings_doc_is_what_the_code_makes() -> None:
    assert DOC.read_text() == markdown(), "run: python -m facing.service.config.settings_doc > docs/settings.md"


def test_every_row_is_a_flag_of_the_help(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        load_settings(["--help"])
    help_text = capsys.readouterr().out
    missing = [row.flag for row in rows(Settings) if row.flag not in help_text]
    assert not missing


def test_every_rows_variable_is_read_at_its_path(monkeypatch: pytest.MonkeyPatch) -> None:
    # A variable that reaches its setting makes a wrong value fail there, by the row's path.
    numeric = [row for row in rows(Settings) if row.default.lstrip("-").replace(".", "", 1).isdigit()]
    assert len(numeric) > 20
    for row in numeric:
        with monkeypatch.context() as env:
            env.setenv(row.variable, "not-a-number")
            with pytest.raises(ValidationError) as refused:
                load_settings([])
        assert row.path in str(refused.value), row.variable


def test_every_variable_the_deploy_files_set_is_one_the_service_reads() -> None:
    import re

    repo = DOC.parents[1]
    variables = {row.variable for row in rows(Settings)}
    files = [
        *sorted((repo / "docker").rglob("*")),
        *sorted((repo / "scripts").glob("*")),
        repo / "README.md",
        *sorted((repo / "docs").glob("*.md")),
    ]
    named = {
        (str(path.relative_to(repo)), name)
        for path in files
        if path.is_file()
        for name in re.findall(r"FACING_[A-Z]+__[A-Z_]+[A-Z]", path.read_text(errors="ignore"))
    }
    assert len(named) > 10
    assert not [(where, name) for where, name in named if name not in variables]
