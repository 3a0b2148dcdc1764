"""The real image: built with podman from docker/Dockerfile on a locally made Debian base, run, asked.

There is no Docker engine on these machines; podman and runc build and run the Dockerfile
unchanged. The base (Debian bookworm with Python, made by debootstrap and ``podman import``)
stands in for ``python:3.11-slim`` through the Dockerfile's BASE_IMAGE argument and stays in
podman's image store between runs.
"""

from __future__ import annotations

import os
import resource
import shutil
import subprocess
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest

from tests.frames import encode, frame_rgb
from tests.integration.conftest import free_port

pytestmark = pytest.mark.slow
REPO = Path(__file__).resolve().parents[2]
BASE = "localhost/facing-base:bookworm"
IMAGE = "localhost/facing:test"
CA_BUNDLE = "/etc/ssl/certs/ca-certificates.crt"  # HTTPS goes through a re-signing proxy here
PODMAN = ["podman", "--cgroup-manager=cgroupfs", "--events-backend=file"]


def podman(*args: str, timeout: float = 600, check: bool = True) -> subprocess.CompletedProcess[str]:
    result = subprocess.run([*PODMAN, *args], capture_output=True, text=True, timeout=timeout)
    if check and result.returncode != 0:
        raise AssertionError(f"podman {' '.join(args[:2])} failed:\n{result.stdout[-3000:]}\n{result.stderr[-3000:]}")
    return result


def ensure_base() -> None:
    if podman("image", "exists", BASE, check=False).returncode == 0:
        return
    with tempfile.TemporaryDirectory(dir="/var/tmp") as work:
        rootfs = Path(work) / "rootfs"
        subprocess.run(
            [
                "debootstrap",
                "--variant=minbase",
                "--include=python3,python3-pip,python-is-python3,ca-certificates,passwd",
                "bookworm",
                str(rootfs),
                "http://deb.debian.org/debian",
            ],
            check=True,
            capture_output=True,
            timeout=900,
        )
        tar = subprocess.Popen(["tar", "-C", str(rootfs), "-c", "."], stdout=subprocess.PIPE)
        # Debian's pip refuses to install into the system Python unless told; python:3.11-slim has no such rule.
        subprocess.run(
            [*PODMAN, "import", "--change", "ENV PIP_BREAK_SYSTEM_PACKAGES=1", "-", BASE],
            stdin=tar.stdout,
            check=True,
            capture_output=True,
            timeout=600,
        )
        tar.wait()


@pytest.fixture(scope="module")
def image() -> str:
    for tool in ("podman", "runc", "debootstrap"):
        assert shutil.which(tool), f"{tool} is missing: apt-get install -y podman runc debootstrap (the README's test command does it)"
    ensure_base()
    build = [
        "build",
        "--format",
        "docker",
        "--isolation",
        "chroot",
        "--build-arg",
        f"BASE_IMAGE={BASE}",
        "-f",
        "docker/Dockerfile",
        "-t",
        IMAGE,
    ]
    if os.path.exists(CA_BUNDLE):
        build += ["-v", f"{CA_BUNDLE}:{CA_BUNDLE}:ro"]
    subprocess.run([*PODMAN, *build, str(REPO)], check=True, capture_output=True, text=True, timeout=1200)
    return IMAGE


@pytest.fixture
def container(image: str) -> Iterator[str]:
    port = free_port()
    nofile = min(1024, resource.getrlimit(resource.RLIMIT_NOFILE)[1])
    name = f"facing-test-{port}"
    podman(
        "run", "-d", "--name", name, "--runtime", "runc", "--no-healthcheck",
        "--ulimit", f"nofile={nofile}:{nofile}", "--ulimit", "nproc=1024:1024",
        "-e", "FACING_LOG_FORMAT=json", "-p", f"127.0.0.1:{port}:8000", image,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            try:
                if httpx.get(f"http://127.0.0.1:{port}/readyz", timeout=2).status_code == 200:
                    break
            except httpx.TransportError:
                pass
            time.sleep(0.5)
        else:
            raise AssertionError("the container was not ready in 120 s:\n" + podman("logs", name, check=False).stderr[-3000:])
        yield f"http://127.0.0.1:{port}|{name}"
    finally:
        podman("rm", "-f", name, check=False, timeout=60)


def test_the_container_serves_a_frame_and_passes_its_healthcheck(container: str) -> None:
    url, name = container.split("|")
    response = httpx.post(f"{url}/v1/frames", content=encode(frame_rgb()), headers={"Content-Type": "image/jpeg"}, timeout=60)
    assert response.status_code == 200, response.text
    persons = response.json()["persons"]
    assert len(persons) >= 3 and all(p["orientation"]["class"] in range(8) for p in persons)
    assert podman("exec", name, "python", "-m", "service.healthcheck", check=False).returncode == 0
    assert podman("exec", name, "id", "-u").stdout.strip() == "10001"
    no_torch = podman("exec", name, "python", "-c", "import importlib.util as u; print(u.find_spec('torch') is None)")
    assert no_torch.stdout.strip() == "True"
