"""The hardware page's OpenVINO example as written: scripts/openvino-venv makes a venv whose ONNX Runtime is
the OpenVINO build, and a server started from it runs every network on OpenVINO and answers a frame
as the CPU build's server does."""

from __future__ import annotations

import os
import shlex
import subprocess
from pathlib import Path

import httpx
import pytest

from tests.docs import example
from tests.frames import encode, frame_rgb
from tests.integration.conftest import REPO, free_port, stop, wait_ready

pytestmark = pytest.mark.slow


def test_the_openvino_example_runs_as_written_and_answers_as_the_cpu_build(http: httpx.Client, tmp_path: Path) -> None:
    make, serve = example("openvino").strip().splitlines()
    done = subprocess.run(["bash", "-euo", "pipefail", "-c", make], cwd=REPO, capture_output=True, text=True, timeout=1200)
    assert done.returncode == 0, done.stderr[-3000:]
    assert "OpenVINOExecutionProvider" in done.stdout
    variable, *command = shlex.split(serve)
    name, value = variable.split("=")
    port = free_port()
    assert command[-2:] == ["--server.port", "8001"]  # beside a server on 8000, as the page says
    with (tmp_path / "server.log").open("wb") as log:
        process = subprocess.Popen(
            [*command[:-1], str(port)],
            cwd=REPO,
            env={**os.environ, name: value},
            stdout=log,
            stderr=subprocess.STDOUT,
        )
    url = f"http://127.0.0.1:{port}"
    try:
        wait_ready(process, url)
        networks = httpx.get(f"{url}/v1/model", timeout=30).json()["serving"]["networks"]
        assert {networks[n] for n in ("orientation", "detector.centernet", "landmarks")} == {"openvino"}
        frame = encode(frame_rgb(100), "PNG")
        theirs = httpx.post(f"{url}/v1/frames", files={"image": ("f.png", frame)}, timeout=60).json()["persons"]
    finally:
        stop(process)
    ours = http.post("/v1/frames", files={"image": ("f.png", frame)}).json()["persons"]
    assert len(theirs) == len(ours)
    assert all(abs(a - b) <= 2.0 for p, q in zip(theirs, ours) for a, b in zip(p["box"], q["box"]))
    same_class = sum(p["orientation"]["class"] == q["orientation"]["class"] for p, q in zip(theirs, ours))
    assert same_class >= len(ours) - 1  # a person near a class border may move; docs/benchmarks.md has the rate
