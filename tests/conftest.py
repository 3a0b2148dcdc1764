from __future__ import annotations

from pathlib import Path

import pytest

from facing.model.pets import default_data_dir, default_video_path

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def pets_dir() -> Path:
    directory = default_data_dir()
    if not (directory / "gt.txt").is_file():
        pytest.fail(f"PETS09-S2L1 ground truth not found in {directory}: the tests need ../shared beside the clone (or FACING_PETS_DIR)")
    return directory


@pytest.fixture(scope="session")
def video_path() -> Path:
    path = default_video_path()
    if not path.is_file():
        pytest.fail(f"{path} not found: apt-get install -y opencv-doc (scripts/test does it)")
    return path
