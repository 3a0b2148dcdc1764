"""Plans and map uploads take one of the frame slots, as frames do: with every slot held, they wait
for one (and never run beside the frames the slots bound). In process, the real app."""

from __future__ import annotations

import io
import json
from collections.abc import Iterator

import anyio
import numpy as np
import pytest
import yaml
from fastapi import FastAPI
from PIL import Image

from facing.service.config.settings import Settings
from facing.service.serving.http.app import create_app
from facing.service.serving.runtime import Runtime, build_runtime
from tests.service.serving.http.asgi import call
from tests.service.serving.http.test_refusals import form

PLAN = json.dumps({"person": {"x": 1.0, "y": 0.0, "facing_yaw": 3.14}, "robot": {"x": 0.0, "y": 0.0}}).encode()


@pytest.fixture(scope="module")
def app() -> Iterator[FastAPI]:
    settings = Settings.model_validate({"limits": {"max_concurrent_frames": 1}})
    made = create_app(settings)
    runtime = build_runtime(settings)
    runtime.ready = True
    made.state.runtime = runtime  # what the lifespan builds, without a server around it
    yield made
    runtime.close()


def map_upload() -> tuple[bytes, str]:
    image = io.BytesIO()
    Image.fromarray(np.full((20, 20), 254, dtype=np.uint8)).save(image, format="PNG")
    meta = yaml.safe_dump({"image": "m.png", "resolution": 0.1, "origin": [0, 0, 0]}).encode()
    return form("/v1/maps/slots", yaml=[("m.yaml", meta, "text/yaml")], image=[("m.png", image.getvalue(), "image/png")])


@pytest.mark.parametrize("route", ["plan", "plan image", "map upload"])
def test_it_waits_for_a_frame_slot(app: FastAPI, route: str) -> None:
    runtime: Runtime = app.state.runtime
    if route == "map upload":
        body, content_type = map_upload()
        method, path = "PUT", "/v1/maps/slots"
    else:
        body, content_type, method, path = PLAN, "application/json", "POST", "/v1/plan" + ("/image" if route == "plan image" else "")

    async def main() -> int:
        async with runtime.frame_slots:  # the one slot, held as a frame in flight holds it
            with anyio.move_on_after(0.5) as waited:
                await call(app, method, path, [body], [("Content-Type", content_type)])
            assert waited.cancelled_caught, "it ran without a slot"
        return (await call(app, method, path, [body], [("Content-Type", content_type)])).status

    assert anyio.run(main) in (200, 201)
