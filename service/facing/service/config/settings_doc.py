"""``python -m facing.service.config.settings_doc``: the table of every setting, made from the
settings' own fields, and the table of detectors, made from the registry (``docs/settings.md``;
a test checks that the file is what this prints)."""

from __future__ import annotations

import json
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from enum import Enum
from pathlib import Path
from typing import Any

from pydantic import BaseModel, SecretStr
from pydantic_core import PydanticUndefined

from facing.service.config.settings import Settings, env_name
from facing.service.perception.bundled import MODELS_DIR
from facing.service.perception.detectors.registry import detectors_table

SOURCE_ROOT = MODELS_DIR.parents[3]  # where the paths of bundled files are shown from


@dataclass(frozen=True)
class Row:
    path: str  # dotted: detectors.hog.upscale
    default: str
    description: str

    @property
    def flag(self) -> str:
        return "--" + self.path.replace("_", "-")

    @property
    def variable(self) -> str:
        return env_name(self.path)


def shown(value: Any) -> str:
    if value is None:
        return "none"
    if isinstance(value, SecretStr):
        return "(secret)"
    if isinstance(value, Path):
        return str(value.relative_to(SOURCE_ROOT)) if value.is_relative_to(SOURCE_ROOT) else str(value)
    if isinstance(value, Enum):
        return str(value.value)
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (tuple, list)):
        return json.dumps(list(value), separators=(",", ":"))
    return str(value)


def rows(model: type[BaseModel], prefix: str = "") -> Iterator[Row]:
    """Every leaf setting of ``model``, group by group, in the order the fields are declared."""
    for name, field in model.model_fields.items():
        path = prefix + name
        annotation = field.annotation
        if isinstance(annotation, type) and issubclass(annotation, BaseModel):
            yield from rows(annotation, path + ".")
            continue
        default = field.get_default(call_default_factory=True) if field.default is PydanticUndefined else field.default
        yield Row(path, shown(default), (field.description or "").replace("|", "\\|"))


def markdown(model: type[BaseModel] = Settings) -> str:
    groups = [
        (name, field.annotation)
        for name, field in model.model_fields.items()
        if isinstance(field.annotation, type) and issubclass(field.annotation, BaseModel)
    ]
    lines = [
        "# Settings",
        "",
        "Made by `python -m facing.service.config.settings_doc > docs/settings.md` from the settings' own",
        "fields (`service/facing/service/config/settings.py`) and the detector registry; a test checks it is current.",
        "Flags beat environment variables, which beat defaults. A group may also be given whole as JSON",
        "(`--planner '{\"robot_radius_m\": 0.4}'` or `FACING_PLANNER='{…}'`); the fields it leaves out keep their values.",
        "",
        "| flag | environment variable | default | what it does |",
        "| --- | --- | --- | --- |",
    ]
    for row in rows(model):
        lines.append(f"| `{row.flag}` | `{row.variable}` | `{row.default}` | {row.description} |")
    lines += ["", "## The groups", ""]
    lines += [f"- `{name}`: {' '.join((annotation.__doc__ or '').split(chr(10) * 2)[0].split())}" for name, annotation in groups]
    lines += ["", "## Detectors", "", "Each has its own module and settings group (`detectors.<name>`); `detectors.default` picks one.", ""]
    lines += [detectors_table(), ""]
    return "\n".join(lines)


if __name__ == "__main__":
    sys.stdout.write(markdown())
