"""POST /v1/plan, /v1/plan/image and the map store, against a real server on loopback."""

from __future__ import annotations

import io
import math
from pathlib import Path

import cv2
import httpx
import numpy as np
import pytest
from PIL import Image

from facing.service.planning.grid import OCCUPIED, OccupancyGrid, save_map_server

pytestmark = pytest.mark.slow

PERSON_AWAY = {"x": 2.0, "y": 0.0, "facing_yaw": 0.0}  # facing away from a robot at the origin
ROBOT = {"x": 0.0, "y": 0.0, "yaw": 0.0}


def walled_map() -> dict[str, object]:
    """8 × 8 m at 0.1 m, origin (−2, −4): a wall from x = 2.7 m on."""
    cells = np.zeros((80, 80), dtype=int)
    cells[:, 47:51] = OCCUPIED
    return {"resolution": 0.1, "origin": [-2.0, -4.0, 0.0], "width": 80, "height": 80, "data": cells.reshape(-1).tolist()}


def test_on_open_floor_the_goal_is_in_front_of_the_person(http: httpx.Client) -> None:
    response = http.post("/v1/plan", json={"person": PERSON_AWAY, "robot": ROBOT})
    assert response.status_code == 200, response.text
    body = response.json()
    goal = body["goal"]
    assert goal["frame_id"] == "map" and goal["observed_class"] == 0 and goal["x"] > 2.4
    assert goal["quaternion"]["z"] == pytest.approx(math.sin(goal["yaw"] / 2), abs=1e-5)
    assert len(body["candidates"]) == 64 and body["reason"] is None
    best = max(body["candidates"], key=lambda c: c["score"])
    assert best["score"] == pytest.approx(goal["score"])
    terms = best["terms"]
    assert terms["orientation"] * terms["distance"] * terms["radius"] * terms["occupancy"] * terms["line_of_sight"] == pytest.approx(
        best["score"], rel=1e-4
    )


def test_the_class_the_robot_saw_gives_the_facing(http: httpx.Client) -> None:
    # The robot saw the person's back (class 4): they face away from it, along +x.
    body = http.post("/v1/plan", json={"person": {"x": 2.0, "y": 0.0, "class": 4}, "robot": ROBOT}).json()
    assert body["facing_yaw"] == pytest.approx(0.0, abs=1e-6) and body["goal"]["x"] > 2.4


def test_an_inline_map_with_a_wall_in_front_keeps_the_goal_on_the_free_side(http: httpx.Client) -> None:
    body = http.post("/v1/plan", json={"person": PERSON_AWAY, "robot": ROBOT, "map": walled_map()}).json()
    assert body["goal"] is not None and body["goal"]["x"] < 2.4 and body["goal"]["observed_class"] != 0


def test_maps_are_stored_listed_used_and_deleted(http: httpx.Client) -> None:
    assert http.put("/v1/maps/wall-test", json=walled_map()).status_code == 201
    assert http.put("/v1/maps/wall-test", json=walled_map()).status_code == 200  # replaced
    described = http.get("/v1/maps/wall-test").json()
    assert described["width"] == 80 and described["cells"]["occupied"] == 320
    assert "wall-test" in [m["id"] for m in http.get("/v1/maps").json()]
    body = http.post("/v1/plan", json={"person": PERSON_AWAY, "robot": ROBOT, "map_id": "wall-test"}).json()
    assert body["goal"]["x"] < 2.4
    assert http.delete("/v1/maps/wall-test").status_code == 204
    missing = http.post("/v1/plan", json={"person": PERSON_AWAY, "robot": ROBOT, "map_id": "wall-test"})
    assert missing.status_code == 404 and missing.json()["error"]["code"] == "not_found"


def test_map_server_files_are_accepted(http: httpx.Client, tmp_path: Path) -> None:
    cells = np.zeros((60, 60), dtype=np.int8)
    cells[30, :] = OCCUPIED
    save_map_server(OccupancyGrid(0.1, (-3.0, -3.0, 0.0), cells), tmp_path / "home.yaml")
    files = {"yaml": ("home.yaml", (tmp_path / "home.yaml").read_bytes()), "image": ("home.pgm", (tmp_path / "home.pgm").read_bytes())}
    response = http.put("/v1/maps/from-files", files=files)
    assert response.status_code == 201, response.text
    assert response.json()["cells"]["occupied"] == 60
    http.delete("/v1/maps/from-files")


def test_no_reachable_candidate_is_an_answer_not_an_error(http: httpx.Client) -> None:
    cells = np.zeros((60, 60), dtype=int)
    cells[:, 20:22] = OCCUPIED  # the robot (left) and the person (right) are on two sides of a wall
    grid = {"resolution": 0.1, "origin": [-3.0, -3.0, 0.0], "width": 60, "height": 60, "data": cells.reshape(-1).tolist()}
    response = http.post("/v1/plan", json={"person": {"x": 1.5, "y": 0.0, "facing_yaw": 0.0}, "robot": {"x": -2.5, "y": 0.0}, "map": grid})
    assert response.status_code == 200
    assert response.json()["goal"] is None and response.json()["reason"] == "no_reachable_candidate"


def test_the_plan_is_drawn_as_png(http: httpx.Client) -> None:
    response = http.post("/v1/plan/image", json={"person": PERSON_AWAY, "robot": ROBOT, "map": walled_map()})
    assert response.status_code == 200 and response.headers["content-type"] == "image/png"
    image = np.asarray(Image.open(io.BytesIO(response.content)).convert("RGB"))
    assert image.shape[0] > 100 and (image[..., 0] > 200).any() and (image.sum(axis=2) == 0).any()  # red marks, black wall


def test_sightings_from_two_poses_are_fused_and_a_second_look_is_offered(http: httpx.Client) -> None:
    # The person at (2, 0) faces +x, away from the robot at the origin, which should see class 4.
    # Its first look leans the wrong way: 0.55 front (class 0) against 0.45 back.
    first = {"robot": ROBOT, "x": 2.0, "y": 0.0, "probabilities": [0.55, 0, 0, 0, 0.45, 0, 0, 0]}
    body = http.post("/v1/plan", json={"sightings": [first], "robot": ROBOT}).json()
    assert abs(body["person"]["facing_yaw"]) == pytest.approx(math.pi, abs=1e-3)  # taken for facing the robot
    look = body["second_look"]
    assert look["frame_id"] == "map" and math.hypot(look["x"] - 2.0, look["y"]) == pytest.approx(2.0, abs=1e-3)
    assert look["quaternion"]["z"] == pytest.approx(math.sin(look["yaw"] / 2), abs=1e-5)
    # From there the back shows as θ = ψ − β (orientation.md), ψ = 0, β the bearing person → camera.
    bearing_deg = math.degrees(math.atan2(look["y"], look["x"] - 2.0))
    back_class = round(((0.0 - bearing_deg) % 360) / 45.0) % 8
    assert back_class in (3, 5)  # a back quarter, 45° round
    second_pose = {"x": look["x"], "y": look["y"], "yaw": look["yaw"]}
    second = {"robot": second_pose, "x": 2.05, "y": 0.05, "probabilities": [0.9 if k == back_class else 0.1 / 7 for k in range(8)]}
    fused = http.post("/v1/plan", json={"sightings": [first, second], "robot": second_pose}).json()
    assert abs(fused["facing_yaw"]) < math.radians(22.5) and fused["person"]["facing_yaw"] == fused["facing_yaw"]
    assert fused["person"]["x"] == pytest.approx(2.025) and fused["goal"]["x"] > 2.4


@pytest.mark.parametrize(
    ("body", "status", "fragment"),
    [
        ({"person": {"x": 1, "y": 0}, "robot": ROBOT}, 400, "exactly one of"),
        ({"person": {"x": 1, "y": 0, "facing_yaw": 0, "class": 1}, "robot": ROBOT}, 400, "exactly one of"),
        ({"person": {"x": 1, "y": 0, "class": 9}, "robot": ROBOT}, 400, "class"),
        ({"person": PERSON_AWAY, "robot": ROBOT, "map_id": "a", "map": walled_map()}, 400, "not both"),
        ({"person": PERSON_AWAY, "robot": ROBOT, "map": {**walled_map(), "data": [0, 1]}}, 400, "width × height"),
        ({"person": PERSON_AWAY, "robot": ROBOT, "bearings": 4}, 400, "bearings"),
        ({"person": PERSON_AWAY}, 400, "robot"),
        ({"person": PERSON_AWAY, "robot": ROBOT, "map_id": "nowhere"}, 404, "nowhere"),
        ({"robot": ROBOT}, 400, "person or sightings"),
        (
            {"person": PERSON_AWAY, "sightings": [{"robot": ROBOT, "x": 2, "y": 0, "probabilities": [1] * 8}], "robot": ROBOT},
            400,
            "not both",
        ),
        ({"sightings": [{"robot": ROBOT, "x": 2, "y": 0, "probabilities": [1] * 7}], "robot": ROBOT}, 400, "probabilities"),
        ({"sightings": [{"robot": ROBOT, "x": 2, "y": 0, "probabilities": [0] * 8}], "robot": ROBOT}, 400, "positive, finite sum"),
        ({"sightings": [{"robot": ROBOT, "x": 2, "y": 0, "probabilities": [-1] + [1] * 7}], "robot": ROBOT}, 400, "≥ 0"),
        ({"sightings": [], "robot": ROBOT}, 400, "sightings"),
        ({"sightings": [{"robot": ROBOT, "x": 2, "y": 0, "probabilities": [1e308] * 8}], "robot": ROBOT}, 400, "finite sum"),
    ],
)
def test_bad_plans_get_clear_errors(http: httpx.Client, body: dict[str, object], status: int, fragment: str) -> None:
    response = http.post("/v1/plan", json=body)
    assert response.status_code == status, response.text
    assert fragment in response.json()["error"]["message"]


def test_sightings_of_any_scale_fuse_to_a_finite_plan(http: httpx.Client) -> None:
    huge = {"robot": ROBOT, "x": 2.0, "y": 0.0, "probabilities": [1e300, 0, 0, 0, 1e299, 0, 0, 0]}
    tiny = {"robot": {"x": 2.0, "y": -2.0, "yaw": 1.57}, "x": 2.0, "y": 0.0, "probabilities": [1e-300, 0, 1e-301, 0, 0, 0, 0, 0]}
    response = http.post("/v1/plan", json={"sightings": [huge] * 8, "robot": ROBOT})
    assert response.status_code == 200 and math.isfinite(response.json()["facing_yaw"])
    opposed = http.post("/v1/plan", json={"sightings": [huge, tiny], "robot": ROBOT})
    assert opposed.status_code == 200 and math.isfinite(opposed.json()["facing_yaw"])


def test_non_json_nan_and_bad_ids_are_refused(http: httpx.Client) -> None:
    assert http.post("/v1/plan", content=b"{not json", headers={"Content-Type": "application/json"}).status_code == 400
    nan = b'{"person": {"x": NaN, "y": 0, "facing_yaw": 0}, "robot": {"x": 0, "y": 0}}'
    assert http.post("/v1/plan", content=nan, headers={"Content-Type": "application/json"}).status_code == 400
    assert http.put("/v1/maps/bad%20id", json=walled_map()).status_code == 422  # a path parameter refused: invalid_parameter
    assert http.put("/v1/maps/x", content=b"abc", headers={"Content-Type": "text/plain"}).status_code == 415
    assert http.get("/healthz").status_code == 200


def test_maps_in_the_maps_dir_are_served_from_the_start(tmp_path: Path) -> None:
    from tests.integration.conftest import start_server, stop, wait_ready

    cells = np.zeros((40, 40), dtype=np.int8)
    save_map_server(OccupancyGrid(0.1, (0.0, 0.0, 0.0), cells), tmp_path / "kitchen.yaml")
    process, url = start_server(["--planner.maps-dir", str(tmp_path)])
    try:
        wait_ready(process, url)
        assert [m["id"] for m in httpx.get(f"{url}/v1/maps").json()] == ["kitchen"]
        body = httpx.post(
            f"{url}/v1/plan", json={"person": {"x": 2.0, "y": 2.0, "facing_yaw": 0.0}, "robot": {"x": 0.5, "y": 2.0}, "map_id": "kitchen"}
        )
        assert body.status_code == 200 and body.json()["goal"] is not None
    finally:
        stop(process)


def test_a_stored_map_is_served_as_map_server_draws_it(http: httpx.Client) -> None:
    walled = walled_map()
    cells = np.array(walled["data"]).reshape(80, 80)
    cells[:10, :10] = -1  # unknown near the origin: the picture's bottom-left corner
    assert http.put("/v1/maps/picture-test", json={**walled, "data": cells.reshape(-1).tolist()}).status_code in (200, 201)
    try:
        response = http.get("/v1/maps/picture-test/image")
        assert response.status_code == 200 and response.headers["content-type"] == "image/png"
        picture = cv2.imdecode(np.frombuffer(response.content, np.uint8), cv2.IMREAD_UNCHANGED)
        assert picture.shape == (80, 80)
        assert (picture[:, 47:51] == 0).all() and (picture[:70, :10] == 254).all()
        assert (picture[70:, :10] == 205).all()  # +y up: the grid's first rows are the picture's last
    finally:
        http.delete("/v1/maps/picture-test")
    missing = http.get("/v1/maps/picture-test/image")
    assert missing.status_code == 404 and "picture-test" in missing.json()["error"]["message"]


@pytest.mark.parametrize("path", ["/v1/plan", "/v1/plan/image"])
def test_a_person_too_far_for_an_open_floor_is_a_clear_error_and_the_server_keeps_serving(http: httpx.Client, path: str) -> None:
    far = {**PERSON_AWAY, "x": -6.8e16}  # schemathesis sent this: the open floor took 99 GiB
    response = http.post(path, json={"person": far, "robot": ROBOT})
    assert response.status_code == 400, response.text
    assert "apart" in response.json()["error"]["message"] and "map" in response.json()["error"]["message"]
    assert http.post(path, json={"person": PERSON_AWAY, "robot": ROBOT}).status_code == 200
