"""The README's configuration table lists every setting, with its flag and variable."""

from __future__ import annotations

from pathlib import Path

from service.settings import Settings

README = Path(__file__).resolve().parents[1] / "README.md"


def test_every_setting_is_in_the_readme_table() -> None:
    text = README.read_text()
    for name in Settings.model_fields:
        flag, variable = f"`--{name.replace('_', '-')}`", f"`FACING_{name.upper()}`"
        assert f"| {flag} | {variable} |" in text, f"README's configuration table lacks {name}"
