"""Every person detector the service offers, built once from the settings and registered by name."""

from __future__ import annotations

from facing.core.boxes import BoxCalibration
from facing.service.perception.centernet import CenterNetDetector
from facing.service.perception.detector import DETECTOR_NAMES, Detector, HaarDetector, HogDetector, WithinSide
from facing.service.perception.movenet import MoveNetDetector
from facing.service.perception.yolo import YoloDetector
from facing.service.serving.settings import Settings


def build_detectors(settings: Settings) -> dict[str, Detector]:
    """Every detector, by name; streams may switch between them."""
    hog = BoxCalibration(*settings.hog_box_calibration)
    haar = BoxCalibration(*settings.haar_box_calibration)
    detectors: dict[str, Detector] = {
        "hog": HogDetector(
            upscale=settings.hog_upscale,
            scale_step=settings.hog_scale_step,
            levels=settings.hog_levels,
            hit_threshold=settings.hog_hit_threshold,
            nms_iou=settings.nms_iou,
            calibration=hog,
            grayscale=settings.hog_grayscale,
        ),
        "haar": HaarDetector(nms_iou=settings.nms_iou, calibration=haar),
    }
    detectors["movenet"] = MoveNetDetector(
        settings.movenet_model_path,
        size=settings.movenet_size,
        score_threshold=settings.movenet_score_threshold,
        nms_iou=settings.nms_iou,
        threads=settings.onnx_threads,
        refine_people=settings.movenet_refine_people,
    )
    detectors["centernet"] = CenterNetDetector(
        settings.centernet_model_path,
        score_threshold=settings.centernet_score_threshold,
        min_height=settings.centernet_min_height,
        nms_iou=settings.nms_iou,
        threads=settings.onnx_threads,
    )
    if settings.yolo_model_path is not None:
        detectors["yolo"] = YoloDetector(
            settings.yolo_model_path, score_threshold=settings.yolo_score_threshold, nms_iou=settings.nms_iou, threads=settings.onnx_threads
        )
    assert set(detectors) <= set(DETECTOR_NAMES), "a detector is registered without a DetectorName"
    return {name: WithinSide(detector, settings.detection_max_side) for name, detector in detectors.items()}


def build_detector(settings: Settings) -> Detector:
    return build_detectors(settings)[settings.detector]
