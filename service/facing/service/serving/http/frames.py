"""``POST /v1/frames``: one image in, every person in it out."""

from __future__ import annotations

import time
from typing import Annotated

import anyio
from fastapi import APIRouter, Depends, File, Form, Query, Request
from pydantic import ValidationError

from facing.core import errors
from facing.core.boxes import parse_boxes
from facing.core.geometry import CameraModel
from facing.service.frames.perceiver import Surroundings
from facing.service.perception.imaging import IMAGE_TYPES, decode_image
from facing.service.perception.pipeline import KnownBoxes
from facing.service.serving.http.decoding import abandon_if_gone, decoder_of
from facing.service.serving.http.deps import Accepts, KnownParametersOnly, MetricsDep, RuntimeDep
from facing.service.serving.plan_schemas import RobotPoseIn
from facing.service.serving.schemas import FrameOut, error_responses

router = APIRouter(tags=["orientation"], dependencies=[KnownParametersOnly])

MULTIPART = "multipart/form-data"
frame_media = Accepts(
    {*IMAGE_TYPES, MULTIPART, "application/octet-stream"},
    send="image/jpeg, image/png or multipart/form-data with an 'image' field",
    curl="add -H 'Content-Type: image/jpeg'",
)
BINARY = {"schema": {"type": "string", "format": "binary"}}
# FastAPI documents the multipart form from the parameters; that the image may instead be the
# whole body, as image/jpeg or image/png, no parameter can say, so it is written here.
RAW_IMAGE_BODY = {"requestBody": {"required": True, "content": {"image/jpeg": BINARY, "image/png": BINARY}}}


def parse_camera(text: str) -> CameraModel:
    try:
        return CameraModel.model_validate_json(text)
    except ValidationError as exc:
        problems = errors.validation_message(exc.errors(), "camera")
        raise errors.InvalidParameter(f"camera must be a JSON object with fx, fy, cx, cy, height_m and pitch_rad: {problems}") from exc


def parse_robot(text: str) -> RobotPoseIn:
    try:
        return RobotPoseIn.model_validate_json(text)
    except ValidationError as exc:
        raise errors.InvalidParameter(
            f"robot must be a JSON object with x, y and yaw (map frame): {errors.validation_message(exc.errors(), 'robot')}"
        ) from exc


@router.post(
    "/v1/frames",
    response_model=FrameOut,
    responses=error_responses(400, 404, 413, 415, 422),  # 404: a map_id that is not stored
    openapi_extra=RAW_IMAGE_BODY,
    form_limits={"max_files": 16, "max_fields": 16},
)
async def post_frame(
    request: Request,
    runtime: RuntimeDep,
    metrics: MetricsDep,
    content_type: Annotated[str, Depends(frame_media)],
    boxes: Annotated[str | None, Query(description="JSON list of [x, y, w, h] pixel boxes; skips detection")] = None,
    camera: Annotated[
        str | None,
        Query(
            description="JSON camera model (fx, fy, cx, cy, height_m, pitch_rad; optionally roll_rad, yaw_rad, x_m, y_m, distortion): adds floor positions"
        ),
    ] = None,
    robot: Annotated[
        str | None, Query(description="JSON robot pose in the map frame (x, y, yaw): with a camera model, adds a goal per person")
    ] = None,
    map_id: Annotated[str | None, Query(description="the stored map the goals are planned on (default: open floor)")] = None,
    budget_ms: Annotated[
        float | None,
        Query(
            gt=0,
            le=60000,
            description="a latency budget for the landmark pass: the tallest people are read while the analysis has taken less (the tallest always)",
        ),
    ] = None,
    image: Annotated[bytes | None, File(description="the JPEG or PNG (required in a multipart body)")] = None,
    form_boxes: Annotated[str | None, Form(alias="boxes", description="JSON list of [x, y, w, h] pixel boxes")] = None,
) -> FrameOut:
    """One JPEG or PNG in (raw body or multipart field ``image``), every person out.

    With ``boxes`` (query parameter or multipart field) detection is skipped and exactly
    those boxes are classified, in that order.
    """
    started = time.perf_counter()
    settings = runtime.settings
    camera_model = parse_camera(camera) if camera is not None else settings.planner.camera
    robot_pose = parse_robot(robot) if robot is not None else None
    grid = None if map_id is None else runtime.maps.get(map_id)  # a missing map is a 404 before any work
    if content_type == MULTIPART:
        if image is None:
            raise errors.InvalidRequest("the multipart body has no 'image' field")
        if form_boxes is not None and boxes is not None:
            raise errors.InvalidRequest("boxes given twice, as a query parameter and as a form field; give them once")
        image_bytes, boxes_text = image, boxes if form_boxes is None else form_boxes
    else:
        image_bytes, boxes_text = await request.body(), boxes

    limits = settings.limits
    # The slot is held by this request from decoding to its answer; the decoding runs in the decoder's
    # own threads, with a deadline, so an image that decodes slowly frees the slot when it passes it.
    async with runtime.frame_slots:
        await abandon_if_gone(request)
        t_decode = time.perf_counter()
        pixels = await decoder_of(request).run(lambda: decode_image(image_bytes, limits.max_pixels, limits.max_side, limits.max_jpeg_scans))
        decode_ms = (time.perf_counter() - t_decode) * 1000
        await abandon_if_gone(request)

        def run() -> FrameOut:
            height, width = pixels.shape[:2]
            given = None if boxes_text is None else parse_boxes(boxes_text, width, height, limits.max_boxes)
            surroundings = Surroundings(camera_model, None if robot_pose is None else robot_pose.pose(), grid)
            perceiver = runtime.networks.perceiver.with_budget(budget_ms)
            perception = perceiver.perceive(pixels, surroundings, None if given is None else KnownBoxes(given))
            perception.timings_ms = {"decode": decode_ms, **perception.timings_ms, "total": (time.perf_counter() - started) * 1000}
            metrics.observe_frame(perception.timings_ms, len(perception.persons))
            return FrameOut.from_perception(perception)

        return await anyio.to_thread.run_sync(run)
