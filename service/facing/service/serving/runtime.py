"""What serving needs, built once from the settings: the models, the detectors, the maps, the limits,
the Foxglove view.

No HTTP here: the HTTP layer (``service/facing/service/serving/http/``) holds one ``Runtime`` and hands it to its routes.
"""

from __future__ import annotations

from contextlib import nullcontext
from dataclasses import dataclass

import anyio
import numpy as np

from facing.core.classifier import OrientationClassifier
from facing.core.onnx_sessions import CALLS_IN_FLIGHT, runs_on
from facing.service.perception.detectors.base import Detector
from facing.service.perception.detectors.registry import build_detectors
from facing.service.perception.landmarks import BodyLandmarker
from facing.service.perception.pipeline import KnownBoxes
from facing.service.serving.foxglove_view import FoxgloveView
from facing.service.serving.maps import MapStore
from facing.service.serving.perceiver import Perceiver
from facing.service.serving.settings import Settings


def detectors_for(settings: Settings, *names: str) -> dict[str, Detector]:
    """Every detector the settings can build, by name; or those ``names`` alone."""
    return build_detectors(settings.detectors, settings.server.onnx(), settings.limits.detection_max_side, names or None)


def detector_for(settings: Settings, name: str | None = None) -> Detector:
    """The detector ``name`` (default: the settings' default one), built alone."""
    chosen = name or settings.detectors.default
    return detectors_for(settings, chosen)[chosen]


@dataclass
class Runtime:
    settings: Settings
    classifier: OrientationClassifier
    detector: Detector  # the default one
    detectors: dict[str, Detector]
    perceiver: Perceiver  # with the default detector
    maps: MapStore
    # Frames decoded and analysed at once, REST and streams together: each holds a decoded image and
    # the detector's scratch, so this is what bounds the server's memory (README, "Limits").
    frame_slots: anyio.CapacityLimiter
    foxglove: FoxgloveView | None = None  # the live Foxglove view and its recording, where the settings ask for them
    ready: bool = False
    active_streams: int = 0

    def networks(self) -> dict[str, str]:
        """Where each network runs: its ONNX Runtime execution provider (the detectors that are no
        networks: opencv), by name; logged at start, in /v1/model and in /metrics."""
        where = {"orientation": runs_on(self.classifier.session)}
        where |= {f"detector.{name}": detector.runs_on for name, detector in sorted(self.detectors.items())}
        if self.perceiver.landmarks is not None:
            where["landmarks"] = runs_on(self.perceiver.landmarks.landmarker.session)
        return where

    def close(self) -> None:
        """What must be finished on the way out: the Foxglove server and its recording."""
        if self.foxglove is not None:
            self.foxglove.close()
            self.foxglove = None


def build_runtime(
    settings: Settings,
    classifier: OrientationClassifier | None = None,
    detectors: dict[str, Detector] | None = None,
    maps: MapStore | None = None,
    foxglove: FoxgloveView | None = None,
) -> Runtime:
    """The runtime, opening the ONNX sessions, loading the maps and starting the Foxglove view that are not given."""
    model = classifier or OrientationClassifier.load(settings.server.model_path, settings.server.onnx())
    detectors = detectors or detectors_for(settings)
    detector = detectors[settings.detectors.default]
    landmarker = BodyLandmarker.load(settings.landmarks.model_path, settings.server.onnx()) if settings.landmarks.people > 0 else None
    return Runtime(
        settings=settings,
        classifier=model,
        detector=detector,
        detectors=detectors,
        perceiver=Perceiver.configured(settings, model, detector, landmarker),
        maps=maps or MapStore.configured(settings.planner),
        frame_slots=anyio.CapacityLimiter(settings.limits.max_concurrent_frames),
        # Last: a port or a file is taken only once everything before it has loaded.
        foxglove=foxglove or FoxgloveView.configured(settings.foxglove),
    )


def warm_up(runtime: Runtime) -> None:
    """One real pass through detector and net, so the first client does not pay for it."""
    blank = np.full((256, 128, 3), 127, dtype=np.uint8)
    for beside_another in (False, True):  # each network's sessions for a call alone and beside another
        with CALLS_IN_FLIGHT.held() if beside_another else nullcontext():
            runtime.perceiver.perceive(blank)
            runtime.perceiver.perceive(blank, known=KnownBoxes(np.array([[32.0, 32.0, 64.0, 160.0]])))
