"""The networks a frame's path runs, loaded once: the orientation net, the detectors, the 3D
landmarks, and the default path built from them (``Perceiver``).

The server (``serving.runtime``), the ROS bag command and the benchmarks each load them here from
the settings groups they need, so that every one of them runs what the server serves. Loading
opens the ONNX sessions; a missing or broken model raises ``ModelLoadError`` before anything runs.
"""

from __future__ import annotations

from contextlib import nullcontext
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from facing.core.classifier import OrientationClassifier
from facing.core.onnx_sessions import CALLS_IN_FLIGHT, runs_on
from facing.service.config.settings import LandmarkSettings, LimitSettings, PlannerSettings, ServerSettings
from facing.service.frames.perceiver import Perceiver
from facing.service.perception.confidence import load_calibration
from facing.service.perception.detectors.base import Detector
from facing.service.perception.detectors.registry import DetectorSettings, build_detectors
from facing.service.perception.head import HeadCard, OrientationHead
from facing.service.perception.landmarks import BodyLandmarker
from facing.service.perception.pipeline import KnownBoxes


class DetectorGroups(Protocol):
    """The settings groups that building a detector reads (a ``Settings`` has them)."""

    @property
    def server(self) -> ServerSettings: ...
    @property
    def limits(self) -> LimitSettings: ...
    @property
    def detectors(self) -> DetectorSettings: ...


class NetworkGroups(DetectorGroups, Protocol):
    """The settings groups that loading every network and the default path reads."""

    @property
    def landmarks(self) -> LandmarkSettings: ...
    @property
    def planner(self) -> PlannerSettings: ...


def detectors_for(settings: DetectorGroups, *names: str) -> dict[str, Detector]:
    """Every detector the settings can build, by name; or those ``names`` alone."""
    return build_detectors(settings.detectors, settings.server.onnx(), settings.limits.detection_max_side, names or None)


def detector_for(settings: DetectorGroups, name: str | None = None) -> Detector:
    """The detector ``name`` (default: the settings' default one), built alone."""
    chosen = name or settings.detectors.default
    return detectors_for(settings, chosen)[chosen]


@dataclass(frozen=True)
class Networks:
    """Every network loaded, and the frame's path as the settings configure it with the default detector."""

    classifier: OrientationClassifier
    detectors: dict[str, Detector]  # every one the settings can build: a stream may switch between them
    default_detector: str
    perceiver: Perceiver

    @property
    def detector(self) -> Detector:
        return self.detectors[self.default_detector]

    @classmethod
    def load(
        cls, settings: NetworkGroups, classifier: OrientationClassifier | None = None, detectors: dict[str, Detector] | None = None
    ) -> Networks:
        """Open every network's sessions but those given (a caller that opened them already, to fail first)."""
        onnx = settings.server.onnx()
        model = classifier or OrientationClassifier.load(settings.server.model_path, onnx)
        built = detectors or detectors_for(settings)
        default = settings.detectors.default
        landmarker = BodyLandmarker.load(settings.landmarks.model_path, onnx) if settings.landmarks.people > 0 else None
        head = None
        if landmarker is not None and settings.landmarks.head and settings.landmarks.head_path is not None:
            head = OrientationHead.load(settings.landmarks.head_path, onnx)
        perceiver = Perceiver.configured(
            settings.landmarks,
            settings.planner.robot_radius_m,
            model,
            built[default],
            landmarker,
            head,
            load_calibration(settings.server.confidence_path),
            settings.planner.second_look_below,
        )
        return cls(model, built, default, perceiver)

    @property
    def head_card(self) -> HeadCard | None:
        """What the learned head pooled into the route is, where one is."""
        landmarks = self.perceiver.landmarks
        return None if landmarks is None or landmarks.head is None else landmarks.head.card

    def runs_on(self) -> dict[str, str]:
        """Where each network runs: its ONNX Runtime execution provider (the detectors that are no
        networks: opencv), by name; logged at start, in /v1/model and in /metrics."""
        where = {"orientation": runs_on(self.classifier.session)}
        where |= {f"detector.{name}": detector.runs_on for name, detector in sorted(self.detectors.items())}
        if self.perceiver.landmarks is not None:
            where["landmarks"] = runs_on(self.perceiver.landmarks.landmarker.session)
            if self.perceiver.landmarks.head is not None:
                where["head"] = runs_on(self.perceiver.landmarks.head.session)
        return where

    def warm_up(self) -> None:
        """One real pass through detector, net and landmarks, so the first frame does not pay for it."""
        blank = np.full((256, 128, 3), 127, dtype=np.uint8)
        for beside_another in (False, True):  # each network's sessions for a call alone and beside another
            with CALLS_IN_FLIGHT.held() if beside_another else nullcontext():
                self.perceiver.perceive(blank)
                self.perceiver.perceive(blank, known=KnownBoxes(np.array([[32.0, 32.0, 64.0, 160.0]])))
