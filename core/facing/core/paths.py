"""Path types for settings: a file or folder that must exist when the settings are built, so a
wrong path stops the program at start with its name, not at the first request."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

from pydantic import AfterValidator


def _is_file(path: Path) -> Path:
    if not path.is_file():
        raise ValueError(f"model file {path} does not exist")
    return path


def _is_dir(path: Path) -> Path:
    if not path.is_dir():
        raise ValueError(f"directory {path} does not exist")
    return path


ExistingFile = Annotated[Path, AfterValidator(_is_file)]
ExistingDir = Annotated[Path, AfterValidator(_is_dir)]
