from __future__ import annotations

from client import FrameResult


def test_results_parse_the_servers_json() -> None:
    body = {
        "persons": [
            {
                "box": [1.0, 2.0, 3.0, 4.0],
                "score": None,
                "orientation": {"class": 2, "angle_deg": 90.0, "continuous_deg": 88.5, "probabilities": [0.0, 0.1, 0.8, 0.1, 0, 0, 0, 0]},
            }
        ],
        "image": {"width": 64, "height": 48},
        "timings_ms": {"total": 3.0},
    }
    result = FrameResult.from_json(body)
    assert result.width == 64 and result.height == 48
    person = result.persons[0]
    assert person.box == (1.0, 2.0, 3.0, 4.0) and person.score is None
    assert person.orientation.class_index == 2 and person.orientation.continuous_deg == 88.5
