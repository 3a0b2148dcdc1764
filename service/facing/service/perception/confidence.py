"""The confidence calibration the service applies, read from its file (``facing fit-confidence`` writes it).

The file is JSON: the calibration's fields (``facing.core.calibration.ConfidenceCalibration``) and a
line saying what it was fitted on. It is read once at startup; a missing or malformed file is a
bad setting, said before anything is served.
"""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

from facing.core.calibration import ConfidenceCalibration

FIELDS = ("kind", "temperature", "weights", "bias")


class CalibrationLoadError(ValueError):
    """The calibration file cannot be read as one."""


def load_calibration(path: Path) -> ConfidenceCalibration:
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise CalibrationLoadError(f"{path}: cannot read the confidence calibration ({error})") from error
    if not isinstance(data, dict):
        raise CalibrationLoadError(f"{path}: a confidence calibration is a JSON object")
    try:
        return ConfidenceCalibration(
            kind=str(data["kind"]),
            temperature=float(data.get("temperature", 1.0)),
            weights=tuple(float(w) for w in data.get("weights", ())),
            bias=float(data.get("bias", 0.0)),
        )
    except (KeyError, TypeError, ValueError) as error:
        raise CalibrationLoadError(f"{path}: not a confidence calibration ({error})") from error


def save_calibration(calibration: ConfidenceCalibration, path: Path, fitted_on: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({**asdict(calibration), "fitted_on": fitted_on}, indent=1) + "\n", encoding="utf-8")
