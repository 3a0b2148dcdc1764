from __future__ import annotations

import pytest
from pydantic import ValidationError
from pydantic_settings import SettingsError as PydanticSettingsError

from facing.service.config.settings import (
    PAPER_PRESET,
    PRESETS,
    RENAMED,
    ROBOT_PRESET,
    LandmarkSettings,
    Settings,
    env_name,
    environment,
    load_settings,
    settings_problem,
)
from facing.service.config.settings_doc import rows
from facing.service.perception.bundled import BUNDLED_HEAD, BUNDLED_MODEL
from facing.service.perception.detectors.hog import DETECTOR as HOG


def test_defaults_serve_the_bundled_model_on_the_accurate_route() -> None:
    settings = load_settings([])
    assert settings.server.model_path == BUNDLED_MODEL and settings.detectors.default == "centernet"
    # Landmarks for as many of the tallest as the budget allows: the robot preset is the default, named.
    assert settings.landmarks.people == 32 and settings.landmarks.frame_budget_ms is None  # no clock: the same frame, the same answer
    assert settings.changed(ROBOT_PRESET) == settings


def test_environment_variables_set_values(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("FACING_SERVER__PORT", "9123")
    monkeypatch.setenv("FACING_LIMITS__MAX_PIXELS", "1000")
    settings = load_settings([])
    assert settings.server.port == 9123 and settings.limits.max_pixels == 1000


def test_flags_win_over_environment_variables(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("FACING_SERVER__PORT", "9123")
    assert load_settings(["--server.port", "9200", "--detectors.hog.upscale", "1.5"]).server.port == 9200


def test_a_group_is_changed_field_by_field_from_flags_variables_or_json(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("FACING_DETECTORS__HOG__LEVELS", "7")
    settings = load_settings(["--detectors.hog.upscale", "1.2"])
    hog = settings.detectors.own(HOG)
    assert (hog.upscale, hog.levels, hog.scale_step) == (1.2, 7, 1.2)  # the rest of the group keeps its defaults
    assert load_settings(["--server", '{"port": 9001}']).server.host == "127.0.0.1"


@pytest.mark.parametrize(
    "flags",
    [
        ["--server.model-path", "nothing.onnx"],
        ["--detectors.centernet.model-path", "nothing.onnx"],
        ["--landmarks.model-path", "nothing.onnx"],
        ["--planner.maps-dir", "no/such/folder"],
    ],
)
def test_a_missing_file_or_folder_is_refused_at_start(flags: list[str]) -> None:
    with pytest.raises(ValidationError, match="does not exist"):
        load_settings(flags)


def test_out_of_range_values_are_refused_with_the_group_named() -> None:
    with pytest.raises(ValidationError, match="server.port"):
        Settings(server={"port": 70000})  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="needs a model of your own"):
        Settings(detectors={"default": "yolo"})  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="must be one of hog, haar, movenet, centernet, yolo"):
        Settings(detectors={"default": "sonar"})  # type: ignore[arg-type]


def test_a_variable_set_by_its_old_flat_name_stops_the_start_with_the_new_name(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("FACING_DETECTOR", "hog")
    monkeypatch.setenv("FACING_API_KEY", "s3cret")  # silently ignored, it would leave the server open
    with pytest.raises(ValueError, match="FACING_API_KEY is now FACING_SERVER__API_KEY; FACING_DETECTOR is now FACING_DETECTORS__DEFAULT"):
        load_settings([])


def test_the_clients_old_server_variable_is_told_apart_from_the_server_group(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("FACING_SERVER", "http://robot:8000")
    with pytest.raises(ValueError, match="FACING_URL"):
        load_settings([])
    monkeypatch.setenv("FACING_SERVER", '{"port": 9002}')
    assert load_settings([]).server.port == 9002


def test_every_old_name_points_at_a_setting_that_exists() -> None:
    paths = {row.path for row in rows(Settings)}
    variables = {row.variable for row in rows(Settings)}
    assert len(RENAMED) > 30
    pointing_nowhere = [f"{old} → {new}" for old, new in RENAMED.items() if new not in paths or env_name(new) not in variables]
    assert not pointing_nowhere, pointing_nowhere


def test_a_broken_json_value_is_said_to_be_broken_json_not_a_wrong_type(monkeypatch: pytest.MonkeyPatch) -> None:
    with pytest.raises(ValidationError) as flag:
        load_settings(["--planner.camera", '{"fx": 667'])
    assert settings_problem(flag.value) == "planner.camera: not valid JSON (Expecting ',' delimiter: line 1 column 11 (char 10))"
    with pytest.raises(PydanticSettingsError) as group:
        load_settings(["--planner", '{"robot_radius_m": 0.4'])
    assert settings_problem(group.value).startswith("planner: not valid JSON (") and "as a flag gives it" in settings_problem(group.value)
    with pytest.raises(ValidationError) as wrong:  # JSON that parses but is not a camera: pydantic's own words
        load_settings(["--planner.camera", '{"fx": 667}'])
    assert "planner.camera.fy: Field required" in settings_problem(wrong.value)
    monkeypatch.setenv("FACING_SERVER", "{port: 9000}")
    with pytest.raises(PydanticSettingsError) as variable:
        load_settings([])
    assert "server: not valid JSON" in settings_problem(variable.value) and "FACING_* variable" in settings_problem(variable.value)


def test_changed_rechecks_and_leaves_the_original_alone() -> None:
    settings = load_settings([])
    hog = settings.changed({"detectors": {"default": "hog"}})
    assert (hog.detectors.default, settings.detectors.default) == ("hog", "centernet")
    assert hog.detectors.own(HOG) == settings.detectors.own(HOG)
    with pytest.raises(ValidationError):
        settings.changed({"stream": {"budget_ms": -1}})


def test_environment_writes_the_variables_of_nested_changes() -> None:
    changes = {"detectors": {"default": "movenet", "movenet": {"refine_people": 2}}, "landmarks": {"keypoint_kappa": 6.0}}
    assert environment(changes) == (
        "FACING_DETECTORS__DEFAULT=movenet FACING_DETECTORS__MOVENET__REFINE_PEOPLE=2 FACING_LANDMARKS__KEYPOINT_KAPPA=6"
    )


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
        assert chosen.changed(preset) == chosen
    assert PAPER_PRESET == {"detectors": {"default": "hog"}, "landmarks": {"people": 0}}  # the paper's route: HOG and the net alone
    assert load_settings(["--preset", "paper", "--detectors.default", "movenet"]).detectors.default == "movenet"
    monkeypatch.setenv("FACING_PRESET", "paper")
    monkeypatch.setenv("FACING_LANDMARKS__PEOPLE", "1")
    from_env = load_settings([])
    assert from_env.detectors.default == "hog" and from_env.landmarks.people == 1
    assert load_settings(["--landmarks.people", "2"]).landmarks.people == 2  # a flag over the environment's preset


def test_an_unknown_preset_is_refused_with_the_choices() -> None:
    with pytest.raises(ValidationError, match="robot"):
        load_settings(["--preset", "drone"])


def test_providers_are_named_comma_separated_or_as_json(monkeypatch: pytest.MonkeyPatch) -> None:
    assert load_settings([]).server.onnx().providers == ("cpu",)
    monkeypatch.setenv("FACING_SERVER__PROVIDERS", "tensorrt, cuda,cpu")
    assert load_settings([]).server.onnx().providers == ("tensorrt", "cuda", "cpu")
    assert load_settings(["--server.providers", '["openvino"]']).server.onnx().providers == ("openvino",)
    monkeypatch.setenv("FACING_SERVER__PROVIDERS", "gpu")
    with pytest.raises(ValidationError, match="'tensorrt', 'cuda', 'openvino' or 'cpu'"):
        load_settings([])


def test_the_bundled_head_is_off_unless_asked_for_and_on_without_one_is_refused() -> None:
    defaults = load_settings([]).landmarks
    assert defaults.head is False and defaults.head_path == BUNDLED_HEAD  # docs/training.md says why it is off
    assert load_settings(["--landmarks.head", "true"]).landmarks.head is True
    with pytest.raises(ValidationError, match="no head is bundled or given"):
        LandmarkSettings(head=True, head_path=None)
    with pytest.raises(ValidationError, match="head_path"):
        load_settings(["--landmarks.head-path", "/no/such/head.onnx"])
