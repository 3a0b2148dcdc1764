from __future__ import annotations

from facing.client import FrameResult


def test_results_parse_the_servers_json() -> None:
    body = {
        "persons": [
            {
                "box": [1.0, 2.0, 3.0, 4.0],
                "score": None,
                "orientation": {
                    "class": 2,
                    "class_centre_deg": 90.0,
                    "continuous_deg": 88.5,
                    "probabilities": [0.0, 0.1, 0.8, 0.1, 0, 0, 0, 0],
                },
            }
        ],
        "image": {"width": 64, "height": 48},
        "timings_ms": {"total": 3.0},
    }
    result = FrameResult.from_json(body)
    assert result.width == 64 and result.height == 48
    person = result.persons[0]
    assert person.box == (1.0, 2.0, 3.0, 4.0) and person.score is None
    assert person.orientation.class_ == 2 and person.orientation.continuous_deg == 88.5


def test_stream_results_carry_tracks_goals_and_counters() -> None:
    from facing.client import StreamResult

    person = {
        "box": [10.0, 20.0, 30.0, 80.0],
        "score": 1.5,
        "orientation": {"class": 0, "class_centre_deg": 0.0, "continuous_deg": 3.0, "probabilities": [0.9] + [0.1 / 7] * 7},
        "position": {"frame_id": "base_link", "x": 3.0, "y": 0.5, "range_m": 3.04, "facing_yaw": 3.0},
        "goal": {
            "frame_id": "map",
            "x": 1.0,
            "y": 2.0,
            "yaw": 0.5,
            "quaternion": {"x": 0, "y": 0, "z": 0.247, "w": 0.969},
            "score": 12.0,
            "observed_class": 0,
            "ring_m": 1.0,
        },
        "track_id": 4,
        "smoothed": {"continuous_deg": 5.0, "class": 0},
        "fused": {"continuous_deg": 7.0, "class": 0},
        "walking": None,
        "still_s": 2.5,
    }
    body = {
        "type": "result",
        "frame_id": 12,
        "persons": [person],
        "image": {"width": 64, "height": 48},
        "timings_ms": {},
        "age_ms": 33.0,
        "dropped": 2,
        "detected": False,
    }
    result = StreamResult.from_json(body)
    assert (result.frame_id, result.age_ms, result.dropped, result.detected) == (12, 33.0, 2, False)
    p = result.persons[0]
    assert p.track_id == 4 and p.best_deg == 7.0 and p.walking_deg is None and p.still_s == 2.5
    assert p.goal is not None and p.goal.quaternion == (0, 0, 0.247, 0.969) and p.position is not None and p.position.range_m == 3.04


def test_an_orientation_says_its_landmarks_and_sources_and_an_older_answer_still_parses() -> None:
    from facing.client.results import Orientation

    landmarked = Orientation.from_json(
        {
            "class": 0,
            "class_centre_deg": 0.0,
            "continuous_deg": 4.5,
            "probabilities": [0.9] + [0.1 / 7] * 7,
            "keypoint_deg": None,
            "landmark_deg": 3.2,
            "landmark_confidence": 0.97,
            "sources": ["landmarks"],
        }
    )
    assert landmarked.landmark_deg == 3.2 and landmarked.landmark_confidence == 0.97 and landmarked.sources == ("landmarks",)
    older = Orientation.from_json({"class": 1, "class_centre_deg": 45.0, "continuous_deg": 40.0, "probabilities": [0.125] * 8})
    assert older.landmark_deg is None and older.keypoint_deg is None and older.sources == ("net",)


def test_the_clients_result_types_have_the_fields_of_the_servers_answers() -> None:
    """The client cannot import the server, so its result types are held to the server's schema:
    the same fields (the JSON's ``class`` is ``class_``), and optional wherever the server's are."""
    from dataclasses import MISSING, fields

    from facing.client.results import Orientation, Pose, Position, View
    from facing.core.orientation import NUM_CLASSES
    from facing.service.perception.pipeline import Orientation as ServedOrientation
    from facing.service.serving.plan_schemas import PoseOut
    from facing.service.serving.schemas import OrientationOut, PositionOut, ViewOut

    for client_type, served in ((Orientation, OrientationOut), (Position, PositionOut), (Pose, PoseOut), (View, ViewOut)):
        schema = served.model_json_schema(by_alias=True)
        client_fields = {"class" if f.name == "class_" else f.name: f for f in fields(client_type)}
        wire = set(schema["properties"]) - {"frame_id"} if client_type is Position else set(schema["properties"])
        assert set(client_fields) == wire, client_type.__name__
        optional = {name for name, f in client_fields.items() if f.default is not MISSING or f.default_factory is not MISSING}
        # What the server may leave out the client must not need (it may take more: older servers sent less).
        assert wire - set(schema.get("required", [])) - {"frame_id"} <= optional, client_type.__name__
    # The perception path's own orientation is the same shape the server answers with.
    # (its confidence is a property: the largest of its calibrated probabilities)
    assert {("class" if f.name == "class_" else f.name) for f in fields(ServedOrientation)} | {"confidence"} == set(
        OrientationOut.model_json_schema(by_alias=True)["properties"]
    )
    assert ServedOrientation(1, 45.0, 45.0, (0.1, 0.6, 0.3) + (0.0,) * (NUM_CLASSES - 3)).confidence == 0.6
    assert len(Orientation(0, 0.0, 0.0, (1.0,) + (0.0,) * (NUM_CLASSES - 1)).probabilities) == NUM_CLASSES
