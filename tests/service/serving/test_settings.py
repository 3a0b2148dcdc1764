from __future__ import annotations

from pathlib import Path

import pytest
from pydantic import ValidationError

from facing.service.serving.settings import BUNDLED_MODEL, PAPER_PRESET, PRESETS, ROBOT_PRESET, Settings, load_settings


def test_defaults_serve_the_bundled_model_on_the_accurate_route() -> None:
    settings = load_settings([])
    assert settings.model_path == BUNDLED_MODEL and settings.detector == "centernet"
    # Landmarks for as many of the tallest as the budget allows: the robot preset is the default, named.
    assert settings.landmark_people == 32 and settings.frame_budget_ms is None  # no clock: the same frame, the same answer
    assert {name: getattr(settings, name) for name in ROBOT_PRESET} == ROBOT_PRESET


def test_environment_variables_set_values(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("FACING_PORT", "9123")
    monkeypatch.setenv("FACING_MAX_PIXELS", "1000")
    settings = load_settings([])
    assert settings.port == 9123 and settings.max_pixels == 1000


def test_flags_win_over_environment_variables(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("FACING_PORT", "9123")
    assert load_settings(["--port", "9200", "--hog-upscale", "1.5"]).port == 9200


def test_a_missing_model_file_is_refused_at_start(tmp_path: Path) -> None:
    with pytest.raises(ValidationError, match="does not exist"):
        Settings(model_path=tmp_path / "nothing.onnx")


def test_out_of_range_values_are_refused() -> None:
    with pytest.raises(ValidationError):
        Settings(port=70000)
    with pytest.raises(ValidationError):
        Settings(detector="yolo")  # type: ignore[arg-type]


def test_every_validation_error_reads_as_one_line_with_where_and_what() -> None:
    from pydantic import ValidationError

    from facing.core.errors import validation_message
    from facing.core.geometry import CameraModel

    try:
        CameraModel.model_validate({"fx": -1, "fy": "x"})
    except ValidationError as exc:
        message = validation_message(exc.errors(), "camera")
    assert message.startswith("fx: ") and "; fy: " in message and "cx: Field required" in message
    assert validation_message([{"loc": (), "msg": "Input should be an object"}], "camera") == "camera: Input should be an object"
    assert validation_message([], "request") == "the request is invalid"


def test_the_presets_set_their_settings_and_explicit_ones_win(monkeypatch: pytest.MonkeyPatch) -> None:
    for name, preset in PRESETS.items():
        chosen = load_settings(["--preset", name])
        assert {field: getattr(chosen, field) for field in preset} == preset
    assert PAPER_PRESET == {"detector": "hog", "landmark_people": 0}  # the paper's route: HOG and the net alone
    assert load_settings(["--preset", "paper", "--detector", "movenet"]).detector == "movenet"
    monkeypatch.setenv("FACING_PRESET", "paper")
    monkeypatch.setenv("FACING_LANDMARK_PEOPLE", "1")
    from_env = load_settings([])
    assert from_env.detector == "hog" and from_env.landmark_people == 1
    assert load_settings(["--landmark-people", "2"]).landmark_people == 2  # a flag over the environment's preset


def test_an_unknown_preset_is_refused_with_the_choices() -> None:
    with pytest.raises(ValidationError, match="robot"):
        load_settings(["--preset", "drone"])
