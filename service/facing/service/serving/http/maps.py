"""``/v1/maps``: the maps plans are made on, stored by id."""

from __future__ import annotations

import json
from typing import Annotated

from fastapi import APIRouter, Depends, File, Request, Response
from pydantic import ValidationError
from starlette.concurrency import run_in_threadpool

from facing.core import errors
from facing.service.planning.grid import MapError, OccupancyGrid, grid_from_map_server, grid_from_message, map_picture
from facing.service.planning.maps import check_map_id
from facing.service.planning.plan_image import encode_png
from facing.service.serving.http.deps import Accepts, KnownParametersOnly, RuntimeDep
from facing.service.serving.plan_schemas import MapIn, MapOut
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
JSON_MAP_BODY = {"requestBody": {"required": True, "content": {"application/json": {"schema": MapIn.model_json_schema()}}}}


async def map_from_json(request: Request, max_cells: int) -> OccupancyGrid:
    body = await request.body()
    if not body:
        raise errors.EmptyBody("the body is empty: send JSON")
    try:
        message = MapIn.model_validate(json.loads(body))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise errors.InvalidRequest(f"the body is not JSON: {exc}") from exc
    except ValidationError as exc:
        raise errors.InvalidRequest(errors.validation_message(exc.errors())) from exc
    return grid_from_message(message.model_dump(), max_cells)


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


@router.put(
    "/v1/maps/{map_id}",
    response_model=MapOut,
    status_code=201,
    responses={200: {"model": MapOut, "description": "replaced a map of the same id"}, **error_responses(400, 413, 415, 422)},
    openapi_extra=JSON_MAP_BODY,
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
) -> MapOut:
    """Store a map: JSON shaped like nav_msgs/OccupancyGrid, or map_server's files (multipart ``yaml`` and ``image``)."""
    check_map_id(map_id)
    store = runtime.maps
    try:
        if content_type == MULTIPART:
            grid = map_from_files(yaml, image, store.max_cells)
        else:
            grid = await map_from_json(request, store.max_cells)
    except MapError as exc:
        raise errors.InvalidRequest(f"map: {exc}") from exc
    if store.put(map_id, grid):
        response.status_code = 200
    return MapOut.describe(map_id, grid)


@router.get("/v1/maps", response_model=list[MapOut])
async def list_maps(runtime: RuntimeDep) -> list[MapOut]:
    return [MapOut.describe(map_id, grid) for map_id, grid in runtime.maps.sorted_items()]


@router.get("/v1/maps/{map_id}", response_model=MapOut, responses=error_responses(404))
async def get_map(map_id: str, runtime: RuntimeDep) -> MapOut:
    return MapOut.describe(map_id, runtime.maps.get(map_id))


@router.get("/v1/maps/{map_id}/image", response_class=Response, responses={200: {"content": {"image/png": {}}}, **error_responses(404)})
async def get_map_image(map_id: str, runtime: RuntimeDep) -> Response:
    """The stored map as PNG, as map_server draws it: free white, occupied black, unknown grey, +y up
    (its bottom-left corner is the map's origin). The live page draws it under its bird's-eye view."""
    grid = runtime.maps.get(map_id)
    png = await run_in_threadpool(encode_png, map_picture(grid))
    return Response(png, media_type="image/png")


@router.delete("/v1/maps/{map_id}", status_code=204, response_class=Response, responses=error_responses(404))
async def delete_map(map_id: str, runtime: RuntimeDep) -> Response:
    runtime.maps.delete(map_id)
    return Response(status_code=204)
