"""The client installs alone (``pip install ./client``): no torch, ONNX Runtime or server packages."""

from __future__ import annotations

import os
import subprocess
import sys
import venv
from pathlib import Path

import pytest

from tests.frames import encode, frame_rgb

pytestmark = pytest.mark.slow
REPO = Path(__file__).resolve().parents[2]


def test_the_client_installs_and_runs_without_the_server_side(tmp_path: Path, server_url: str) -> None:
    env_dir = tmp_path / "client-venv"
    venv.EnvBuilder(with_pip=True).create(env_dir)
    python = env_dir / "bin" / "python"
    install = subprocess.run(
        [str(python), "-m", "pip", "install", "--quiet", "--disable-pip-version-check", str(REPO / "client")],
        capture_output=True,
        text=True,
        timeout=600,
        # At the lock's versions, as everything else here installs: the test must not move with PyPI's day.
        env={**os.environ, "PIP_CONSTRAINT": str(REPO / "requirements-lock.txt")},
    )
    assert install.returncode == 0, install.stderr[-2000:]
    installed = subprocess.run(
        [str(python), "-m", "pip", "list", "--format=freeze"], capture_output=True, text=True, check=True
    ).stdout.lower()
    for server_side in ("torch", "onnxruntime", "fastapi", "uvicorn", "onnx=="):
        assert server_side not in installed, f"{server_side} came with the client"
    image = tmp_path / "frame.jpg"
    image.write_bytes(encode(frame_rgb()))
    # Run from elsewhere, so the repository's own packages are not on the path.
    result = subprocess.run(
        [str(env_dir / "bin" / "facing-client"), "--server", server_url, "image", str(image)],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=120,
    )
    assert result.returncode == 0, result.stderr
    assert '"persons"' in result.stdout
    assert sys.executable != str(python)
    from importlib.metadata import version

    for package in ("httpx", "websockets", "numpy", "opencv-python-headless", "tqdm"):  # the client's, from the lock
        assert f"{package}=={version(package)}" in installed, package
