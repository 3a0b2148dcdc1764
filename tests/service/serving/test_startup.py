"""How ``python -m facing.service`` starts and refuses to start."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[3]


def run_service(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "facing.service", *args],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=60,
        env={**os.environ, **(env or {})},
    )


def test_a_missing_model_stops_the_start_with_a_clear_message(tmp_path: Path) -> None:
    result = run_service("--server.model-path", str(tmp_path / "absent.onnx"))
    assert result.returncode == 2
    assert "does not exist" in result.stderr and "Traceback" not in result.stderr


def test_a_corrupt_model_stops_the_start_with_a_clear_message(tmp_path: Path) -> None:
    corrupt = tmp_path / "corrupt.onnx"
    corrupt.write_bytes(b"this is not an onnx file")
    result = run_service("--server.model-path", str(corrupt))
    assert result.returncode == 2
    assert "cannot load ONNX model" in result.stderr and "Traceback" not in result.stderr


def test_bad_settings_stop_the_start_with_one_line_and_exit_code_2(tmp_path: Path) -> None:
    for args, env, said in (
        (["--server.port", "not-a-port"], {}, "facing: bad settings: server.port: Input should be a valid integer"),
        (["--planner.camera", '{"fx": 667'], {}, "facing: bad settings: planner.camera: not valid JSON (Expecting ',' delimiter"),
        ([], {"FACING_DETECTOR": "hog"}, "facing: bad settings: settings were renamed when they were nested: FACING_DETECTOR is now"),
        ([], {"FACING_LIMITS": "{max_boxes: 3}"}, "facing: bad settings: limits: not valid JSON"),
    ):
        result = run_service(*args, env=env)
        assert result.returncode == 2, (args, env, result.stderr)
        assert result.stderr.startswith(said) and result.stderr.count("\n") == 1, result.stderr  # one line, no traceback


def imported_after(statement: str) -> set[str]:
    """The modules a fresh interpreter holds after ``statement``, run outside the repository so
    that only the installed package can be imported."""
    code = f"import sys, json\n{statement}\nprint(json.dumps(sorted(sys.modules)))"
    result = subprocess.run([sys.executable, "-c", code], cwd="/", capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    return set(json.loads(result.stdout))


def test_the_service_never_imports_torch_or_training_code() -> None:
    modules = imported_after("import facing.service.__main__, facing.service.serving.http.app")
    assert "facing.service.serving.http.app" in modules  # the probe sees what was imported
    assert not {m for m in modules if m == "torch" or m.startswith(("torch.", "facing.model"))}


def test_the_client_imports_without_the_server_side() -> None:
    modules = imported_after("import facing.client")
    assert "facing.client.rest" in modules
    assert not {m for m in modules if m.startswith(("facing.service", "facing.model", "facing.core", "onnxruntime", "torch", "cv2"))}


def test_nothing_generic_is_importable_from_the_installed_package() -> None:
    for name in ("service", "model", "client", "core"):
        code = f"import importlib.util, sys; sys.exit(importlib.util.find_spec({name!r}) is not None)"
        assert subprocess.run([sys.executable, "-c", code], cwd="/", timeout=60).returncode == 0, f"'import {name}' works outside the clone"


def test_the_yolo_detector_needs_its_model(tmp_path: Path) -> None:
    result = run_service("--detectors.default", "yolo")
    assert result.returncode == 2 and "needs a model of your own: --detectors.yolo.model-path" in result.stderr
    not_yolo = tmp_path / "not-yolo.onnx"
    not_yolo.write_bytes(b"garbage")
    result = run_service("--detectors.default", "yolo", "--detectors.yolo.model-path", str(not_yolo))
    assert result.returncode == 2 and "not a loadable ONNX model" in result.stderr and "Traceback" not in result.stderr


def test_a_broken_map_in_the_maps_dir_stops_the_start(tmp_path: Path) -> None:
    (tmp_path / "home.yaml").write_text("image: home.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n")  # the image is missing
    result = run_service("--planner.maps-dir", str(tmp_path))
    assert result.returncode == 2 and "home.pgm" in result.stderr and "Traceback" not in result.stderr
    (tmp_path / "home.yaml").write_text("image: [unclosed\n")  # not YAML at all
    result = run_service("--planner.maps-dir", str(tmp_path))
    assert result.returncode == 2 and "not a readable map_server map" in result.stderr and "Traceback" not in result.stderr
    result = run_service("--planner.maps-dir", str(tmp_path / "absent"))
    assert result.returncode == 2 and "does not exist" in result.stderr
