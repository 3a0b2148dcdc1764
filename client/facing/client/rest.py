"""Typed REST clients, sync and async, for ``/v1/frames``, ``/v1/crops``, ``/v1/plan`` and maps.

One core: each API call is a ``Call`` (method, path, request, how its answer is read) made by
one function in ``_Calls``; the two clients only send it, each over its own transport, and take
their methods' signatures and docstrings from those functions.
"""

from __future__ import annotations

import inspect
import json
from collections.abc import Awaitable, Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Concatenate, Generic, ParamSpec, TypeVar

import httpx

from facing.client.results import FrameResult, Orientation, PlanResult

ImageInput = bytes | str | Path


class FacingClientError(Exception):
    """The server refused the request (``status`` and its error ``code``) or could not be reached."""

    def __init__(self, message: str, status: int | None = None, code: str | None = None) -> None:
        super().__init__(message)
        self.status = status
        self.code = code


def media_type(image: bytes) -> str:
    return "image/png" if image.startswith(b"\x89PNG") else "image/jpeg"


def read_image(image: ImageInput) -> bytes:
    if isinstance(image, bytes):
        return image
    path = Path(image)
    if not path.is_file():
        raise FacingClientError(f"no image file at {path}")
    return path.read_bytes()


def auth_headers(api_key: str | None) -> dict[str, str]:
    return {"Authorization": f"Bearer {api_key}"} if api_key else {}


def check(response: httpx.Response) -> dict[str, Any]:
    """The JSON of a successful answer; a refusal raises FacingClientError with the server's code."""
    if response.is_success:
        return dict(response.json())
    try:
        error = response.json()["error"]
    except (ValueError, KeyError, TypeError):
        raise FacingClientError(f"{response.status_code}: {response.text[:200]}", response.status_code) from None
    raise FacingClientError(f"{response.status_code} {error['code']}: {error['message']}", response.status_code, error["code"])


T = TypeVar("T")
P = ParamSpec("P")


@dataclass(frozen=True)
class Call(Generic[T]):
    """One request and how its JSON answer becomes a result."""

    method: str
    path: str
    read: Callable[[dict[str, Any]], T]
    request: dict[str, Any] = field(default_factory=dict)  # httpx.request's keyword arguments


def _as_dict(body: dict[str, Any]) -> dict[str, Any]:
    return body


def _is_ready(body: dict[str, Any]) -> bool:
    return True


class _Calls:
    """Every call of the API, for either transport."""

    @staticmethod
    def is_ready() -> Call[bool]:
        """Whether the server answers /readyz with success (False where it refuses or cannot be reached)."""
        return Call("GET", "/readyz", _is_ready)

    @staticmethod
    def classify_frame(
        image: ImageInput,
        boxes: Sequence[Sequence[float]] | None = None,
        camera: dict[str, float] | None = None,
        robot: dict[str, float] | None = None,
        map_id: str | None = None,
        budget_ms: float | None = None,
    ) -> Call[FrameResult]:
        """Every person in a JPEG or PNG (bytes or a path); with ``boxes``, exactly those. With a
        ``camera`` model, floor positions; with the ``robot`` pose too, a goal per person. With
        ``budget_ms``, the landmark pass reads the tallest people while the analysis has taken less."""
        return Call("POST", "/v1/frames", FrameResult.from_json, _Requests.frame(image, boxes, camera, robot, map_id, budget_ms))

    @staticmethod
    def classify_crops(images: Sequence[ImageInput]) -> Call[list[Orientation]]:
        """One orientation per pre-cut person crop, in order."""
        return Call("POST", "/v1/crops", crops_result, _Requests.crops(images))

    @staticmethod
    def plan(
        person: dict[str, float] | None,
        robot: dict[str, float],
        map_id: str | None = None,
        grid: dict[str, Any] | None = None,
        sightings: Sequence[dict[str, Any]] | None = None,
    ) -> Call[PlanResult]:
        """Where to stand to see the person's face (``person``: x, y and facing_yaw, class
        or continuous_deg; or, with ``person`` None, ``sightings`` such as ``Person.sighting`` makes)."""
        return Call("POST", "/v1/plan", PlanResult.from_json, _Requests.plan(person, robot, map_id, grid, sightings))

    @staticmethod
    def put_map(map_id: str, grid: dict[str, Any]) -> Call[dict[str, Any]]:
        """Store a map (a dict shaped like nav_msgs/OccupancyGrid) under ``map_id``."""
        return Call("PUT", f"/v1/maps/{map_id}", _as_dict, {"json": grid})


class _Requests:
    """The arguments of each call, for either transport."""

    @staticmethod
    def frame(
        image: ImageInput,
        boxes: Sequence[Sequence[float]] | None,
        camera: dict[str, float] | None,
        robot: dict[str, float] | None,
        map_id: str | None,
        budget_ms: float | None = None,
    ) -> dict[str, Any]:
        data = read_image(image)
        params: dict[str, str] = {}
        if boxes is not None:
            params["boxes"] = json.dumps([list(map(float, b)) for b in boxes])
        if camera is not None:
            params["camera"] = json.dumps(camera)
        if robot is not None:
            params["robot"] = json.dumps(robot)
        if map_id is not None:
            params["map_id"] = map_id
        if budget_ms is not None:
            params["budget_ms"] = repr(float(budget_ms))
        return {"content": data, "params": params, "headers": {"Content-Type": media_type(data)}}

    @staticmethod
    def crops(images: Sequence[ImageInput]) -> dict[str, Any]:
        return {"files": [("images", (f"crop{i}", read_image(image), "application/octet-stream")) for i, image in enumerate(images)]}

    @staticmethod
    def plan(
        person: dict[str, float] | None,
        robot: dict[str, float],
        map_id: str | None,
        grid: dict[str, Any] | None,
        sightings: Sequence[dict[str, Any]] | None,
    ) -> dict[str, Any]:
        body: dict[str, Any] = {"robot": robot}
        if person is not None:
            body["person"] = person
        if sightings is not None:
            body["sightings"] = list(sightings)
        if map_id is not None:
            body["map_id"] = map_id
        if grid is not None:
            body["map"] = grid
        return {"json": body}


def crops_result(body: dict[str, Any]) -> list[Orientation]:
    return [Orientation.from_json(c) for c in body["crops"]]


M = TypeVar("M", bound=Callable[..., Any])


def _named_as(method: M, make: Callable[..., Any]) -> M:
    """``method`` with the name, docstring and signature help of the call it sends."""
    method.__name__, method.__qualname__, method.__doc__ = make.__name__, make.__name__, make.__doc__
    call = inspect.signature(make)
    self = inspect.Parameter("self", inspect.Parameter.POSITIONAL_ONLY)
    method.__signature__ = call.replace(parameters=[self, *call.parameters.values()], return_annotation=inspect.Signature.empty)  # type: ignore[attr-defined]
    return method


def _sync(make: Callable[P, Call[T]]) -> Callable[Concatenate[FacingClient, P], T]:
    def method(self: FacingClient, /, *args: P.args, **kwargs: P.kwargs) -> T:
        return self.send(make(*args, **kwargs))

    return _named_as(method, make)


def _async(make: Callable[P, Call[T]]) -> Callable[Concatenate[AsyncFacingClient, P], Awaitable[T]]:
    async def method(self: AsyncFacingClient, /, *args: P.args, **kwargs: P.kwargs) -> T:
        return await self.send(make(*args, **kwargs))

    return _named_as(method, make)


def _unreachable(base_url: str, exc: httpx.TransportError) -> FacingClientError:
    return FacingClientError(f"cannot reach the Facing server at {base_url}: {exc}")


class FacingClient:
    """``with FacingClient("http://127.0.0.1:8000") as client: client.classify_frame(path)``."""

    def __init__(self, base_url: str = "http://127.0.0.1:8000", timeout_s: float = 30.0, api_key: str | None = None) -> None:
        self.base_url = base_url
        self._http = httpx.Client(base_url=base_url, timeout=timeout_s, headers=auth_headers(api_key))

    def __enter__(self) -> FacingClient:
        return self

    def __exit__(self, *_: object) -> None:
        self.close()

    def close(self) -> None:
        self._http.close()

    def send(self, call: Call[T]) -> T:
        """One call over this client's connection; a refusal or an unreachable server raises FacingClientError."""
        try:
            body = check(self._http.request(call.method, call.path, **call.request))
        except httpx.TransportError as exc:
            raise _unreachable(self.base_url, exc) from exc
        return call.read(body)

    def is_ready(self) -> bool:
        """Whether the server answers /readyz with success (False where it refuses or cannot be reached)."""
        try:
            return self.send(_Calls.is_ready())
        except FacingClientError:
            return False

    classify_frame = _sync(_Calls.classify_frame)
    classify_crops = _sync(_Calls.classify_crops)
    plan = _sync(_Calls.plan)
    put_map = _sync(_Calls.put_map)


class AsyncFacingClient:
    """``async with AsyncFacingClient(url) as client: await client.classify_frame(path)``."""

    def __init__(self, base_url: str = "http://127.0.0.1:8000", timeout_s: float = 30.0, api_key: str | None = None) -> None:
        self.base_url = base_url
        self._http = httpx.AsyncClient(base_url=base_url, timeout=timeout_s, headers=auth_headers(api_key))

    async def __aenter__(self) -> AsyncFacingClient:
        return self

    async def __aexit__(self, *_: object) -> None:
        await self.aclose()

    async def aclose(self) -> None:
        await self._http.aclose()

    async def send(self, call: Call[T]) -> T:
        """One call over this client's connection; a refusal or an unreachable server raises FacingClientError."""
        try:
            body = check(await self._http.request(call.method, call.path, **call.request))
        except httpx.TransportError as exc:
            raise _unreachable(self.base_url, exc) from exc
        return call.read(body)

    async def is_ready(self) -> bool:
        """Whether the server answers /readyz with success (False where it refuses or cannot be reached)."""
        try:
            return await self.send(_Calls.is_ready())
        except FacingClientError:
            return False

    classify_frame = _async(_Calls.classify_frame)
    classify_crops = _async(_Calls.classify_crops)
    plan = _async(_Calls.plan)
    put_map = _async(_Calls.put_map)
