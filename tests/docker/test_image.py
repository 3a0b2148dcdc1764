"""The real image: built with podman from docker/Dockerfile on a locally made Debian base, run, asked.

There is no Docker engine on these machines; podman and runc build and run the Dockerfile
unchanged. The base (Debian bookworm with Python, made by debootstrap and ``podman import``)
stands in for ``python:3.11-slim`` through the Dockerfile's BASE_IMAGE argument and stays in
podman's image store between runs.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import tempfile
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest

from tests.docs import example, page
from tests.frames import encode, frame_rgb
from tests.integration.conftest import free_port, is_ready

pytestmark = pytest.mark.slow
REPO = Path(__file__).resolve().parents[2]
BASE = "localhost/facing-base:bookworm-venv"
IMAGE = "localhost/facing:test"
CA_BUNDLE = "/etc/ssl/certs/ca-certificates.crt"  # HTTPS goes through a re-signing proxy here
PODMAN = ["podman", "--cgroup-manager=cgroupfs", "--events-backend=file"]
ROOTFS = "/var/tmp/facing-rootfs"  # where the deployment page makes the base's root file system


def podman(*args: str, timeout: float = 600, check: bool = True) -> subprocess.CompletedProcess[str]:
    result = subprocess.run([*PODMAN, *args], capture_output=True, text=True, timeout=timeout)
    if check and result.returncode != 0:
        raise AssertionError(f"podman {' '.join(args[:2])} failed:\n{result.stdout[-3000:]}\n{result.stderr[-3000:]}")
    return result


def readme_podman_commands() -> list[str]:
    """The deployment page's podman block, one command per item (continuation lines joined)."""
    commands = example("podman").replace("\\\n", " ").splitlines()
    return [" ".join(c.split()) for c in commands if c.strip()]


def as_written(command: str, *changes: tuple[str, str]) -> str:
    """``command`` with each (old, new) change made; a change that does not apply fails, so the
    page cannot drift from what runs here."""
    for old, new in changes:
        assert old in command, f"the deployment page's command no longer has {old!r}: {command}"
        command = command.replace(old, new)
    return command.replace("podman --cgroup-manager=cgroupfs", " ".join(PODMAN))


def sh(command: str, timeout: float) -> None:
    done = subprocess.run(["bash", "-euo", "pipefail", "-c", command], cwd=REPO, capture_output=True, text=True, timeout=timeout)
    assert done.returncode == 0, f"{command}\n{done.stdout[-2000:]}\n{done.stderr[-3000:]}"


def test_the_readme_gives_the_four_podman_steps() -> None:
    steps = readme_podman_commands()
    assert [s.split()[0] for s in steps] == ["debootstrap", "tar", "podman", "podman"]
    assert " build " in steps[2] and " run " in steps[3]


def ensure_base() -> None:
    """The deployment page's first two steps, with the root file system in a temporary folder."""
    if podman("image", "exists", BASE, check=False).returncode == 0:
        return
    debootstrap, tar = readme_podman_commands()[:2]
    with tempfile.TemporaryDirectory(dir="/var/tmp") as work:
        rootfs = (ROOTFS, f"{work}/rootfs")
        sh(as_written(debootstrap, rootfs), timeout=900)
        sh(as_written(tar, rootfs), timeout=600)  # tags the base as BASE


def wait_ready(url: str, name: str, timeout_s: float = 120.0) -> None:
    """Until the container ``name`` answers ``/readyz`` at ``url``; its log in the failure if it never does."""
    if not is_ready(url, timeout_s):
        raise AssertionError(f"the container was not ready in {timeout_s:g} s:\n" + podman("logs", name, check=False).stderr[-3000:])


@pytest.fixture(scope="module")
def image() -> str:
    """The deployment page's build step as written, tagged for the test."""
    for tool in ("podman", "runc", "debootstrap"):
        assert shutil.which(tool), f"{tool} is missing: apt-get install -y podman runc debootstrap (scripts/test does it)"
    ensure_base()
    build = readme_podman_commands()[2]
    assert f" -v {CA_BUNDLE}:{CA_BUNDLE}:ro " in build  # pip inside trusts what the host trusts, as written
    sh(as_written(build, (" -t facing .", f" -t {IMAGE} .")), timeout=1200)
    return IMAGE


@pytest.fixture
def container(image: str) -> Iterator[str]:
    """The deployment page's run step as written, detached, named and on a free loopback port."""
    port = free_port()
    name = f"facing-test-{port}"
    run = as_written(
        readme_podman_commands()[3],
        (" run --rm ", f" run -d --name {name} --no-healthcheck -e FACING_SERVER__LOG_FORMAT=json "),
        (" -p 8001:8000 facing", f" -p 127.0.0.1:{port}:8000 {image}"),
    )
    try:
        sh(run, timeout=120)
        wait_ready(f"http://127.0.0.1:{port}", name)
        yield f"http://127.0.0.1:{port}|{name}"
    finally:
        podman("rm", "-f", name, check=False, timeout=60)


def test_the_container_serves_a_frame_and_passes_its_healthcheck(container: str) -> None:
    url, name = container.split("|")
    response = httpx.post(f"{url}/v1/frames", content=encode(frame_rgb()), headers={"Content-Type": "image/jpeg"}, timeout=60)
    assert response.status_code == 200, response.text
    persons = response.json()["persons"]
    assert len(persons) >= 3 and all(p["orientation"]["class"] in range(8) for p in persons)
    assert podman("exec", name, "python", "-m", "facing.service.healthcheck", check=False).returncode == 0
    assert podman("exec", name, "id", "-u").stdout.strip() == "10001"
    no_torch = podman("exec", name, "python", "-c", "import importlib.util as u; print(u.find_spec('torch') is None)")
    assert no_torch.stdout.strip() == "True"


def test_the_image_is_the_size_the_development_page_states(image: str) -> None:
    """The page gives the size as `podman images` lists it, with the tolerance this test holds it to."""
    stated = re.search(
        r"lists the built image at about ([\d.]+) GB, which\s+`tests/docker/test_image.py` holds within (\d+) %", page("development")
    )
    assert stated, "the development page no longer states the image's size"
    size_gb, tolerance = float(stated.group(1)), int(stated.group(2)) / 100
    measured = int(podman("image", "inspect", image, "--format", "{{.Size}}").stdout.strip()) / 1e9
    assert abs(measured - size_gb) <= tolerance * size_gb, f"the image is {measured:.2f} GB; the page says about {size_gb} GB"
