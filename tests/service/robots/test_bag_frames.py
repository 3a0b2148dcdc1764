"""Camera frames out of real ROS 2 bags written from vtest.avi: both image types, both storages,
and the clear errors of a bag that cannot be read."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from facing.service.robots.bag_frames import BagError, Intrinsics, camera_info_beside, camera_intrinsics, decode_message, read_frames
from facing.service.robots.camera_bag import image_message, video_frames, write_camera_bag

INTRINSICS = Intrinsics(fx=700.0, fy=702.0, cx=384.0, cy=288.0, width=768, height=576)


@pytest.fixture(scope="module")
def vtest_frames(video_path: Path) -> list[tuple[float, np.ndarray]]:
    return list(video_frames(video_path, 5))


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
@pytest.mark.parametrize("compressed", [False, True])
def test_a_bags_camera_frames_come_back_with_their_stamps(
    tmp_path: Path, vtest_frames: list[tuple[float, np.ndarray]], storage: str, compressed: bool
) -> None:
    bag = tmp_path / "bag"
    assert write_camera_bag(bag, vtest_frames, compressed=compressed, storage=storage, intrinsics=INTRINSICS) == 5  # type: ignore[arg-type]
    frames = list(read_frames(bag))
    assert [f.index for f in frames] == list(range(5))
    assert [f.stamp_s for f in frames] == pytest.approx([seconds for seconds, _ in vtest_frames])
    assert {f.frame_id for f in frames} == {"camera_optical_frame"}
    for frame, (_, rgb) in zip(frames, vtest_frames):
        assert frame.image.shape == rgb.shape and frame.image.dtype == np.uint8
        error = np.abs(frame.image.astype(int) - rgb.astype(int)).mean()
        assert error == 0 if not compressed else error < 3  # JPEG at quality 90
    assert camera_intrinsics(bag, "/camera/camera_info") == INTRINSICS
    assert [f.msgtype for f in frames] == ["sensor_msgs/msg/CompressedImage" if compressed else "sensor_msgs/msg/Image"] * 5


@pytest.mark.parametrize(
    ("image_topic", "info_topic"),
    [
        ("/front_cam/image_raw", "/front_cam/camera_info"),
        ("/front_cam/image_raw/compressed", "/front_cam/camera_info"),
        ("/front_cam/image_rect_color/theora", "/front_cam/camera_info"),
        ("/robot/left/image", "/robot/left/camera_info"),
        ("/image_raw", "/camera_info"),
    ],
)
def test_the_camera_info_is_where_image_transport_puts_it(image_topic: str, info_topic: str) -> None:
    assert camera_info_beside(image_topic) == info_topic


def test_the_mcap_bag_is_read_by_the_mcap_reader_too(tmp_path: Path, vtest_frames: list[tuple[float, np.ndarray]]) -> None:
    from mcap.reader import make_reader

    write_camera_bag(tmp_path / "bag", vtest_frames)
    (file,) = (tmp_path / "bag").glob("*.mcap")
    with file.open("rb") as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None
    assert {s.name for s in summary.schemas.values()} == {"sensor_msgs/msg/Image"}
    assert sum(summary.statistics.channel_message_counts.values()) == 5  # type: ignore[union-attr]


def test_bgr8_and_other_encodings_come_back_as_rgb(vtest_frames: list[tuple[float, np.ndarray]]) -> None:
    rgb = vtest_frames[0][1]
    assert np.array_equal(decode_message(image_message(rgb, 0.0, "c", "bgr8"), "sensor_msgs/msg/Image", "m"), rgb)
    message = image_message(rgb, 0.0, "c")
    mono = type(message)(**{**message.__dict__, "encoding": "mono8", "step": rgb.shape[1], "data": rgb[:, :, 0].reshape(-1)})
    assert np.array_equal(decode_message(mono, "sensor_msgs/msg/Image", "m")[:, :, 1], rgb[:, :, 0])


def test_a_missing_topic_names_the_topics_there_are(tmp_path: Path, vtest_frames: list[tuple[float, np.ndarray]]) -> None:
    write_camera_bag(tmp_path / "bag", vtest_frames[:1], intrinsics=INTRINSICS)
    with pytest.raises(BagError, match="no topic /front/image; its image topics are /camera/image_raw"):
        list(read_frames(tmp_path / "bag", "/front/image"))
    with pytest.raises(BagError, match="topic /camera/camera_info carries sensor_msgs/msg/CameraInfo"):
        list(read_frames(tmp_path / "bag", "/camera/camera_info"))


def test_an_unknown_encoding_names_the_message(vtest_frames: list[tuple[float, np.ndarray]]) -> None:
    message = image_message(vtest_frames[0][1], 0.0, "c")
    odd = type(message)(**{**message.__dict__, "encoding": "bayer_rggb8"})
    with pytest.raises(BagError, match="/cam, message 3: encoding 'bayer_rggb8' is not one of rgb8"):
        decode_message(odd, "sensor_msgs/msg/Image", "/cam, message 3")


@pytest.mark.parametrize(("storage", "pattern"), [("mcap", "*.mcap"), ("sqlite3", "*.db3")])
def test_a_truncated_bag_is_refused_by_name(tmp_path: Path, video_path: Path, storage: str, pattern: str) -> None:
    bag = tmp_path / "bag"
    write_camera_bag(bag, video_frames(video_path, 8), storage=storage)  # type: ignore[arg-type]
    (file,) = bag.glob(pattern)
    whole = file.read_bytes()
    file.write_bytes(whole[: len(whole) // 2])
    with pytest.raises(BagError, match=f"{bag}: not a readable ROS bag"):
        list(read_frames(bag))


def test_a_file_that_is_not_a_bag_is_refused_by_name(tmp_path: Path) -> None:
    (tmp_path / "notabag").mkdir()
    (tmp_path / "notabag" / "metadata.yaml").write_text("this: is not a bag\n")
    with pytest.raises(BagError, match="not a readable ROS bag"):
        list(read_frames(tmp_path / "notabag"))


@settings(max_examples=40, deadline=None)
@given(
    width=st.integers(1, 9), height=st.integers(1, 7), pad=st.integers(0, 5), encoding=st.sampled_from(["rgb8", "bgr8", "mono8", "rgba8"])
)
def test_any_raw_image_decodes_to_its_size_or_is_refused(width: int, height: int, pad: int, encoding: str) -> None:
    channels = {"rgb8": 3, "bgr8": 3, "mono8": 1, "rgba8": 4}[encoding]
    step = width * channels + pad
    data = np.arange(step * height, dtype=np.uint8)
    message = image_message(np.zeros((1, 1, 3), np.uint8), 0.0, "c")
    made = type(message)(**{**message.__dict__, "encoding": encoding, "width": width, "height": height, "step": step, "data": data})
    assert decode_message(made, "sensor_msgs/msg/Image", "m").shape == (height, width, 3)
    short = type(made)(**{**made.__dict__, "data": data[: max(0, data.size - 1)]})
    with pytest.raises(BagError, match="does not fit"):
        decode_message(short, "sensor_msgs/msg/Image", "m")
