"""``POST /v1/plan`` and ``/v1/plan/image``: where to stand to see a person's face."""

from __future__ import annotations

import time
from dataclasses import dataclass

import anyio
import numpy as np
from fastapi import APIRouter, Request, Response

from facing.core import errors
from facing.service.planning.grid import MapError, MapFieldError, OccupancyGrid, grid_from_message, open_floor
from facing.service.planning.maps import MapStore
from facing.service.planning.plan_image import draw_plan
from facing.service.planning.planner import Plan, Pose2D, facing_from_observation, plan
from facing.service.planning.second_look import Sighting, fuse_sightings, second_viewpoint
from facing.service.serving.http.bodies import json_body_schema, validated_json
from facing.service.serving.http.deps import KnownParametersOnly, RuntimeDep
from facing.service.serving.plan_schemas import PersonPoseIn, PlanIn, PlanOut
from facing.service.serving.schemas import error_responses

# A body without a Content-Type is read as JSON all the same.
router = APIRouter(tags=["planning"], strict_content_type=False, dependencies=[KnownParametersOnly])
PLAN_ERRORS = error_responses(400, 404, 413, 422)


def person_facing(person: PersonPoseIn, robot: Pose2D) -> float:
    """The facing yaw in the map frame: given, or from the θ the robot observed from its pose."""
    if person.facing_yaw is not None:
        return float(person.facing_yaw)
    theta = person.observed_deg
    assert theta is not None  # PersonPoseIn holds exactly one of the three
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
            # The fields as they are (dict() copies none): a dump would copy an inline map's cells once more.
            return grid_from_message(dict(request.map), store.max_cells)
        except MapFieldError as exc:
            raise errors.InvalidParameter(f"map: {exc}") from exc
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
    try:
        grid = given or open_floor([(person.x, person.y), (robot.x, robot.y)])
    except MapError as exc:
        raise errors.InvalidRequest(f"{exc}: send a map (map or map_id) to plan over longer distances") from exc
    radius = request.robot_radius_m or default_radius_m
    result = plan(person, robot, grid, radius, request.bearings)
    look = second_viewpoint(given, (person.x, person.y), robot, radius)
    return PlanRun(result, grid, person, robot, look, (time.perf_counter() - started) * 1000)


def run_plan_body(body: bytes, store: MapStore, default_radius_m: float) -> PlanRun:
    return run_plan(validated_json(PlanIn, body), store, default_radius_m)


@router.post("/v1/plan", response_model=PlanOut, responses=PLAN_ERRORS, openapi_extra=json_body_schema(PlanIn))
async def post_plan(request: Request, runtime: RuntimeDep) -> PlanOut:
    """Where to stand to see the person's face: the goal pose (map frame, REP-103) and every candidate's score."""
    # In a worker under a frame slot, as frames are: a plan on a 4096² map (its inline map read, its
    # regions inflated) takes most of a second, and outside the slots any number would run at once.
    # The body is validated there too (http/bodies.py): an inline map's JSON holds Python's lock.
    body, radius_m = await request.body(), runtime.settings.planner.robot_radius_m
    run = await anyio.to_thread.run_sync(run_plan_body, body, runtime.maps, radius_m, limiter=runtime.frame_slots)
    return PlanOut.from_plan(run.plan, run.person, run.second_look, run.elapsed_ms)


@router.post(
    "/v1/plan/image",
    response_class=Response,
    responses={200: {"content": {"image/png": {}}}, **PLAN_ERRORS},
    openapi_extra=json_body_schema(PlanIn),
)
async def post_plan_image(request: Request, runtime: RuntimeDep) -> Response:
    """The same plan drawn on its map, as PNG: candidates from grey (zero) to red (best), the goal a star."""
    body = await request.body()

    def draw() -> bytes:
        run = run_plan_body(body, runtime.maps, runtime.settings.planner.robot_radius_m)
        return draw_plan(run.grid, run.plan, run.person, run.robot)

    return Response(await anyio.to_thread.run_sync(draw, limiter=runtime.frame_slots), media_type="image/png")
