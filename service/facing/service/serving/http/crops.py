"""``POST /v1/crops``: pre-cut person crops in, one orientation each out."""

from __future__ import annotations

import time
from typing import Annotated

import anyio
import numpy as np
from fastapi import APIRouter, Depends, File
from numpy.typing import NDArray

from facing.core import errors
from facing.service.perception.imaging import decode_image
from facing.service.serving.http.deps import Accepts, KnownParametersOnly, MetricsDep, RuntimeDep
from facing.service.serving.schemas import CropsOut, error_responses, orientation_out

router = APIRouter(tags=["orientation"], dependencies=[KnownParametersOnly])

crops_media = Accepts(
    {"multipart/form-data"}, send="multipart/form-data with one 'images' field per crop", curl="give each crop as -F images=@crop.jpg"
)


def decoded_crop(index: int, data: bytes, count: int, max_pixels: int) -> NDArray[np.uint8]:
    """One crop decoded; a refusal says which of the request's crops it is."""
    try:
        return decode_image(data, max_pixels)
    except errors.FacingError as exc:
        raise type(exc)(f"images[{index}] (crop {index + 1} of {count}): {exc}") from exc


@router.post("/v1/crops", response_model=CropsOut, responses=error_responses(400, 413, 415, 422))
async def post_crops(
    runtime: RuntimeDep,
    metrics: MetricsDep,
    _: Annotated[str, Depends(crops_media)],
    images: Annotated[list[bytes], File(description="one JPEG or PNG per crop, in order")],
) -> CropsOut:
    """Many pre-cut person crops (multipart fields ``images``), one orientation each, in order."""
    started = time.perf_counter()
    limit = runtime.settings.limits.max_boxes
    if len(images) > limit:
        raise errors.InvalidRequest(f"{len(images)} crops given; at most {limit} per request")

    def run() -> CropsOut:
        decoded = [decoded_crop(i, data, len(images), runtime.settings.limits.max_pixels) for i, data in enumerate(images)]
        orientations = runtime.networks.perceiver.perceive_crops(decoded, started)
        metrics.persons.inc(len(orientations))
        return CropsOut(
            crops=[orientation_out(o) for o in orientations], timings_ms={"total": round((time.perf_counter() - started) * 1000, 3)}
        )

    return await anyio.to_thread.run_sync(run, limiter=runtime.frame_slots)
