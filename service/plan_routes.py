"""HTTP routes of the planner and the map store: ``POST /v1/plan``, ``/v1/plan/image``, ``/v1/maps``."""

from __future__ import annotations

import json
import re
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from fastapi import APIRouter, Request
from fastapi.responses import Response
from pydantic import BaseModel, ValidationError
from starlette.concurrency import run_in_threadpool
from starlette.datastructures import UploadFile

from service import errors
from service.bodies import read_body, read_form
from service.grid import MapError, OccupancyGrid, grid_from_map_server, grid_from_message, load_map_server, open_floor
from service.plan_image import draw_plan
from service.plan_schemas import GoalOut, MapIn, MapOut, PlanIn, PlanOut, PoseOut, RobotPoseIn
from service.planner import Plan, Pose2D, facing_from_observation, person_in_map, plan
from service.schemas import FrameOut, error_responses
from service.second_look import Sighting, fuse_sightings, second_viewpoint

MAP_ID_PATTERN = r"^[A-Za-z0-9_.-]{1,64}$"


@dataclass
class MapStore:
    """Maps by id, in memory; at most ``limit`` of them."""

    limit: int
    max_cells: int
    maps: dict[str, OccupancyGrid] = field(default_factory=dict)
    lock: threading.Lock = field(default_factory=threading.Lock)

    def put(self, map_id: str, grid: OccupancyGrid) -> bool:
        """Store a map; True when it replaced one of the same id."""
        with self.lock:
            replaced = map_id in self.maps
            if not replaced and len(self.maps) >= self.limit:
                raise errors.InvalidRequest(f"{self.limit} maps are stored already; delete one first")
            self.maps[map_id] = grid
            return replaced

    def get(self, map_id: str) -> OccupancyGrid:
        grid = self.maps.get(map_id)
        if grid is None:
            raise errors.NotFound(f"no map {map_id!r}: store it with PUT /v1/maps/{map_id}")
        return grid

    def load_directory(self, directory: Path) -> list[str]:
        """Every map_server YAML in ``directory``, by file stem."""
        loaded = []
        for path in sorted(directory.glob("*.yaml")):
            self.put(path.stem, load_map_server(path, self.max_cells))
            loaded.append(path.stem)
        return loaded


def person_facing(person: Any, robot: Pose2D) -> float:
    """The facing yaw in the map frame: given, or from the θ the robot observed from its pose."""
    if person.facing_yaw is not None:
        return float(person.facing_yaw)
    theta = 45.0 * person.orientation_class if person.orientation_class is not None else float(person.angle_deg)
    return facing_from_observation((person.x, person.y), (robot.x, robot.y), theta)


def planned_person(request: PlanIn, robot: Pose2D) -> Pose2D:
    """The person to plan for: as given, or fused from the sightings."""
    if request.sightings:
        sightings = [Sighting((s.robot.x, s.robot.y), (s.x, s.y), np.array(s.probabilities)) for s in request.sightings]
        (x, y), facing, _ = fuse_sightings(sightings)
        return Pose2D(x, y, facing)
    assert request.person is not None  # PlanIn gives one or the other
    return Pose2D(request.person.x, request.person.y, person_facing(request.person, robot))


def resolve_map(request: PlanIn, store: MapStore) -> OccupancyGrid | None:
    """The request's map; None for open floor."""
    if request.map_id is not None:
        return store.get(request.map_id)
    if request.map is not None:
        try:
            return grid_from_message(request.map.model_dump(), store.max_cells)
        except MapError as exc:
            raise errors.InvalidRequest(f"map: {exc}") from exc
    return None


@dataclass(frozen=True)
class PlanRun:
    plan: Plan
    grid: OccupancyGrid
    person: Pose2D
    robot: Pose2D
    second_look: Pose2D | None
    elapsed_ms: float


def run_plan(request: PlanIn, store: MapStore, default_radius_m: float) -> PlanRun:
    started = time.perf_counter()
    robot = Pose2D(request.robot.x, request.robot.y, request.robot.yaw)
    person = planned_person(request, robot)
    given = resolve_map(request, store)
    grid = given or open_floor([(person.x, person.y), (robot.x, robot.y)])
    radius = request.robot_radius_m or default_radius_m
    result = plan(person, robot, grid, radius, request.bearings)
    look = second_viewpoint(given, (person.x, person.y), robot, radius)
    return PlanRun(result, grid, person, robot, look, (time.perf_counter() - started) * 1000)


async def read_json(request: Request, limit: int) -> Any:
    body = await read_body(request, limit)
    if not body:
        raise errors.EmptyBody("the body is empty: send JSON")
    try:
        return json.loads(body)
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise errors.InvalidRequest(f"the body is not JSON: {exc}") from exc


async def parse_plan(request: Request, limit: int) -> PlanIn:
    try:
        return PlanIn.model_validate(await read_json(request, limit))
    except ValidationError as exc:
        raise errors.InvalidRequest(errors.validation_message(exc.errors())) from exc


def component(model: type[BaseModel]) -> dict[str, str]:
    """A reference to ``model`` in the OpenAPI components (``openapi_components`` puts it there)."""
    return {"$ref": f"#/components/schemas/{model.__name__}"}


def openapi_components() -> dict[str, Any]:
    """The request models that the routes read by hand (to keep the body size limit), with the
    models they refer to, as OpenAPI components."""
    schemas: dict[str, Any] = {}
    for model in (PlanIn, MapIn):
        schema = model.model_json_schema(ref_template="#/components/schemas/{model}")
        schemas.update(schema.pop("$defs", {}))
        schemas[model.__name__] = schema
    return schemas


def build_router() -> APIRouter:
    router = APIRouter(tags=["planning"])

    @router.post(
        "/v1/plan",
        response_model=PlanOut,
        responses=error_responses(400, 404, 413, 422),
        openapi_extra={"requestBody": {"required": True, "content": {"application/json": {"schema": component(PlanIn)}}}},
    )
    async def post_plan(request: Request) -> PlanOut:
        """Where to stand to see the person's face: the goal pose (map frame, REP-103) and every candidate's score."""
        runtime = request.app.state.runtime
        body = await parse_plan(request, runtime.settings.max_request_bytes)
        run = await run_in_threadpool(run_plan, body, runtime.maps, runtime.settings.robot_radius_m)
        return PlanOut.from_plan(run.plan, run.person, run.second_look, run.elapsed_ms)

    @router.post(
        "/v1/plan/image",
        response_class=Response,
        responses={200: {"content": {"image/png": {}}}, **error_responses(400, 404, 413, 422)},
        openapi_extra={"requestBody": {"required": True, "content": {"application/json": {"schema": component(PlanIn)}}}},
    )
    async def post_plan_image(request: Request) -> Response:
        """The same plan drawn on its map, as PNG: candidates from grey (zero) to red (best), the goal a star."""
        runtime = request.app.state.runtime
        body = await parse_plan(request, runtime.settings.max_request_bytes)

        def draw() -> bytes:
            run = run_plan(body, runtime.maps, runtime.settings.robot_radius_m)
            return draw_plan(run.grid, run.plan, run.person, run.robot)

        return Response(await run_in_threadpool(draw), media_type="image/png")

    @router.put(
        "/v1/maps/{map_id}",
        response_model=MapOut,
        status_code=201,
        responses={200: {"model": MapOut, "description": "replaced a map of the same id"}, **error_responses(400, 413, 415, 422)},
        openapi_extra={
            "requestBody": {
                "required": True,
                "content": {
                    "application/json": {"schema": component(MapIn)},
                    "multipart/form-data": {
                        "schema": {
                            "type": "object",
                            "required": ["yaml", "image"],
                            "properties": {"yaml": {"type": "string", "format": "binary"}, "image": {"type": "string", "format": "binary"}},
                        }
                    },
                },
            }
        },
    )
    async def put_map(request: Request, map_id: str) -> Response:
        """Store a map: JSON shaped like nav_msgs/OccupancyGrid, or map_server's files (multipart ``yaml`` and ``image``)."""
        runtime = request.app.state.runtime
        check_map_id(map_id)
        store: MapStore = runtime.maps
        content_type = request.headers.get("content-type", "").split(";")[0].strip().lower()
        try:
            if content_type == "multipart/form-data":
                grid = await map_from_form(request, store.max_cells, runtime.settings.max_request_bytes)
            elif content_type in ("application/json", ""):
                try:
                    message = MapIn.model_validate(await read_json(request, runtime.settings.max_request_bytes))
                except ValidationError as exc:
                    raise errors.InvalidRequest(errors.validation_message(exc.errors())) from exc
                grid = grid_from_message(message.model_dump(), store.max_cells)
            else:
                raise errors.UnsupportedMediaType(
                    "send application/json (nav_msgs/OccupancyGrid) or multipart/form-data with 'yaml' and 'image'"
                )
        except MapError as exc:
            raise errors.InvalidRequest(f"map: {exc}") from exc
        replaced = store.put(map_id, grid)
        body = MapOut.describe(map_id, grid).model_dump_json()
        return Response(body, status_code=200 if replaced else 201, media_type="application/json")

    @router.get("/v1/maps", response_model=list[MapOut])
    async def list_maps(request: Request) -> list[MapOut]:
        store: MapStore = request.app.state.runtime.maps
        return [MapOut.describe(map_id, grid) for map_id, grid in sorted(store.maps.items())]

    @router.get("/v1/maps/{map_id}", response_model=MapOut, responses=error_responses(404))
    async def get_map(request: Request, map_id: str) -> MapOut:
        return MapOut.describe(map_id, request.app.state.runtime.maps.get(map_id))

    @router.delete("/v1/maps/{map_id}", status_code=204, response_class=Response, responses=error_responses(404))
    async def delete_map(request: Request, map_id: str) -> Response:
        store: MapStore = request.app.state.runtime.maps
        store.get(map_id)
        with store.lock:
            store.maps.pop(map_id, None)
        return Response(status_code=204)

    return router


def check_map_id(map_id: str) -> None:
    if not re.fullmatch(MAP_ID_PATTERN, map_id):
        raise errors.InvalidRequest("a map id is 1–64 letters, digits, '.', '_' or '-'")


async def map_from_form(request: Request, max_cells: int, max_bytes: int) -> OccupancyGrid:
    form = await read_form(request, await read_body(request, max_bytes), max_parts=4)
    try:
        parts = {}
        for name in ("yaml", "image"):
            part = form.get(name)
            if part is None:
                raise errors.InvalidRequest(f"the multipart body has no '{name}' field")
            parts[name] = await part.read() if isinstance(part, UploadFile) else part.encode()
    finally:
        await form.close()
    try:
        yaml_text = parts["yaml"].decode()
    except UnicodeDecodeError as exc:
        raise errors.InvalidRequest("the 'yaml' field is not text") from exc
    return grid_from_map_server(yaml_text, parts["image"], max_cells)


def parse_robot(text: str) -> RobotPoseIn:
    try:
        return RobotPoseIn.model_validate_json(text)
    except ValidationError as exc:
        raise errors.InvalidRequest(
            f"robot must be a JSON object with x, y and yaw (map frame): {errors.validation_message(exc.errors(), 'robot')}"
        ) from exc


def add_goals(frame: FrameOut, robot: RobotPoseIn, map_id: str | None, store: MapStore, robot_radius_m: float) -> None:
    """Give every located person of ``frame`` a goal, the plan from the robot's pose on its map, and
    a second look."""
    pose = Pose2D(robot.x, robot.y, robot.yaw)
    stored = store.get(map_id) if map_id is not None else None
    for person in frame.persons:
        if person.position is None:
            continue
        target = person_in_map(pose, person.position.x, person.position.y, person.position.facing_yaw)
        result = plan(target, pose, stored or open_floor([(target.x, target.y), (pose.x, pose.y)]), robot_radius_m)
        person.goal = GoalOut.from_candidate(result.goal) if result.goal else None
        look = second_viewpoint(stored, (target.x, target.y), pose, robot_radius_m)
        person.second_look = PoseOut.from_pose(look) if look else None
