from __future__ import annotations

from pathlib import Path

import pytest

from facing.bench.home import ROBOT_RADIUS_M, home_map, main, shortest_path, true_theta
from facing.service.planning.grid import reachable_from
from facing.service.planning.planner import Pose2D


def test_every_room_of_the_home_is_reachable_through_its_doors() -> None:
    grid = home_map()
    reach = reachable_from(grid, *grid.to_cell(3.0, 4.0), ROBOT_RADIUS_M)  # the living room
    for x, y in [(8.0, 2.5), (7.0, 5.0)]:  # the kitchen, the bedroom
        assert reach[grid.to_cell(x, y)]


def test_paths_keep_the_robot_clear_of_walls_and_furniture() -> None:
    grid = home_map()
    path = shortest_path(grid, grid.to_cell(2.0, 4.0), grid.to_cell(8.0, 2.5))
    assert path is not None and len(path) > 60
    regions = grid.free_regions(ROBOT_RADIUS_M)
    assert all(regions[cell] > 0 for cell in path[1:])


def test_theta_follows_orientation_md() -> None:
    facing_plus_x = Pose2D(0.0, 0.0, 0.0)
    assert true_theta((1.0, 0.0), facing_plus_x) == pytest.approx(0.0)  # in front
    assert true_theta((-1.0, 0.0), facing_plus_x) == pytest.approx(180.0)
    assert true_theta((0.0, -1.0), facing_plus_x) == pytest.approx(90.0)  # seen from their right: they face image-right


@pytest.mark.slow
def test_a_short_run_writes_its_report(tmp_path: Path) -> None:
    main(["--trials", "3", "--out", str(tmp_path)])
    report = (tmp_path / "home.md").read_text()
    assert "| trials | 3 |" in report and (tmp_path / "home.json").is_file()


@pytest.mark.slow
def test_the_person_box_stands_on_the_persons_floor_point() -> None:
    import math

    import numpy as np

    from facing.bench.home import CAMERA, Scene, sample_trial
    from facing.core.geometry import project_ground

    scene, grid, rng = Scene(), home_map(), np.random.default_rng(3)
    for _ in range(3):
        trial = sample_trial(grid, rng)
        body = scene.person(rng)
        box = scene.person_box(body, trial.person, trial.robot)
        assert box is not None
        x, y, w, h = box
        assert 80 < h < 480 and w < h
        # The renderer and the service's camera geometry agree on where the feet are.
        cos_r, sin_r = math.cos(-trial.robot.yaw), math.sin(-trial.robot.yaw)
        dx, dy = trial.person.x - trial.robot.x, trial.person.y - trial.robot.y
        foot_u, foot_v = project_ground(CAMERA, cos_r * dx - sin_r * dy, sin_r * dx + cos_r * dy)
        assert x <= foot_u <= x + w
        assert abs(foot_v - (y + h)) < 0.1 * h


@pytest.mark.slow
def test_the_visible_share_of_the_body_drops_behind_the_dining_table() -> None:
    import math

    import numpy as np

    from facing.bench.home import Scene

    scene = Scene()
    body = scene.person(np.random.default_rng(0))
    person = Pose2D(4.0, 4.2, -math.pi / 2)
    behind_table = Pose2D(4.0, 0.8, math.pi / 2)  # the table (y 2.4–3.4, 0.75 m high) hides the legs
    clear = Pose2D(4.0, 6.5, -math.pi / 2)
    assert scene.visible_fraction(body, person, clear) > 0.98
    assert 0.2 < scene.visible_fraction(body, person, behind_table) < 0.85


@pytest.mark.slow
def test_the_robots_compared_see_the_same_trials() -> None:
    from facing.bench.home import Scene, perceptions, run_trials
    from facing.service.config.settings import load_settings

    scene, grid = Scene(), home_map()
    runs = [run_trials(2, 5, scene, grid, p) for p in perceptions(load_settings([]), ["movenet", "movenet-boxes"])]
    keys = ("theta_before", "visible_fraction", "frontal_exists")
    assert [[o[k] for k in keys] for o in runs[0]] == [[o[k] for k in keys] for o in runs[1]]


def test_the_robot_weighs_its_refined_keypoints_at_their_own_kappa() -> None:
    from facing.bench.home import ROBOT_ENV, perceptions
    from facing.service.config.settings import load_settings
    from facing.service.perception.keypoint_orientation import DEFAULT_KAPPA, REFINED_KAPPA

    robot, at_default = perceptions(load_settings([]), ["movenet", "movenet-kappa2"])
    assert robot.perceiver.keypoint_kappa == REFINED_KAPPA != DEFAULT_KAPPA == at_default.perceiver.keypoint_kappa
    movenets = [p.perceiver.detector.inner for p in (robot, at_default)]  # type: ignore[attr-defined]  # inside the service's frame-size bound
    assert [m.refine_people for m in movenets] == [2, 2]
    # The recipe the detectors' page says the simulated home runs is the one it runs.
    assert ROBOT_ENV in (Path(__file__).resolve().parents[2] / "docs" / "routes.md").read_text()


def test_the_report_reads_as_it_did_before_its_text_moved_to_render(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """``expected/home_small.md`` is what ``write_report`` wrote for ``expected/home_small.json`` before
    the page's text moved to ``render.home_markdown``."""
    import json

    import numpy as np

    from facing.bench import home

    expected = Path(__file__).with_name("expected")
    given = json.loads((expected / "home_small.json").read_text())
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "benchmarks.json").write_text(json.dumps({"eyelevel": given["recorded_eyelevel"]}))
    monkeypatch.setattr(home, "REPO", tmp_path)  # where the real people's numbers are read
    image = np.zeros((2, 2, 3), dtype=np.uint8)
    outcomes = [{**o, "images": (image, image if o["moved"] else None, b"png" if o["moved"] else None)} for o in given["outcomes"]]
    out = tmp_path / "out"
    home.write_report(
        given["summary"], given["comparison"], given["seeds"], given["seed"], outcomes, out, given["command"], given["seconds"]
    )
    assert (out / "home.md").read_text() == (expected / "home_small.md").read_text()
    assert sorted(p.name for p in (out / "home").iterdir()) == [
        f"trial{i:03d}-{k}" for i in (0, 4, 5, 6) for k in ("after.jpg", "before.jpg", "plan.png")
    ]
    assert json.loads((out / "home.json").read_text()) == {"summary": given["summary"], "trials": given["outcomes"]}
