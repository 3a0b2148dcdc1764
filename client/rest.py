"""A small typed REST client for ``POST /v1/frames`` and the health endpoints."""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import httpx


class FacingClientError(Exception):
    """The server refused the request (``status`` and its error ``code``) or could not be reached."""

    def __init__(self, message: str, status: int | None = None, code: str | None = None) -> None:
        super().__init__(message)
        self.status = status
        self.code = code


@dataclass(frozen=True)
class Orientation:
    class_index: int
    angle_deg: float
    continuous_deg: float
    probabilities: tuple[float, ...]


@dataclass(frozen=True)
class Person:
    box: tuple[float, float, float, float]
    score: float | None
    orientation: Orientation


@dataclass(frozen=True)
class FrameResult:
    persons: tuple[Person, ...]
    width: int
    height: int
    timings_ms: dict[str, float]

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> FrameResult:
        persons = tuple(
            Person(
                box=(float(p["box"][0]), float(p["box"][1]), float(p["box"][2]), float(p["box"][3])),
                score=p["score"],
                orientation=Orientation(
                    class_index=p["orientation"]["class"],
                    angle_deg=p["orientation"]["angle_deg"],
                    continuous_deg=p["orientation"]["continuous_deg"],
                    probabilities=tuple(p["orientation"]["probabilities"]),
                ),
            )
            for p in data["persons"]
        )
        return cls(persons, data["image"]["width"], data["image"]["height"], dict(data["timings_ms"]))


def _media_type(image: bytes) -> str:
    if image.startswith(b"\x89PNG"):
        return "image/png"
    return "image/jpeg"


class FacingClient:
    """``with FacingClient("http://127.0.0.1:8000") as client: client.classify_frame(path)``."""

    def __init__(self, base_url: str = "http://127.0.0.1:8000", timeout_s: float = 30.0) -> None:
        self._http = httpx.Client(base_url=base_url, timeout=timeout_s)

    def __enter__(self) -> FacingClient:
        return self

    def __exit__(self, *_: object) -> None:
        self.close()

    def close(self) -> None:
        self._http.close()

    def _request(self, method: str, path: str, **kwargs: Any) -> dict[str, Any]:
        try:
            response = self._http.request(method, path, **kwargs)
        except httpx.TransportError as exc:
            raise FacingClientError(f"cannot reach the Facing server at {self._http.base_url}: {exc}") from exc
        if response.is_success:
            return dict(response.json())
        try:
            error = response.json()["error"]
            raise FacingClientError(f"{response.status_code} {error['code']}: {error['message']}", response.status_code, error["code"])
        except (ValueError, KeyError, TypeError):
            raise FacingClientError(f"{response.status_code}: {response.text[:200]}", response.status_code) from None

    def is_ready(self) -> bool:
        try:
            self._request("GET", "/readyz")
        except FacingClientError:
            return False
        return True

    def classify_frame(self, image: bytes | str | Path, boxes: Sequence[Sequence[float]] | None = None) -> FrameResult:
        """Every person in a JPEG or PNG (bytes or a file path); with ``boxes``, exactly those."""
        data = image if isinstance(image, bytes) else Path(image).read_bytes()
        params = None if boxes is None else {"boxes": json.dumps([list(map(float, b)) for b in boxes])}
        body = self._request("POST", "/v1/frames", content=data, params=params, headers={"Content-Type": _media_type(data)})
        return FrameResult.from_json(body)
