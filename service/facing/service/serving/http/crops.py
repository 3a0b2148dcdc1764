"""``POST /v1/crops``: pre-cut person crops in, one orientation each out."""

from __future__ import annotations

import time
from typing import Annotated

import anyio
import numpy as np
from fastapi import APIRouter, Depends, File

from facing.core import errors
from facing.core.crop import cut_whole
from facing.service.perception.imaging import decode_image
from facing.service.perception.pipeline import fused_orientation
from facing.service.serving.http.deps import Accepts, MetricsDep, RuntimeDep
from facing.service.serving.schemas import CropsOut, error_responses, orientation_out

router = APIRouter(tags=["orientation"])

crops_media = Accepts(
    {"multipart/form-data"}, send="multipart/form-data with one 'images' field per crop", curl="give each crop as -F images=@crop.jpg"
)


@router.post("/v1/crops", response_model=CropsOut, responses=error_responses(400, 413, 415, 422))
async def post_crops(
    runtime: RuntimeDep,
    metrics: MetricsDep,
    _: Annotated[str, Depends(crops_media)],
    images: Annotated[list[bytes], File(description="one JPEG or PNG per crop, in order")],
) -> CropsOut:
    """Many pre-cut person crops (multipart fields ``images``), one orientation each, in order."""
    started = time.perf_counter()
    limit = runtime.settings.max_boxes
    if len(images) > limit:
        raise errors.InvalidRequest(f"{len(images)} crops given; at most {limit} per request")
    classifier = runtime.classifier

    def run() -> CropsOut:
        decoded = [decode_image(data, runtime.settings.max_pixels) for data in images]
        probabilities = classifier.classify(np.stack([cut_whole(image, classifier.config) for image in decoded]))
        # Each crop is one person, the whole crop their box: the tallest get landmarks, as in a frame.
        whole = np.array([[0.0, 0.0, image.shape[1], image.shape[0]] for image in decoded])
        landmarks = runtime.perceiver.landmarks
        found = {}
        if landmarks is not None:
            found = landmarks.read(whole, started, lambda i: decoded[i])
        orientations = [fused_orientation(p, float(whole[i][3]), None, 0.0, found.get(i)) for i, p in enumerate(probabilities)]
        metrics.persons.inc(len(orientations))
        return CropsOut(
            crops=[orientation_out(o) for o in orientations], timings_ms={"total": round((time.perf_counter() - started) * 1000, 3)}
        )

    return await anyio.to_thread.run_sync(run, limiter=runtime.frame_slots)
