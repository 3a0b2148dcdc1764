"""The Dockerfile passes hadolint and ships what the service needs and nothing of training."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
DOCKERFILE = REPO / "docker" / "Dockerfile"


def test_hadolint_passes() -> None:
    hadolint = shutil.which("hadolint") or str(Path(sys.executable).parent / "hadolint")
    result = subprocess.run([hadolint, "--failure-threshold", "info", str(DOCKERFILE)], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stdout + result.stderr


def test_the_image_runs_the_service_as_non_root_with_a_readiness_healthcheck() -> None:
    text = DOCKERFILE.read_text()
    assert "ARG BASE_IMAGE=" in text and "FROM ${BASE_IMAGE}" in text
    assert "USER 10001" in text and "HEALTHCHECK" in text and "facing.service.healthcheck" in text
    instructions = [line for line in text.splitlines() if line.strip() and not line.lstrip().startswith("#")]
    assert not any("torch" in line or "[train" in line for line in instructions)  # runtime dependencies only
    assert 'CMD ["python", "-m", "facing.service"]' in text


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


def test_the_compose_file_builds_this_dockerfile() -> None:
    import yaml

    compose = yaml.safe_load((REPO / "docker" / "compose.yaml").read_text())
    facing = compose["services"]["facing"]
    assert facing["build"]["dockerfile"] == "docker/Dockerfile" and "8000:8000" in facing["ports"]
