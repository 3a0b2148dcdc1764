"""How both robot commands (``bag`` and ``ros2``) refuse a start: one line naming what is wrong, exit 2."""

from __future__ import annotations

import sys

from facing.core.errors import FacingError
from facing.service.config.settings import SETTINGS_ERRORS, settings_problem

# What a command refuses to start on: settings it cannot read, inputs or models it cannot use.
REFUSED: tuple[type[BaseException], ...] = (*SETTINGS_ERRORS, FacingError, OSError)
REFUSED_EXIT = 2


def refuse(command: str, exc: BaseException) -> int:
    """Print ``facing COMMAND: …`` for one of ``REFUSED`` to stderr; the exit code."""
    if isinstance(exc, SETTINGS_ERRORS):
        print(f"facing {command}: bad settings: {settings_problem(exc)}", file=sys.stderr)
    else:
        print(f"facing {command}: {exc}", file=sys.stderr)
    return REFUSED_EXIT
