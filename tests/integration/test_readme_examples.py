"""The README's examples run as written, against a real server on loopback, and answer as it shows."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from tests.test_readme import README

pytestmark = pytest.mark.slow


def section(heading: str) -> str:
    text = README.read_text()
    start = text.index(f"\n## {heading}\n")
    end = text.find("\n## ", start + 1)
    return text[start : end if end > 0 else None]


def blocks(text: str, language: str) -> list[str]:
    return re.findall(rf"```{language}\n(.*?)```", text, re.DOTALL)


def run_example(block: str, url: str, cwd: Path) -> str:
    """A README shell block as a user runs it, against the test's server and this Python."""
    script = block.replace("http://127.0.0.1:8000", url).replace(".venv/bin/python", sys.executable)
    done = subprocess.run(["bash", "-euo", "pipefail", "-c", script], cwd=cwd, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, f"{script}\n{done.stderr}"
    return done.stdout


def test_the_curl_examples_run_as_written_and_answer_as_the_readme_shows(server_url: str, tmp_path: Path) -> None:
    text = section("Classify a frame with curl")
    shell, (sample,) = blocks(text, "sh"), blocks(text, "json")
    answer = json.loads(run_example(shell[0], server_url, tmp_path))
    shown = json.loads("\n".join(line for line in sample.splitlines() if line.strip() != "…"))
    # The sample shows some of the persons, every field of each, with the numbers this frame gives.
    assert set(shown) == set(answer) and shown["image"] == answer["image"]
    for person in shown["persons"]:
        assert person in answer["persons"], person
    for block in shell[1:]:  # given boxes, crops: each runs, and each curl answers JSON without an error
        output, decoder, answers = run_example(block, server_url, tmp_path).strip(), json.JSONDecoder(), []
        while output:
            body, end = decoder.raw_decode(output)
            answers.append(body)
            output = output[end:].lstrip()
        assert len(answers) == block.count("curl ")
        for body in answers:
            assert "error" not in body and (body.get("persons") or body.get("crops")), body
