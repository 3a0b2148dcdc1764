"""The front door as a new user walks through it: a copy of the clone, `scripts/serve` alone (no
test or training extras), a server that answers, and the robots' bag command from that same venv."""

from __future__ import annotations

import os
import shlex
import subprocess
import sys
from pathlib import Path

import httpx
import pytest

from tests.docs import REPO, example
from tests.frames import encode, frame_rgb
from tests.integration.conftest import free_port, stop, wait_ready

pytestmark = pytest.mark.slow


def fresh_clone(into: Path) -> Path:
    """The committed and the working tree's tracked files, as a clone has them (no .venv, no caches)."""
    clone = into / "clone"
    files = subprocess.run(["git", "ls-files", "-z"], cwd=REPO, capture_output=True, check=True).stdout.split(b"\0")
    for name in filter(None, files):
        source, target = REPO / name.decode(), clone / name.decode()
        if source.is_symlink():  # as git checks one out (robots/msg links to the interface package's messages)
            target.parent.mkdir(parents=True, exist_ok=True)
            target.symlink_to(os.readlink(source))
        elif source.is_file():
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_bytes(source.read_bytes())
            target.chmod(source.stat().st_mode)
    return clone


def test_scripts_serve_alone_sets_up_a_server_and_the_bag_command_runs_from_it(tmp_path: Path) -> None:
    clone = fresh_clone(tmp_path)
    port = free_port()
    with (tmp_path / "serve.log").open("wb") as log:
        process = subprocess.Popen(["bash", "scripts/serve", "--server.port", str(port)], cwd=clone, stdout=log, stderr=subprocess.STDOUT)
    url = f"http://127.0.0.1:{port}"
    try:
        wait_ready(process, url, timeout_s=900)  # the first start installs the server's packages from the lock
        answer = httpx.post(f"{url}/v1/frames", content=encode(frame_rgb(100)), headers={"Content-Type": "image/jpeg"}, timeout=60)
        assert answer.status_code == 200 and len(answer.json()["persons"]) >= 3
    finally:
        stop(process)
    python = clone / ".venv" / "bin" / "python"
    missing = subprocess.run([str(python), "-c", "import torch"], capture_output=True, timeout=60)
    assert missing.returncode != 0  # only the server's install: no training extra came with it
    (clone / "runs").mkdir()
    bag = example("bag").replace(".venv/bin/python", shlex.quote(str(python)))
    done = subprocess.run(["bash", "-euo", "pipefail", "-c", bag], cwd=clone, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    assert "20 frames of /camera/image_raw" in done.stdout
    assert sys.executable != str(python)  # the bag ran in the clone's own venv, not the tests'
