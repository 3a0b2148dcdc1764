"""The service's one settings object: flags, ``FACING_*`` environment variables, defaults.

Settings are nested by concern (``server``, ``limits``, ``detectors``, ``landmarks``, ``stream``,
``planner``, ``foxglove``), and each group is handed to the code that uses it alone. Flags and variables
follow pydantic-settings' nested convention: ``--detectors.hog.upscale 1.2`` or
``FACING_DETECTORS__HOG__UPSCALE=1.2``; a whole group may be given as JSON (``--server '{"port": 9000}'``).
Flags win over environment variables, which win over defaults. Everything is checked when the
object is built, so a bad value stops the server at start with a message, not mid-request.
``docs/settings.md`` is the table of all of them, made from this module (``settings_doc.py``).
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any, Literal, Self

from pydantic import BaseModel, Field, SecretStr, ValidationError, field_validator, model_validator
from pydantic_settings import BaseSettings, NoDecode, SettingsConfigDict
from pydantic_settings import SettingsError as PydanticSettingsError

from facing.core.errors import validation_message
from facing.core.geometry import CameraModel
from facing.core.onnx_sessions import OnnxOptions, ProviderName
from facing.core.paths import ExistingDir, ExistingFile
from facing.core.view import WINDOW_FRAMES
from facing.service.perception.bundled import BUNDLED_BLAZEPOSE, BUNDLED_CONFIDENCE, BUNDLED_HEAD, BUNDLED_MODEL
from facing.service.perception.detectors.registry import DetectorSettings
from facing.service.perception.imaging import MAX_JPEG_SCANS, MAX_SIDE
from facing.service.perception.keypoint_orientation import DEFAULT_KAPPA

ENV_PREFIX = "FACING_"
ENV_NESTING = "__"


def only_cpu() -> list[ProviderName]:
    return ["cpu"]


class ServerSettings(BaseModel):
    """Where it listens, who may call it, the orientation model and the logs."""

    host: str = Field("127.0.0.1", description="address to listen on (0.0.0.0 in a container)")
    port: int = Field(8000, ge=0, le=65535, description="TCP port (0 picks a free one)")
    model_path: ExistingFile = Field(BUNDLED_MODEL, description="exported ONNX orientation model")
    confidence_path: ExistingFile = Field(
        BUNDLED_CONFIDENCE,
        description="how each answer's confidence is calibrated (JSON, facing fit-confidence; fitted on the eye-level training set)",
    )
    onnx_threads: int = Field(
        0, ge=0, description="ONNX Runtime intra-op threads for a network call alone in the process, for every network (0: one per core)"
    )
    onnx_busy_threads: int = Field(
        1,
        ge=0,
        description="the same for a call while another network call runs, so that frames analysed at once do not take each other's cores (0: as onnx_threads)",
    )
    providers: Annotated[list[ProviderName], NoDecode] = Field(
        default_factory=only_cpu,
        description=(
            "ONNX Runtime execution providers tried in order for every network, comma-separated (tensorrt, cuda, openvino,"
            " cpu); the CPU is always the last resort. tensorrt and cuda need ONNX Runtime's GPU build, openvino its OpenVINO build"
        ),
    )
    provider_fallback: bool = Field(
        False, description="a provider asked for that is not installed or does not start: logged and skipped, instead of stopping the start"
    )
    tensorrt_cache_dir: ExistingDir | None = Field(None, description="TensorRT engines are kept in this folder between starts")
    api_key: SecretStr | None = Field(
        None, description="if set, every route but /healthz, /readyz, / and /static/ needs this key (docs/serving.md)"
    )
    cors_origins: list[str] = Field(
        default_factory=list, description="origins allowed to call the API and open the stream from a browser (JSON list)"
    )
    log_format: Literal["text", "json"] = Field("text", description="log lines as text, or one JSON object per line")
    log_level: Literal["critical", "error", "warning", "info", "debug"] = Field("info", description="log level")

    @field_validator("providers", mode="before")
    @classmethod
    def _comma_separated(cls, value: Any) -> Any:
        # FACING_SERVER__PROVIDERS=cuda,cpu as docs/providers.md writes it; a JSON list works too.
        if isinstance(value, str):
            text = value.strip()
            return json.loads(text) if text.startswith("[") else [name.strip() for name in text.split(",") if name.strip()]
        return value

    def onnx(self) -> OnnxOptions:
        """How every network's ONNX Runtime session is opened."""
        return OnnxOptions(
            threads=self.onnx_threads,
            busy_threads=self.onnx_busy_threads,
            providers=tuple(self.providers),
            fallback=self.provider_fallback,
            tensorrt_cache=self.tensorrt_cache_dir,
        )


class LimitSettings(BaseModel):
    """What one request, one frame and the whole server may cost (docs/limits.md)."""

    max_request_bytes: int = Field(10 * 1024 * 1024, gt=0, description="largest request body accepted")
    max_json_bytes: int = Field(
        512 * 1024,
        gt=0,
        description="largest JSON body accepted (an inline map, a JSON map upload): JSON parses holding Python's lock, stalling other"
        " requests meanwhile; big maps go as yaml and image",
    )
    max_pixels: int = Field(4096 * 4096, gt=0, description="largest decoded image (width × height); stops decompression bombs")
    max_boxes: int = Field(256, gt=0, description="most boxes one request may give")
    max_concurrent_frames: int = Field(
        4, gt=0, le=64, description="frames decoded and analysed at once, REST and streams together; more wait their turn"
    )
    max_connections: int = Field(
        64, gt=0, description="open HTTP and WebSocket connections at once; more are answered 503 (each may hold a request body)"
    )
    detection_max_side: int = Field(
        1280,
        ge=128,
        le=8192,
        description="frames longer than this are shrunk for the detector (its boxes scaled back); crops stay full-size",
    )
    max_side: int = Field(
        MAX_SIDE, ge=64, le=32766, description="longest side of an image accepted (checked from its header, before decoding), pixels"
    )
    max_jpeg_scans: int = Field(
        MAX_JPEG_SCANS,
        ge=1,
        description="most scans a JPEG may hold (a camera's progressive JPEG has about 10); more is refused before decoding",
    )
    decode_timeout_s: float = Field(
        10.0,
        gt=0,
        description=(
            "most time one image's decoding may take, in a worker, from when it is queued; past it the request is refused and"
            " its slot freed (a backstop: the header checks bound decoding first)"
        ),
    )
    header_timeout_s: float = Field(
        10.0, gt=0, description="a connection that has not sent a whole request's headers within this is closed"
    )
    body_timeout_s: float = Field(30.0, gt=0, description="a request body not received whole within this of its headers is answered 408")
    keep_alive_timeout_s: float = Field(5.0, gt=0, description="an idle keep-alive connection is closed after this")
    ws_max_messages_per_s: float = Field(
        120.0,
        gt=0,
        description="messages per second a WebSocket may send on average, counted before any is parsed; never below 2 × stream.max_fps",
    )
    ws_max_protocol_errors: int = Field(
        20,
        ge=1,
        description=(
            "refused messages (over ws_max_messages_per_s, or control messages refused) a WebSocket may send at once before"
            " it is closed with 1008, as many forgiven a minute; replies to refusals go out at most 4 a second after these"
        ),
    )


class LandmarkSettings(BaseModel):
    """Body keypoints and 3D body landmarks (BlazePose GHUM), and how they weigh into the orientation."""

    people: int = Field(
        32,
        ge=0,
        le=32,
        description=(
            "most of a frame's tallest people (or crops) that get 3D body landmarks, fused into the orientation, as far as"
            " a REST budget (budget_ms, frame_budget_ms) or the stream's budget allows; 0: none (the net alone, as in --preset paper)"
        ),
    )
    # No clock by default: the same frame gets the same answer, however busy the machine is.
    frame_budget_ms: float | None = Field(
        None,
        gt=0,
        description=(
            "REST: a latency budget for the landmark pass (a request's budget_ms wins): the tallest people are read one by one"
            " while the frame's analysis has taken less than this, the tallest always, the rest keep the net's answer;"
            " none: all of the landmarks.people tallest. Streams share theirs by their own budget"
        ),
    )
    model_path: ExistingFile = Field(BUNDLED_BLAZEPOSE, description="BlazePose GHUM landmark ONNX model (scripts/convert_blazepose)")
    head: bool = Field(
        False,
        description=(
            "pool the learned orientation head (head_path) into the orientation of each eye-level person whose landmarks are read;"
            " off by default: chosen on the eye-level training set, it read the dev set 7.9 points lower (docs/training.md)"
        ),
    )
    view_from_people: bool = Field(
        True,
        description="with no camera model, estimate from the frame's people (their heights against their foot points) whether the camera "
        "looks down on them, and read the frame as seen from above where it is 2.5 m up or higher; the answer's image.view says what was used",
    )
    stream_order: Literal["turn", "due"] = Field(
        "turn",
        description="which people a stream's frame reads landmarks for when its budget affords fewer than all: 'turn', the "
        "tallest in turn; 'due', those whose tracks are most due a reading (never read, longest ago, turning, walking or unsure "
        "first; issue 39's R2 in docs/variants.md); the others carry their track's orientation (landmarks_age_s)",
    )
    view_frames: int = Field(
        WINDOW_FRAMES,
        ge=1,
        le=3000,
        description="on a stream, how many of its last frames' people estimate the view together, the frame's own included "
        "(1: each frame alone, V2 in docs/variants.md; the default is V3's, chosen on PETS train); a detector's boxes are the evidence, not the tracker's; a change of the frames' size starts afresh",
    )
    head_path: ExistingFile | None = Field(
        BUNDLED_HEAD if BUNDLED_HEAD.is_file() else None,
        description="the learned orientation head's ONNX file (facing train-head); its weight in the pool is in its metadata",
    )
    refine: bool = Field(
        False, description="a second landmark pass on the region the first pass's landmarks give (MediaPipe's tracking), twice the cost"
    )
    keypoint_kappa: float = Field(
        DEFAULT_KAPPA,
        ge=0.0,
        le=50.0,
        description="how strongly the 2D keypoints' θ (detector 'movenet') is weighed into the net's probabilities; 0: not at all",
    )

    @model_validator(mode="after")
    def a_head_to_pool(self) -> LandmarkSettings:
        if self.head and self.head_path is None:
            raise ValueError("head is on but no head is bundled or given: set landmarks.head_path, or landmarks.head false")
        return self


class PlannerSettings(BaseModel):
    """Where people stand and where the robot should go: the camera, the robot, the maps."""

    camera: CameraModel | None = Field(
        None,
        description="default camera model (JSON: fx, fy, cx, cy, height_m, pitch_rad; optionally roll_rad, yaw_rad, x_m, y_m, distortion) "
        "for floor positions; requests may give their own",
    )
    robot_radius_m: float = Field(0.3, gt=0, le=2, description="the robot's radius; free space is inflated by it")
    second_look_below: float = Field(
        1.0,
        ge=0,
        le=1,
        description="propose a second look at a person when their orientation's confidence is below this (0: never; 1, the default: always); "
        "0.5 asks for one where the answer is more likely wrong than right (27 % of the eye-level dev set's people)",
    )
    maps_dir: ExistingDir | None = Field(None, description="map_server YAML files loaded at start, each by its file stem as map id")
    max_maps: int = Field(32, gt=0, description="most maps stored at once")
    max_map_cells: int = Field(4096 * 4096, gt=0, description="largest map, width × height cells")
    max_stored_cells: int = Field(
        4 * 4096 * 4096,
        gt=0,
        description="most cells of all stored maps together (two bytes a cell in memory); past it a PUT is a 507",
    )
    replace_folder_maps: bool = Field(
        False, description="whether clients may replace or delete the maps loaded from maps_dir (else they are read-only: 409)"
    )
    grid_cache_bytes: int = Field(
        256 * 1024 * 1024,
        gt=0,
        description="most bytes of inflated maps kept for the planner (one per map and robot radius, least recent out)",
    )


class StreamSettings(BaseModel):
    """The WebSocket streams."""

    max_streams: int = Field(4, gt=0, description="most WebSocket streams served at once; more are refused")
    max_fps: float = Field(
        30.0, gt=0, description="frames per second a stream may send on average; frames above it are refused and counted"
    )
    max_burst: int = Field(10, ge=1, description="frames a stream may send at once, above max_fps, before the rate limit refuses them")
    budget_ms: float = Field(
        150.0, gt=0, description="default latency budget of a stream: frames older than this when their turn comes are dropped"
    )
    pipeline: bool = Field(
        True,
        description="run a stream's frames in two stages at once: the next frame decoded and detected while the one before "
        "reads its landmarks (two cores busy; answers still in frame order), on the WebSocket, the ROS 2 node and the bag "
        "command alike; false: one frame at a time",
    )
    handoff: Literal["ahead", "late"] = Field(
        "ahead",
        description="with stream.pipeline, when a stream's first stage takes its next frame (WebSocket, ROS 2 node, bag): 'ahead', "
        "as soon as it has handed one on; 'late', once the second stage has taken it, so the frame detected is the newest "
        "(P2 in docs/variants.md: at 15 fps it answered fewer frames, older, than 'ahead')",
    )


class FoxgloveSettings(BaseModel):
    """The live Foxglove view (docs/robots.md): off unless a port or a recording is given."""

    port: int | None = Field(
        None, ge=0, le=65535, description="serve the Foxglove WebSocket protocol on this port (0 picks a free one); none: off"
    )
    host: str = Field("127.0.0.1", description="address the Foxglove server listens on")
    record: Path | None = Field(
        None, description="also record every stream's Foxglove messages to this new MCAP file (finished at shutdown)"
    )

    @field_validator("record")
    @classmethod
    def _new_file_in_a_folder(cls, path: Path | None) -> Path | None:
        # Checked at start: a recording that cannot be opened would otherwise fail after the models load.
        if path is None:
            return None
        if path.exists():
            raise ValueError(f"{path} exists: a recording is never written over; give a new file")
        if not path.parent.is_dir():
            raise ValueError(f"{path.parent} is not a folder")
        return path


# The paper's route (docs/routes.md, "Presets"): HOG finds the people and the 32 × 32 net alone says which
# way they face; near chance at eye level (19.7 % top-1 on the eye-level dev set), kept to
# reproduce the paper and its PETS numbers. `robot` names the defaults, for settings that say it.
PAPER_PRESET: dict[str, Any] = {"detectors": {"default": "hog"}, "landmarks": {"people": 0}}
ROBOT_PRESET: dict[str, Any] = {"detectors": {"default": "centernet"}, "landmarks": {"people": 32}}
PRESETS: dict[str, dict[str, Any]] = {"paper": PAPER_PRESET, "robot": ROBOT_PRESET}


def merged(base: Mapping[str, Any], changes: Mapping[str, Any]) -> dict[str, Any]:
    """``base`` with ``changes`` over it, group by group: a nested group changes only the fields it names."""
    out = dict(base)
    for key, value in changes.items():
        old = out.get(key)
        if isinstance(value, Mapping) and isinstance(old, Mapping):
            out[key] = merged(old, value)
        elif isinstance(value, Mapping) and isinstance(old, BaseModel):
            out[key] = merged(old.model_dump(), value)
        else:
            out[key] = value
    return out


class Settings(BaseSettings):
    """Facing: which way each person in a frame faces."""

    model_config = SettingsConfigDict(
        env_prefix=ENV_PREFIX,
        env_nested_delimiter=ENV_NESTING,
        nested_model_default_partial_update=True,
        cli_kebab_case=True,
        cli_prog_name="python -m facing.service",
        extra="forbid",
    )

    preset: Literal["paper", "robot"] | None = Field(
        None,
        description=(
            "paper: the paper's route (HOG and the net alone); robot: the defaults by name (CenterNet, 3D landmarks for"
            " as many of the tallest as the budget allows); settings given explicitly still win"
        ),
    )
    server: ServerSettings = Field(default_factory=ServerSettings)
    limits: LimitSettings = Field(default_factory=LimitSettings)
    detectors: DetectorSettings = Field(default_factory=DetectorSettings)
    landmarks: LandmarkSettings = Field(default_factory=LandmarkSettings)
    stream: StreamSettings = Field(default_factory=StreamSettings)
    planner: PlannerSettings = Field(default_factory=PlannerSettings)
    foxglove: FoxgloveSettings = Field(default_factory=FoxgloveSettings)

    @model_validator(mode="before")
    @classmethod
    def _apply_preset(cls, data: Any) -> Any:
        if not isinstance(data, dict) or data.get("preset") is None:
            return data
        preset = PRESETS.get(str(data["preset"]))
        if preset is None:
            return data  # the field's own check names the choices
        return merged(preset, data)

    def changed(self, changes: Mapping[str, Any]) -> Self:
        """These settings with ``changes`` (nested like the groups: ``{"detectors": {"default": "hog"}}``),
        checked again; the environment is not read again."""
        return self.model_validate(merged(self.model_dump(), changes))


# Settings' flat names before they were nested (2026-12): a variable still set by its old name is
# an error at start, not silently ignored (the old FACING_API_KEY would leave a server open).
RENAMED: dict[str, str] = {
    **{
        name: f"server.{name}"
        for name in ("host", "port", "model_path", "onnx_threads", "api_key", "cors_origins", "log_format", "log_level")
    },
    **{
        name: f"limits.{name}"
        for name in ("max_request_bytes", "max_pixels", "max_boxes", "max_concurrent_frames", "max_connections", "detection_max_side")
    },
    "detector": "detectors.default",
    "nms_iou": "detectors.nms_iou",
    **{
        f"hog_{name}": f"detectors.hog.{name}"
        for name in ("upscale", "scale_step", "levels", "grayscale", "hit_threshold", "box_calibration")
    },
    "haar_box_calibration": "detectors.haar.box_calibration",
    **{f"movenet_{name}": f"detectors.movenet.{name}" for name in ("model_path", "size", "score_threshold", "refine_people")},
    **{f"centernet_{name}": f"detectors.centernet.{name}" for name in ("model_path", "score_threshold", "min_height")},
    **{f"yolo_{name}": f"detectors.yolo.{name}" for name in ("model_path", "score_threshold")},
    "keypoint_kappa": "landmarks.keypoint_kappa",
    "landmark_people": "landmarks.people",
    "frame_budget_ms": "landmarks.frame_budget_ms",
    "landmark_model_path": "landmarks.model_path",
    "landmark_refine": "landmarks.refine",
    **{name: f"planner.{name}" for name in ("camera", "robot_radius_m", "maps_dir", "max_maps", "max_map_cells")},
    "max_streams": "stream.max_streams",
    "max_stream_fps": "stream.max_fps",
    "max_stream_burst": "stream.max_burst",
    "stream_budget_ms": "stream.budget_ms",
}


def env_name(path: str) -> str:
    """The environment variable of a setting's dotted path: ``detectors.hog.upscale`` → ``FACING_DETECTORS__HOG__UPSCALE``."""
    return ENV_PREFIX + ENV_NESTING.join(part.upper() for part in path.split("."))


def environment(changes: Mapping[str, Any], prefix: str = "") -> str:
    """``changes`` (nested like the groups) as the environment variables that make them, for docs and reports."""
    parts = []
    for key, value in changes.items():
        path = f"{prefix}{key}"
        if isinstance(value, Mapping):
            parts.append(environment(value, path + "."))
        else:
            parts.append(f"{env_name(path)}={value:g}" if isinstance(value, float) else f"{env_name(path)}={value}")
    return " ".join(parts)


def renamed_variables(environ: Mapping[str, str]) -> list[str]:
    """What to tell about each variable of ``environ`` that is still set by its old flat name."""
    stale = [f"{ENV_PREFIX}{old.upper()} is now {env_name(new)}" for old, new in RENAMED.items() if f"{ENV_PREFIX}{old.upper()}" in environ]
    if not environ.get(f"{ENV_PREFIX}SERVER", "{").lstrip().startswith("{"):
        stale.append(f"{ENV_PREFIX}SERVER is the server group as JSON; the client's server URL is {ENV_PREFIX}URL")
    return stale


class RenamedSettings(ValueError):
    """Variables still set by the flat names settings had before they were nested."""


def load_settings(argv: list[str] | None = None) -> Settings:
    """Settings from ``argv`` flags (``--server.model-path``, …) over ``FACING_*`` variables.

    Raises ``RenamedSettings``, pydantic's ``ValidationError`` or pydantic-settings' ``SettingsError``
    (all ``ValueError``): ``settings_problem`` says any of them in one line."""
    stale = renamed_variables(os.environ)
    if stale:
        raise RenamedSettings("settings were renamed when they were nested: " + "; ".join(stale))
    return Settings(_cli_parse_args=argv if argv is not None else True)


# What loading the settings raises for settings that cannot be used (``settings_problem`` says each in one line).
SETTINGS_ERRORS = (ValidationError, PydanticSettingsError, RenamedSettings)


def broken_json(value: Any) -> str | None:
    """Why ``value`` is not the JSON it was meant to be, where it is a string that starts like JSON and does not parse."""
    if not isinstance(value, str) or not value.lstrip().startswith(("{", "[")):
        return None
    try:
        json.loads(value)
    except json.JSONDecodeError as exc:
        return f"not valid JSON ({exc})"
    return None


def settings_problem(exc: ValueError) -> str:
    """What is wrong with the settings, in one line: each field with what it must be, and a value
    meant as JSON that does not parse said to be broken JSON (not "not a dictionary")."""
    if isinstance(exc, ValidationError):
        problems = [{**p, "msg": broken_json(p.get("input")) or p["msg"]} for p in exc.errors(include_url=False)]
        return validation_message(problems, "settings")
    if isinstance(exc, PydanticSettingsError) and isinstance(exc.__cause__, json.JSONDecodeError):
        field = re.search(r'field "([^"]+)"', str(exc))
        where = "a flag" if "Cli" in str(exc) else "a FACING_* variable"
        return f"{field.group(1) if field else 'a group'}: not valid JSON ({exc.__cause__}), as {where} gives it"
    return str(exc)
