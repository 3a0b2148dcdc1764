"""The README as a user reads it: every setting in its table, the limits it states (its examples: tests/integration)."""

from __future__ import annotations

from pathlib import Path

from facing.service.settings import Settings

README = Path(__file__).resolve().parents[1] / "README.md"


def test_every_setting_is_in_the_readme_table() -> None:
    text = README.read_text()
    for name in Settings.model_fields:
        flag, variable = f"`--{name.replace('_', '-')}`", f"`FACING_{name.upper()}`"
        assert f"| {flag} | {variable} |" in text, f"README's configuration table lacks {name}"


def test_readme_states_the_limits_the_code_enforces() -> None:
    from facing.service.boxes import MAX_BOX_SCALE
    from facing.service.protocol import MAX_TIMESTAMP_S
    from facing.service.tracking import BACKWARD_TOLERANCE_S, MAX_GAP_S

    text = " ".join(README.read_text().split())
    assert f"at most {MAX_BOX_SCALE} times the image's longer side ({MAX_BOX_SCALE * 768} px on a 768×576 frame)" in text
    assert MAX_TIMESTAMP_S == 1e10 and "within ±1e10 s" in text
    assert f"at most {MAX_GAP_S:g} s forward and {BACKWARD_TOLERANCE_S:g} s back" in text
    from tests.integration.test_resilience import FRAME_MIB

    assert f"idle + `max_concurrent_frames` × {FRAME_MIB} MiB + `max_connections` × 3 × `max_request_bytes`" in text
