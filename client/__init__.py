"""Python client for the Facing service (REST). Imports neither the service nor the model."""

from client.rest import FacingClient, FacingClientError, FrameResult, Orientation, Person

__all__ = ["FacingClient", "FacingClientError", "FrameResult", "Orientation", "Person"]
