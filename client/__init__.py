"""Python client for the Facing service: REST and WebSocket, sync and async. Imports neither the service nor the model."""

from client.rest import AsyncFacingClient, FacingClient, FacingClientError
from client.results import FrameResult, Goal, Orientation, Person, PlanResult, Pose, Position, StreamResult
from client.stream import AsyncFacingStream, FacingStream

__all__ = [
    "AsyncFacingClient",
    "AsyncFacingStream",
    "FacingClient",
    "FacingClientError",
    "FacingStream",
    "FrameResult",
    "Goal",
    "Orientation",
    "Person",
    "PlanResult",
    "Pose",
    "Position",
    "StreamResult",
]
