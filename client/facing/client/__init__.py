"""Python client for the Facing service: REST and WebSocket, sync and async. Imports neither the service nor the model."""

from facing.client.rest import AsyncFacingClient, FacingClient, FacingClientError
from facing.client.results import FrameResult, Goal, Orientation, Person, PlanResult, Pose, Position, StreamResult
from facing.client.stream import AsyncFacingStream, FacingStream, StreamClosed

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
    "StreamClosed",
    "StreamResult",
]
