"""``/v1/maps``: the maps plans are made on, stored by id."""

from __future__ import annotations

from collections.abc import Callable
from typing import Annotated

import anyio
from fastapi import APIRouter, Depends, File, Request, Response
from starlette.concurrency import run_in_threadpool

from facing.core import errors
from facing.service.planning.grid import MapError, MapFieldError, OccupancyGrid, grid_from_map_server, grid_from_message, map_picture
from facing.service.planning.maps import MapStore, check_map_id
from facing.service.planning.plan_image import encode_png
from facing.service.serving.http.bodies import json_body_schema, validated_json
from facing.service.serving.http.deps import Accepts, KnownParametersOnly, RuntimeDep
from facing.service.serving.http.errors import error_response
from facing.service.serving.plan_schemas import MapIn, MapOut
from facing.service.serving.runtime import Runtime
from facing.service.serving.schemas import error_responses

router = APIRouter(tags=["planning"], dependencies=[KnownParametersOnly])

MULTIPART = "multipart/form-data"
map_media = Accepts(
    {"application/json", "", MULTIPART},
    send="application/json (nav_msgs/OccupancyGrid) or multipart/form-data with 'yaml' and 'image'",
    curl="add -H 'Content-Type: application/json', or give the files as -F yaml=@map.yaml -F image=@map.pgm",
)


# FastAPI documents the multipart form (map_server's files) from the parameters; that the map may
# instead be a JSON body, no parameter can say beside them, so its schema is placed here.
def map_from_json(body: bytes, max_cells: int) -> OccupancyGrid:
    return grid_from_message(dict(validated_json(MapIn, body)), max_cells)  # dict(): the cells not copied again


def map_from_files(yaml: bytes | None, image: bytes | None, max_cells: int) -> OccupancyGrid:
    for name, part in (("yaml", yaml), ("image", image)):
        if part is None:
            raise errors.InvalidRequest(f"the multipart body has no '{name}' field")
    assert yaml is not None and image is not None
    try:
        yaml_text = yaml.decode()
    except UnicodeDecodeError as exc:
        raise errors.InvalidRequest("the 'yaml' field is not text") from exc
    return grid_from_map_server(yaml_text, image, max_cells)


def folder_map_refusal(map_id: str, runtime: Runtime) -> Response | None:
    """The 409 for a client replacing or deleting one of the operator's maps (``planner.maps_dir``);
    None where it may (not a folder map, or ``planner.replace_folder_maps``)."""
    if not runtime.maps.from_folder(map_id) or runtime.settings.planner.replace_folder_maps:
        return None
    return error_response(
        409, "read_only_map", f"map {map_id!r} is loaded from the server's maps folder and is read-only (planner.replace_folder_maps)"
    )


async def parse_map(runtime: Runtime, parse: Callable[[MapStore], OccupancyGrid]) -> OccupancyGrid:
    """A map parsed in a worker thread under one of the frame slots: a 4096² map's image decodes for
    most of a second, which on the event loop held up every other request, and outside the slots
    any number of them would run at once. A field refused is a 422 naming it, the rest a 400."""
    try:
        return await anyio.to_thread.run_sync(parse, runtime.maps, limiter=runtime.frame_slots)
    except MapFieldError as exc:
        raise errors.InvalidParameter(f"map: {exc}") from exc
    except MapError as exc:
        raise errors.InvalidRequest(f"map: {exc}") from exc


@router.put(
    "/v1/maps/{map_id}",
    response_model=MapOut,
    status_code=201,
    responses={200: {"model": MapOut, "description": "replaced a map of the same id"}, **error_responses(400, 409, 413, 415, 422, 507)},
    openapi_extra=json_body_schema(MapIn),
    form_limits={"max_files": 4, "max_fields": 4},
)
async def put_map(
    request: Request,
    response: Response,
    map_id: str,
    runtime: RuntimeDep,
    content_type: Annotated[str, Depends(map_media)],
    yaml: Annotated[bytes | None, File(description="map_server's YAML (required in a multipart body)")] = None,
    image: Annotated[bytes | None, File(description="map_server's image: PGM or PNG (required in a multipart body)")] = None,
) -> MapOut | Response:
    """Store a map: JSON shaped like nav_msgs/OccupancyGrid, or map_server's files (multipart ``yaml`` and ``image``)."""
    check_map_id(map_id)
    refusal = folder_map_refusal(map_id, runtime)
    if refusal is not None:
        return refusal
    if content_type == MULTIPART:
        grid = await parse_map(runtime, lambda store: map_from_files(yaml, image, store.max_cells))
    else:
        body = await request.body()
        grid = await parse_map(runtime, lambda store: map_from_json(body, store.max_cells))
    described = await run_in_threadpool(MapOut.describe, map_id, grid)  # counts 16 M cells of a big map: off the loop too
    if runtime.maps.put(map_id, grid):
        response.status_code = 200
    return described


@router.get("/v1/maps", response_model=list[MapOut])
async def list_maps(runtime: RuntimeDep) -> list[MapOut]:
    # Counting the cells of 32 big maps takes a second: in a worker, not on the event loop.
    return await run_in_threadpool(lambda: [MapOut.describe(map_id, grid) for map_id, grid in runtime.maps.sorted_items()])


@router.get("/v1/maps/{map_id}", response_model=MapOut, responses=error_responses(404))
async def get_map(map_id: str, runtime: RuntimeDep) -> MapOut:
    return await run_in_threadpool(MapOut.describe, map_id, runtime.maps.get(map_id))


@router.get("/v1/maps/{map_id}/image", response_class=Response, responses={200: {"content": {"image/png": {}}}, **error_responses(404)})
async def get_map_image(map_id: str, runtime: RuntimeDep) -> Response:
    """The stored map as PNG, as map_server draws it: free white, occupied black, unknown grey, +y up
    (its bottom-left corner is the map's origin). The live page draws it under its bird's-eye view."""
    grid = runtime.maps.get(map_id)
    png = await run_in_threadpool(encode_png, map_picture(grid))
    return Response(png, media_type="image/png")


@router.delete("/v1/maps/{map_id}", status_code=204, response_class=Response, responses=error_responses(404, 409))
async def delete_map(map_id: str, runtime: RuntimeDep) -> Response:
    refusal = folder_map_refusal(map_id, runtime)
    if refusal is not None:
        return refusal
    runtime.maps.delete(map_id)
    return Response(status_code=204)
