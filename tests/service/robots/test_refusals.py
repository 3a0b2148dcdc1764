"""Both robot commands refuse a start they cannot make with one line naming what is wrong, and exit 2."""

from __future__ import annotations

import signal
from pathlib import Path

import numpy as np
import pytest

from facing.service.robots import bag, ros2
from tests.ros_bags import write_robot_bag


@pytest.mark.parametrize(("command", "main"), [("bag", bag.main), ("ros2", ros2.main)])
def test_a_renamed_setting_is_named_and_exits_2(
    command: str, main: object, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    monkeypatch.setenv("FACING_DETECTOR", "hog")
    before = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    try:
        argv = []
        if command == "bag":  # the bag is read first: a real one, so that the settings are what fails
            write_robot_bag(tmp_path / "in", [np.zeros((48, 64, 3), dtype=np.uint8)])
            argv = [str(tmp_path / "in"), str(tmp_path / "out"), "--topic", "/front_cam/image_raw/compressed"]
        assert main(argv) == 2  # type: ignore[operator]
    finally:
        signal.signal(signal.SIGINT, before[0])
        signal.signal(signal.SIGTERM, before[1])
    err = capsys.readouterr().err
    assert err.startswith(f"facing {command}: bad settings: ") and "FACING_DETECTOR" in err and "Traceback" not in err


def test_a_bag_that_is_not_there_is_named_and_exits_2(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    assert bag.main([str(tmp_path / "missing.mcap"), str(tmp_path / "out.mcap"), "--topic", "/cam"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("facing bag: ") and "missing.mcap" in err and "bad settings" not in err
