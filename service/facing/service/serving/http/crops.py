"""``POST /v1/crops``: pre-cut person crops in, one orientation each out."""

from __future__ import annotations

import time
from typing import Annotated

import anyio
import numpy as np
from fastapi import APIRouter, Depends, File, Request
from numpy.typing import NDArray

from facing.core import errors
from facing.service.config.settings import LimitSettings
from facing.service.perception.imaging import decode_image, image_size
from facing.service.serving.http.decoding import abandon_if_gone, decoder_of
from facing.service.serving.http.deps import Accepts, KnownParametersOnly, MetricsDep, RuntimeDep
from facing.service.serving.schemas import CropsOut, error_responses, orientation_out

router = APIRouter(tags=["orientation"], dependencies=[KnownParametersOnly])

crops_media = Accepts(
    {"multipart/form-data"}, send="multipart/form-data with one 'images' field per crop", curl="give each crop as -F images=@crop.jpg"
)


def crop_refusal(index: int, count: int, exc: errors.FacingError) -> errors.FacingError:
    """A refusal that says which of the request's crops it is."""
    return type(exc)(f"images[{index}] (crop {index + 1} of {count}): {exc}")


def decoded_crops(images: list[bytes], limits: LimitSettings) -> list[NDArray[np.uint8]]:
    """Every crop decoded, after their sizes, read from their headers, were checked together: all of
    a request's crops may cost what one frame may (``limits.max_pixels`` × 3 bytes decoded), since
    they are decoded and held at once (48 crops of a 1-bit 4096 × 4096 PNG, 100 KB sent, took 2.2 GB)."""
    total = 0
    for index, data in enumerate(images):
        try:
            width, height = image_size(data, limits.max_pixels, limits.max_side, limits.max_jpeg_scans)
        except errors.FacingError as exc:
            raise crop_refusal(index, len(images), exc) from exc
        total += width * height
        if total > limits.max_pixels:
            raise errors.ImageTooLarge(
                f"the crops up to images[{index}] are {total} pixels ({total * 3} bytes decoded) together; "
                f"one request's crops may be at most {limits.max_pixels} pixels, what one frame may be (limits.max_pixels)"
            )
    decoded = []
    for index, data in enumerate(images):
        try:
            decoded.append(decode_image(data, limits.max_pixels, limits.max_side, limits.max_jpeg_scans))
        except errors.FacingError as exc:
            raise crop_refusal(index, len(images), exc) from exc
    return decoded


@router.post("/v1/crops", response_model=CropsOut, responses=error_responses(400, 413, 415, 422))
async def post_crops(
    request: Request,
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

    async with runtime.frame_slots:  # held from decoding to the answer; decoding has its deadline (http/decoding.py)
        await abandon_if_gone(request)
        decoded = await decoder_of(request).run(lambda: decoded_crops(images, runtime.settings.limits))
        await abandon_if_gone(request)

        def run() -> CropsOut:
            orientations = runtime.networks.perceiver.perceive_crops(decoded, started)
            metrics.persons.inc(len(orientations))
            return CropsOut(
                crops=[orientation_out(o) for o in orientations], timings_ms={"total": round((time.perf_counter() - started) * 1000, 3)}
            )

        return await anyio.to_thread.run_sync(run)
