"""The CUDA image, built with podman from docker/Dockerfile.cuda as the README's build step builds
the CPU one: it carries ONNX Runtime's GPU build at the lock's version, and with no GPU here it
refuses to start, saying why, unless it is told to fall back to the CPU, where it then serves.
A GPU's speed is not measured here: none is at hand on these machines."""

from __future__ import annotations

import httpx
import pytest

from tests.docker.test_image import as_written, ensure_base, podman, readme_podman_commands, sh, wait_ready
from tests.frames import encode, frame_rgb
from tests.integration.conftest import free_port
from tests.test_lock import pins

pytestmark = pytest.mark.slow
IMAGE = "localhost/facing:cuda-test"
LIMITS = ("--runtime", "runc", "--ulimit", "nofile=1024:1024", "--ulimit", "nproc=1024:1024")


@pytest.fixture(scope="module")
def cuda_image() -> str:
    ensure_base()
    build = as_written(
        readme_podman_commands()[2], (" -f docker/Dockerfile ", " -f docker/Dockerfile.cuda "), (" -t facing .", f" -t {IMAGE} .")
    )
    sh(build, timeout=1800)
    return IMAGE


def test_the_image_carries_the_gpu_build_of_the_locked_onnxruntime(cuda_image: str) -> None:
    found = podman(
        "run", "--rm", *LIMITS, cuda_image, "python", "-c", "import onnxruntime as o; print(o.__version__, *o.get_available_providers())"
    )
    version, *providers = found.stdout.split()
    assert version == str(pins()["onnxruntime"])
    assert {"CUDAExecutionProvider", "TensorrtExecutionProvider"} <= set(providers)


def test_without_a_gpu_it_stops_at_start_and_says_why(cuda_image: str) -> None:
    started = podman("run", "--rm", *LIMITS, cuda_image, check=False, timeout=180)
    assert started.returncode == 2, started.stderr[-2000:]
    assert "execution provider cuda is installed but did not start" in started.stderr


def test_told_to_fall_back_it_serves_on_the_cpu(cuda_image: str) -> None:
    port = free_port()
    name = f"facing-cuda-test-{port}"
    try:
        podman(
            "run", "-d", "--name", name, "--no-healthcheck", *LIMITS, "-e", "FACING_SERVER__PROVIDER_FALLBACK=true",
            "-p", f"127.0.0.1:{port}:8000", cuda_image,
        )  # fmt: skip
        url = f"http://127.0.0.1:{port}"
        wait_ready(url, name)
        networks = httpx.get(f"{url}/v1/model", timeout=10).json()["serving"]["networks"]
        assert networks["orientation"] == "cpu" and networks["landmarks"] == "cpu"
        answer = httpx.post(f"{url}/v1/frames", content=encode(frame_rgb()), headers={"Content-Type": "image/jpeg"}, timeout=60)
        assert answer.status_code == 200, answer.text
        assert "falling back" in podman("logs", name).stderr
    finally:
        podman("rm", "-f", name, check=False, timeout=60)
