"""schemathesis against the server's own OpenAPI schema: no 5xx, every answer as documented."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import httpx
import pytest

pytestmark = pytest.mark.slow


def test_generated_requests_get_documented_answers_and_never_a_server_error(server_url: str) -> None:
    schemathesis = shutil.which("schemathesis") or str(Path(sys.executable).parent / "schemathesis")
    result = subprocess.run(
        [
            schemathesis,
            "run",
            f"{server_url}/openapi.json",
            "--checks",
            "not_a_server_error,response_schema_conformance,status_code_conformance,content_type_conformance",
            "--max-examples",
            "25",
            "--generation-deterministic",
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert result.returncode == 0, result.stdout[-6000:]
    assert "passed" in result.stdout
    assert httpx.get(f"{server_url}/readyz").status_code == 200  # still serving
