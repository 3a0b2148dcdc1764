"""Typed REST clients, sync and async, for ``/v1/frames``, ``/v1/crops``, ``/v1/plan`` and maps.

Both build the same requests (``_Requests``) and read the same answers; only the transport differs.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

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

    def _call(self, method: str, path: str, **kwargs: Any) -> dict[str, Any]:
        try:
            return check(self._http.request(method, path, **kwargs))
        except httpx.TransportError as exc:
            raise FacingClientError(f"cannot reach the Facing server at {self.base_url}: {exc}") from exc

    def is_ready(self) -> bool:
        try:
            self._call("GET", "/readyz")
        except FacingClientError:
            return False
        return True

    def classify_frame(
        self,
        image: ImageInput,
        boxes: Sequence[Sequence[float]] | None = None,
        camera: dict[str, float] | None = None,
        robot: dict[str, float] | None = None,
        map_id: str | None = None,
        budget_ms: float | None = None,
    ) -> FrameResult:
        """Every person in a JPEG or PNG (bytes or a path); with ``boxes``, exactly those. With a
        ``camera`` model, floor positions; with the ``robot`` pose too, a goal per person. With
        ``budget_ms``, the landmark pass reads the tallest people while the analysis has taken less."""
        request = _Requests.frame(image, boxes, camera, robot, map_id, budget_ms)
        return FrameResult.from_json(self._call("POST", "/v1/frames", **request))

    def classify_crops(self, images: Sequence[ImageInput]) -> list[Orientation]:
        """One orientation per pre-cut person crop, in order."""
        return crops_result(self._call("POST", "/v1/crops", **_Requests.crops(images)))

    def plan(
        self,
        person: dict[str, float] | None,
        robot: dict[str, float],
        map_id: str | None = None,
        grid: dict[str, Any] | None = None,
        sightings: Sequence[dict[str, Any]] | None = None,
    ) -> PlanResult:
        """Where to stand to see the person's face (``person``: x, y and facing_yaw, class
        or continuous_deg; or, with ``person`` None, ``sightings`` such as ``Person.sighting`` makes)."""
        return PlanResult.from_json(self._call("POST", "/v1/plan", **_Requests.plan(person, robot, map_id, grid, sightings)))

    def put_map(self, map_id: str, grid: dict[str, Any]) -> dict[str, Any]:
        """Store a map (a dict shaped like nav_msgs/OccupancyGrid) under ``map_id``."""
        return self._call("PUT", f"/v1/maps/{map_id}", json=grid)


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

    async def _call(self, method: str, path: str, **kwargs: Any) -> dict[str, Any]:
        try:
            return check(await self._http.request(method, path, **kwargs))
        except httpx.TransportError as exc:
            raise FacingClientError(f"cannot reach the Facing server at {self.base_url}: {exc}") from exc

    async def is_ready(self) -> bool:
        try:
            await self._call("GET", "/readyz")
        except FacingClientError:
            return False
        return True

    async def classify_frame(
        self,
        image: ImageInput,
        boxes: Sequence[Sequence[float]] | None = None,
        camera: dict[str, float] | None = None,
        robot: dict[str, float] | None = None,
        map_id: str | None = None,
        budget_ms: float | None = None,
    ) -> FrameResult:
        request = _Requests.frame(image, boxes, camera, robot, map_id, budget_ms)
        return FrameResult.from_json(await self._call("POST", "/v1/frames", **request))

    async def classify_crops(self, images: Sequence[ImageInput]) -> list[Orientation]:
        return crops_result(await self._call("POST", "/v1/crops", **_Requests.crops(images)))

    async def plan(
        self,
        person: dict[str, float] | None,
        robot: dict[str, float],
        map_id: str | None = None,
        grid: dict[str, Any] | None = None,
        sightings: Sequence[dict[str, Any]] | None = None,
    ) -> PlanResult:
        return PlanResult.from_json(await self._call("POST", "/v1/plan", **_Requests.plan(person, robot, map_id, grid, sightings)))

    async def put_map(self, map_id: str, grid: dict[str, Any]) -> dict[str, Any]:
        return await self._call("PUT", f"/v1/maps/{map_id}", json=grid)
