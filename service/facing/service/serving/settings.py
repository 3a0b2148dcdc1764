"""The service's one settings object: flags, ``FACING_*`` environment variables, defaults.

Flags win over environment variables, which win over defaults. Everything is checked when
the object is built, so a bad value stops the server at start with a message, not mid-request.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, Field, SecretStr, field_validator, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

from facing.core.geometry import CameraModel
from facing.service.perception.centernet import FITTED_MIN_HEIGHT, FITTED_SCORE_THRESHOLD
from facing.service.perception.detector import DetectorName
from facing.service.perception.keypoint_orientation import DEFAULT_KAPPA

MODELS_DIR = Path(__file__).resolve().parents[1] / "models"  # the networks the service serves, with their cards
BUNDLED_MODEL = MODELS_DIR / "orientation.onnx"
BUNDLED_MOVENET = BUNDLED_MODEL.with_name("movenet-multipose.onnx")
BUNDLED_BLAZEPOSE = BUNDLED_MODEL.with_name("blazepose-full.onnx")
BUNDLED_CENTERNET = BUNDLED_MODEL.with_name("centernet.onnx")


class ServerSettings(BaseModel):
    """Where it listens, who may call it, the orientation model and the logs."""

    host: str = Field("127.0.0.1", description="address to listen on (0.0.0.0 in a container)")
    port: int = Field(8000, ge=0, le=65535, description="TCP port (0 picks a free one)")
    model_path: Path = Field(BUNDLED_MODEL, description="exported ONNX orientation model")
    onnx_threads: int = Field(1, ge=0, description="ONNX Runtime intra-op threads per call (0: one per core)")
    api_key: SecretStr | None = Field(None, description="if set, every route but /healthz and /readyz needs 'Authorization: Bearer KEY'")
    cors_origins: list[str] = Field(default_factory=list, description="origins allowed to call the API from a browser (JSON list)")
    log_format: Literal["text", "json"] = Field("text", description="log lines as text, or one JSON object per line")
    log_level: Literal["critical", "error", "warning", "info", "debug"] = Field("info", description="log level")

    @field_validator("model_path")
    @classmethod
    def _model_file_exists(cls, path: Path | None) -> Path | None:
        if path is not None and not path.is_file():
            raise ValueError(f"model file {path} does not exist")
        return path


class LimitSettings(BaseModel):
    """What one request, one frame and the whole server may cost (README, "Limits")."""

    max_request_bytes: int = Field(10 * 1024 * 1024, gt=0, description="largest request body accepted")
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


class DetectorSettings(BaseModel):
    """The person detectors: which one by default, and each one's knobs."""

    # CenterNet finds the large, close, sitting and crowded people of a robot's view (169 of the
    # eye-level dev set's first 179 at IoU 0.3, MoveNet at 384 px 158, HOG 27) with precision 0.94
    # on PETS; HOG, the paper's detector, is --preset paper.
    detector: DetectorName = Field("centernet", description="person detector used when a request gives no boxes")
    nms_iou: float = Field(0.4, gt=0.0, le=1.0, description="non-maximum suppression overlap for detections")
    hog_upscale: float = Field(1.5, gt=0.5, le=4.0, description="frame scale before HOG (its window holds a person 96 px tall)")
    hog_scale_step: float = Field(1.2, gt=1.0, le=2.0, description="HOG pyramid: scale between levels")
    hog_levels: int = Field(
        5, ge=1, le=64, description="HOG pyramid: levels from the upscaled frame down (5 × 1.2 from 1.5×: people 64–140 px)"
    )
    hog_grayscale: bool = Field(True, description="HOG on the grey image: the same F1 on PETS, about a fifth faster")
    hog_hit_threshold: float = Field(
        -0.4, description="HOG SVM margin a window needs to count as a person (below 0 wins back recall the coarser pyramid loses)"
    )
    # Fitted on PETS09-S2L1's train persons by `python -m facing.bench.box_calibration`: HOG's boxes
    # shrunk to tight person boxes lift its F1 at IoU 0.5 from 0.08 to 0.87 on that sequence (every 4th frame).
    hog_box_calibration: tuple[float, float, float, float] = Field(
        (-0.0004, -0.0114, 0.5445, 0.7573), description="HOG box → person box: centre shift dx, dy and scale w, h (fractions of the box)"
    )
    # Fitted the same way (`python -m facing.bench.box_calibration --detector haar`): F1 0.26 → 0.58.
    haar_box_calibration: tuple[float, float, float, float] = Field(
        (0.0375, 0.0211, 0.6021, 0.8579), description="Haar box → person box: centre shift dx, dy and scale w, h"
    )
    movenet_model_path: Path = Field(BUNDLED_MOVENET, description="MoveNet MultiPose ONNX model (people and keypoints); detector 'movenet'")
    movenet_size: int = Field(256, ge=64, le=1024, multiple_of=32, description="MoveNet: the frame's long side at the network's input")
    movenet_score_threshold: float = Field(0.2, ge=0.0, le=1.0, description="MoveNet: lowest person score kept")
    movenet_refine_people: int = Field(
        0,
        ge=0,
        le=6,
        description="MoveNet: how many of the tallest people get their keypoints again from a crop of their own (one pass each)",
    )
    centernet_model_path: Path = Field(
        BUNDLED_CENTERNET, description="MobileNetV3-CenterNet ONNX model (COCO people); detector 'centernet'"
    )
    # Both fitted on PETS09-S2L1's train persons by `python -m facing.bench.centernet_fit`.
    centernet_score_threshold: float = Field(FITTED_SCORE_THRESHOLD, ge=0.0, le=1.0, description="CenterNet: lowest person score kept")
    centernet_min_height: float = Field(
        FITTED_MIN_HEIGHT, ge=0.0, description="CenterNet: shortest person reported, in pixels (its false positives are small objects)"
    )
    yolo_model_path: Path | None = Field(None, description="a YOLO model in the Ultralytics ONNX export format; enables detector 'yolo'")
    yolo_score_threshold: float = Field(0.25, ge=0.0, le=1.0, description="YOLO: lowest person score kept")

    @field_validator("yolo_model_path", "movenet_model_path", "centernet_model_path")
    @classmethod
    def _detector_file_exists(cls, path: Path | None) -> Path | None:
        if path is not None and not path.is_file():
            raise ValueError(f"model file {path} does not exist")
        return path

    @model_validator(mode="after")
    def _yolo_needs_a_model(self) -> DetectorSettings:
        if self.detector == "yolo" and self.yolo_model_path is None:
            raise ValueError("detector 'yolo' needs yolo_model_path (--yolo-model-path or FACING_YOLO_MODEL_PATH)")
        return self


class KeypointSettings(BaseModel):
    """How body keypoints weigh into the net's answer."""

    keypoint_kappa: float = Field(
        DEFAULT_KAPPA,
        ge=0.0,
        le=50.0,
        description="how strongly keypoint θ (detector 'movenet') is weighed into the net's probabilities; 0: not at all",
    )


class LandmarkSettings(BaseModel):
    """3D body landmarks (BlazePose GHUM) and their θ, fused into the orientation."""

    landmark_people: int = Field(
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
            " none: all of the landmark_people tallest. Streams share theirs by their own budget"
        ),
    )
    landmark_model_path: Path = Field(BUNDLED_BLAZEPOSE, description="BlazePose GHUM landmark ONNX model (scripts/convert_blazepose)")
    landmark_refine: bool = Field(
        False, description="landmarks: a second pass on the region the first pass's landmarks give (MediaPipe's tracking), twice the cost"
    )

    @field_validator("landmark_model_path")
    @classmethod
    def _landmark_file_exists(cls, path: Path) -> Path:
        if not path.is_file():
            raise ValueError(f"model file {path} does not exist")
        return path


class PlannerSettings(BaseModel):
    """Where people stand and where the robot should go: the camera, the robot, the maps."""

    camera: CameraModel | None = Field(
        None,
        description="default camera model (JSON: fx, fy, cx, cy, height_m, pitch_rad) for floor positions; requests may give their own",
    )
    robot_radius_m: float = Field(0.3, gt=0, le=2, description="planner: the robot's radius; free space is inflated by it")
    maps_dir: Path | None = Field(None, description="planner: map_server YAML files loaded at start, each by its file stem as map id")
    max_maps: int = Field(32, gt=0, description="planner: most maps stored at once")
    max_map_cells: int = Field(4096 * 4096, gt=0, description="planner: largest map, width × height cells")

    @field_validator("maps_dir")
    @classmethod
    def _maps_dir_exists(cls, path: Path | None) -> Path | None:
        if path is not None and not path.is_dir():
            raise ValueError(f"maps directory {path} does not exist")
        return path


class StreamSettings(BaseModel):
    """The WebSocket streams."""

    max_streams: int = Field(4, gt=0, description="most WebSocket streams served at once; more are refused")
    max_stream_fps: float = Field(
        30.0, gt=0, description="frames per second a stream may send on average; frames above it are refused and counted"
    )
    max_stream_burst: int = Field(
        10, ge=1, description="frames a stream may send at once, above max_stream_fps, before the rate limit refuses them"
    )
    stream_budget_ms: float = Field(
        150.0, gt=0, description="default latency budget of a stream: frames older than this when their turn comes are dropped"
    )


# The paper's route (README, "Presets"): HOG finds the people and the 32 × 32 net alone says which
# way they face; near chance at eye level (19.7 % top-1 on the eye-level dev set), kept to
# reproduce the paper and its PETS numbers. `robot` names the defaults, for settings that say it.
PAPER_PRESET: dict[str, Any] = {"detector": "hog", "landmark_people": 0}
ROBOT_PRESET: dict[str, Any] = {"detector": "centernet", "landmark_people": 32}
PRESETS: dict[str, dict[str, Any]] = {"paper": PAPER_PRESET, "robot": ROBOT_PRESET}


# Fields are listed base by base from the last: the server's first, as --help shows them.
class Settings(
    StreamSettings, PlannerSettings, LandmarkSettings, KeypointSettings, DetectorSettings, LimitSettings, ServerSettings, BaseSettings
):
    """Facing: which way each person in a frame faces.

    One object, grouped by concern: each group is a base class, so code that needs one concern
    can ask for that group alone, while flags and ``FACING_*`` variables keep their flat names."""

    model_config = SettingsConfigDict(env_prefix="FACING_", cli_kebab_case=True, cli_prog_name="python -m facing.service", extra="ignore")

    preset: Literal["paper", "robot"] | None = Field(
        None,
        description=(
            "paper: the paper's route (HOG and the net alone); robot: the defaults by name (CenterNet, 3D landmarks for"
            " as many of the tallest as the budget allows); settings given explicitly still win"
        ),
    )

    @model_validator(mode="before")
    @classmethod
    def _apply_preset(cls, data: Any) -> Any:
        if not isinstance(data, dict) or data.get("preset") is None:
            return data
        preset = PRESETS.get(str(data["preset"]))
        if preset is None:
            return data  # the field's own check names the choices
        return {**preset, **data}


def load_settings(argv: list[str] | None = None) -> Settings:
    """Settings from ``argv`` flags (``--model-path``, …) over ``FACING_*`` variables."""
    return Settings(_cli_parse_args=argv if argv is not None else True)
