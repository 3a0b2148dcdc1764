"""The Dockerfiles pass hadolint and ship what the service needs and nothing of training; the CUDA
one swaps in the GPU build of the very ONNX Runtime the lock pins."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
DOCKERFILE = REPO / "docker" / "Dockerfile"
CUDA_DOCKERFILE = REPO / "docker" / "Dockerfile.cuda"
BOTH = pytest.mark.parametrize("dockerfile", [DOCKERFILE, CUDA_DOCKERFILE], ids=["cpu", "cuda"])


def pins(path: Path) -> dict[str, str]:
    lines = [line.split("#")[0].strip() for line in path.read_text().splitlines()]
    return dict(line.split("==") for line in lines if line)


@BOTH
def test_hadolint_passes(dockerfile: Path) -> None:
    hadolint = shutil.which("hadolint") or str(Path(sys.executable).parent / "hadolint")
    result = subprocess.run([hadolint, "--failure-threshold", "info", str(dockerfile)], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stdout + result.stderr


@BOTH
def test_the_image_runs_the_service_as_non_root_with_a_readiness_healthcheck(dockerfile: Path) -> None:
    text = dockerfile.read_text()
    assert "ARG BASE_IMAGE=" in text and "FROM ${BASE_IMAGE}" in text
    assert "USER 10001" in text and "HEALTHCHECK" in text and "facing.service.healthcheck" in text
    instructions = [line for line in text.splitlines() if line.strip() and not line.lstrip().startswith("#")]
    assert not any("torch" in line or "[train" in line for line in instructions)  # runtime dependencies only
    assert 'CMD ["python", "-m", "facing.service"]' in text


def test_the_cuda_image_swaps_in_the_gpu_build_of_the_locked_onnxruntime() -> None:
    main, cuda = pins(REPO / "requirements-lock.txt"), pins(REPO / "docker" / "requirements-cuda-lock.txt")
    assert cuda["onnxruntime-gpu"] == main["onnxruntime"]
    assert {name: version for name, version in cuda.items() if name in main} == {name: main[name] for name in cuda if name in main}
    assert "onnxruntime-gpu[cuda,cudnn]==" + main["onnxruntime"] in (REPO / "docker" / "requirements-cuda.in").read_text()
    assert "docker/requirements-cuda-lock.txt" in (REPO / "scripts" / "lock").read_text()
    text = CUDA_DOCKERFILE.read_text()
    swap = text.index("pip uninstall --yes onnxruntime")
    assert text.index("bash docker/pip-install.sh .") < swap < text.index("--no-deps -r docker/requirements-cuda-lock.txt")
    assert "FACING_SERVER__PROVIDERS=cuda" in text


def test_the_kubernetes_manifests_validate() -> None:
    validate = shutil.which("kubernetes-validate") or str(Path(sys.executable).parent / "kubernetes-validate")
    manifests = sorted(str(p) for p in (REPO / "docker" / "k8s").glob("*.yaml"))
    assert len(manifests) == 3
    result = subprocess.run([validate, "--strict", *manifests], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr


def test_the_manifests_probe_health_limit_resources_and_keep_streams_on_one_pod() -> None:
    import yaml

    documents = {d["kind"]: d for p in (REPO / "docker" / "k8s").glob("*.yaml") for d in yaml.safe_load_all(p.read_text())}
    container = documents["Deployment"]["spec"]["template"]["spec"]["containers"][0]
    assert container["readinessProbe"]["httpGet"]["path"] == "/readyz" and container["livenessProbe"]["httpGet"]["path"] == "/healthz"
    assert container["resources"]["limits"]["cpu"] and container["resources"]["limits"]["memory"]
    assert documents["Service"]["spec"]["sessionAffinity"] == "ClientIP"
    assert documents["HorizontalPodAutoscaler"]["spec"]["scaleTargetRef"]["name"] == "facing"


def test_the_deployment_s_settings_keep_the_memory_bound_within_its_memory_limit() -> None:
    import yaml

    from facing.service.config.memory import memory_bound_mib
    from facing.service.config.settings import load_settings

    documents = {d["kind"]: d for p in (REPO / "docker" / "k8s").glob("*.yaml") for d in yaml.safe_load_all(p.read_text())}
    container = documents["Deployment"]["spec"]["template"]["spec"]["containers"][0]
    env = {item["name"]: item["value"] for item in container["env"] if item["name"].startswith("FACING_")}
    with pytest.MonkeyPatch.context() as patch:
        for name, value in env.items():
            patch.setenv(name, value)
        settings = load_settings([])
    limit = container["resources"]["limits"]["memory"]
    assert limit.endswith("Gi") or limit.endswith("Mi"), limit
    limit_mib = float(limit[:-2]) * (1024 if limit.endswith("Gi") else 1)
    bound = memory_bound_mib(settings)
    assert bound <= limit_mib, f"the settings allow {bound:.0f} MiB in a {limit} limit (docs/limits.md)"


def test_the_compose_file_builds_this_dockerfile() -> None:
    import yaml

    compose = yaml.safe_load((REPO / "docker" / "compose.yaml").read_text())
    facing = compose["services"]["facing"]
    assert facing["build"]["dockerfile"] == "docker/Dockerfile" and "8000:8000" in facing["ports"]
    cuda = compose["services"]["facing-cuda"]
    assert cuda["build"]["dockerfile"] == "docker/Dockerfile.cuda" and cuda["profiles"] == ["cuda"]
    (device,) = cuda["deploy"]["resources"]["reservations"]["devices"]
    assert device["driver"] == "nvidia" and device["capabilities"] == ["gpu"]


def docker_form(pattern: str) -> str:
    """A .gitignore pattern as .dockerignore writes it: .dockerignore matches from the context's root
    only, so a pattern git applies at any depth (no slash but a trailing one) needs ``**/``."""
    if pattern.startswith("/"):
        return pattern[1:]
    return pattern if "/" in pattern.rstrip("/") else f"**/{pattern}"


def ignore_lines(path: Path) -> list[str]:
    return [line.strip() for line in path.read_text().splitlines() if line.strip() and not line.startswith("#")]


def test_the_build_context_leaves_out_everything_git_ignores() -> None:
    """What the docs' examples write in the clone (a 34 MB annotated.webm, frame.jpg), the venvs and
    the site never reach the image's build context."""
    wanted = {docker_form(p) for p in ignore_lines(REPO / ".gitignore")}
    assert {"**/.venv/", "frame.jpg", "annotated.webm", "**/site/"} <= wanted  # the translation reads the file
    missing = wanted - set(ignore_lines(REPO / ".dockerignore"))
    assert not missing, f".dockerignore lets in what .gitignore ignores: {sorted(missing)}"
