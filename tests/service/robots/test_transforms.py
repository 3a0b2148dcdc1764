"""The tf2-like buffer, on a robot's tree worked out by hand:

    map ─(dynamic in general; here static: (1, 2, 0), yaw 90°)→ odom
    odom ─(dynamic: t = 0 s at (3, 0, 0) yaw 0; t = 1 s at (5, 0, 0) yaw 90°)→ base_footprint
    base_footprint ─(static: (0.2, 0, 1.2), the ROS optical rotation)→ camera_optical_frame
    base_footprint ─(static: (0.1, 0, 0.3), yaw 180°)→ laser

A yaw of 90° maps (x, y) to (−y, x). The optical rotation (−0.5, 0.5, −0.5, 0.5) (x, y, z, w) maps
the optical z (forward) to the base's +x, its x (right) to −y and its y (down) to −z.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from facing.core.errors import FacingError
from facing.service.robots.transforms import Transform, TransformBuffer, TransformError

S = 1_000_000_000
OPTICAL = (-0.5, 0.5, -0.5, 0.5)


def yaw_quaternion(yaw: float) -> tuple[float, float, float, float]:
    return (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))


def robot(extrapolation_ns: int = 0) -> TransformBuffer:
    tf = TransformBuffer(extrapolation_ns=extrapolation_ns)
    tf.add("map", "odom", 0, (1.0, 2.0, 0.0), yaw_quaternion(math.pi / 2), static=True)
    tf.add("odom", "base_footprint", 0, (3.0, 0.0, 0.0), yaw_quaternion(0.0), static=False)
    tf.add("odom", "base_footprint", S, (5.0, 0.0, 0.0), yaw_quaternion(math.pi / 2), static=False)
    tf.add("base_footprint", "camera_optical_frame", 0, (0.2, 0.0, 1.2), OPTICAL, static=True)
    tf.add("base_footprint", "laser", 0, (0.1, 0.0, 0.3), yaw_quaternion(math.pi), static=True)
    return tf


def test_the_cameras_origin_and_a_point_ahead_of_it_in_the_map() -> None:
    map_from_camera = robot().lookup("map", "camera_optical_frame", 0)
    # base (3, 0) in odom; the camera 0.2 ahead, 1.2 up: (3.2, 0, 1.2) in odom; turned 90° and moved by (1, 2): (1, 5.2, 1.2).
    assert map_from_camera.apply([0.0, 0.0, 0.0]) == pytest.approx([1.0, 5.2, 1.2], abs=1e-12)
    # 1 m along the optical z is 1 m along the base's x, which is the map's +y here.
    assert map_from_camera.apply([0.0, 0.0, 1.0]) == pytest.approx([1.0, 6.2, 1.2], abs=1e-12)
    # 1 m image-right is the base's −y, the map's +x; image-down is down.
    assert map_from_camera.apply([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]) == pytest.approx(
        np.array([[2.0, 5.2, 1.2], [1.0, 5.2, 0.2]]), abs=1e-12
    )


def test_target_from_source_maps_points_the_other_way_round_too() -> None:
    camera_from_map = robot().lookup("camera_optical_frame", "map", 0)
    assert camera_from_map.apply([1.0, 6.2, 1.2]) == pytest.approx([0.0, 0.0, 1.0], abs=1e-12)


def test_two_branches_meet_at_their_common_ancestor() -> None:
    # In the base: the camera at (0.2, 0, 1.2), the laser at (0.1, 0, 0.3) turned 180°: (0.1, 0, 0.9) becomes (−0.1, 0, 0.9).
    laser_from_camera = robot().lookup("laser", "camera_optical_frame", 123)
    assert laser_from_camera.apply([0.0, 0.0, 0.0]) == pytest.approx([-0.1, 0.0, 0.9], abs=1e-12)
    assert laser_from_camera.apply([0.0, 0.0, 1.0]) == pytest.approx([-1.1, 0.0, 0.9], abs=1e-12)  # the camera looks along the laser's −x


def test_half_way_between_samples_the_translation_and_the_yaw_are_half_way() -> None:
    odom_from_base = robot().lookup("odom", "base_footprint", S // 2)
    assert odom_from_base.translation == pytest.approx([4.0, 0.0, 0.0], abs=1e-12)
    assert odom_from_base.yaw == pytest.approx(math.pi / 4, abs=1e-12)
    map_from_base = robot().lookup("map", "base_footprint", S // 2)
    assert map_from_base.translation == pytest.approx([1.0, 6.0, 0.0], abs=1e-12) and map_from_base.yaw == pytest.approx(3 * math.pi / 4)
    # a quarter of the way: 3.5 m, 22.5°
    quarter = robot().lookup("odom", "base_footprint", S // 4)
    assert quarter.translation[0] == pytest.approx(3.5) and quarter.yaw == pytest.approx(math.pi / 8)
    # the camera, half-way: (4, 0) + (0.2 cos 45°, 0.2 sin 45°) in odom, then turned and moved in the map
    d = 0.2 / math.sqrt(2)
    assert robot().lookup("map", "camera_optical_frame", S // 2).translation == pytest.approx([1.0 - d, 2.0 + 4.0 + d, 1.2], abs=1e-12)


def test_a_lookup_at_a_sample_is_that_sample_exactly() -> None:
    tf = robot()
    at_end = tf.lookup("odom", "base_footprint", S)
    assert at_end.translation.tolist() == [5.0, 0.0, 0.0] and at_end.yaw == pytest.approx(math.pi / 2, abs=1e-15)
    assert tf.lookup("odom", "base_footprint", 0).translation.tolist() == [3.0, 0.0, 0.0]
    assert tf.lookup("map", "base_footprint", S).apply([0.0, 0.0, 0.0]) == pytest.approx([1.0, 7.0, 0.0], abs=1e-12)


def test_static_transforms_hold_at_every_time_and_dynamic_ones_only_where_sampled() -> None:
    tf = robot()
    for stamp in (-10 * S, 0, 10**18):
        assert tf.lookup("base_footprint", "camera_optical_frame", stamp).translation == pytest.approx([0.2, 0.0, 1.2])
        assert tf.lookup("laser", "camera_optical_frame", stamp).translation == pytest.approx([-0.1, 0.0, 0.9])
    assert not tf.can_transform("map", "camera_optical_frame", 2 * S) and tf.can_transform("map", "camera_optical_frame", S)


def test_a_time_before_the_first_or_after_the_last_sample_is_refused_naming_the_frames_and_the_gap() -> None:
    tf = robot()
    with pytest.raises(
        TransformError, match=r"'odom' → 'base_footprint' is known from 0 to 1000000000 ns, 1 ns \(0.000 s\) before its first"
    ):
        tf.lookup("map", "camera_optical_frame", -1)
    with pytest.raises(
        TransformError, match=r"'camera_optical_frame' → 'map' at 1250000000 ns.*250000000 ns \(0.250 s\) after its last sample"
    ):
        tf.lookup("map", "camera_optical_frame", S + S // 4)


def test_extrapolation_ns_lets_a_lookup_just_past_the_ends_take_the_end_sample() -> None:
    tf = robot(extrapolation_ns=1000)
    assert tf.lookup("odom", "base_footprint", S + 500).translation.tolist() == [5.0, 0.0, 0.0]
    assert tf.lookup("odom", "base_footprint", -1000).translation.tolist() == [3.0, 0.0, 0.0]
    with pytest.raises(TransformError, match="1001 ns"):
        tf.lookup("odom", "base_footprint", S + 1001)


def test_no_stamp_is_the_latest_time_every_edge_on_the_path_has() -> None:
    tf = robot()
    assert tf.lookup("map", "camera_optical_frame", None).isclose(tf.lookup("map", "camera_optical_frame", S))
    assert tf.lookup("laser", "camera_optical_frame", None).isclose(tf.lookup("laser", "camera_optical_frame", 0))  # static only


def test_unconnected_and_unknown_frames_are_refused_listing_the_known_ones() -> None:
    tf = robot()
    tf.add("world", "other_robot", 0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), static=True)
    with pytest.raises(
        TransformError, match=r"'other_robot' and 'map' are not connected: their trees' roots are 'world' and 'map'"
    ) as caught:
        tf.lookup("map", "other_robot", 0)
    assert "known frames: base_footprint, camera_optical_frame, laser, map, odom, other_robot, world" in str(caught.value)
    with pytest.raises(TransformError, match=r"unknown frame 'base_link' \(known frames: base_footprint, "):
        tf.lookup("base_link", "map", 0)
    assert tf.frames() == ["base_footprint", "camera_optical_frame", "laser", "map", "odom", "other_robot", "world"]
    assert TransformBuffer().frames() == [] and not TransformBuffer().can_transform("a", "b", 0)


def test_a_loop_is_refused_naming_it() -> None:
    tf = TransformBuffer()
    tf.add("a", "b", 0, (1.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), static=True)
    tf.add("b", "c", 0, (1.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), static=True)
    tf.add("c", "a", 0, (1.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), static=True)
    with pytest.raises(TransformError, match=r"loop: a → c → b → a \(child → parent\)"):
        tf.lookup("b", "a", 0)


def test_a_child_given_a_new_parent_leaves_the_old_one() -> None:
    tf = robot()
    tf.add("elsewhere", "base_footprint", 0, (7.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), static=True)
    # now static under "elsewhere": odom's samples are gone, and it holds at any time
    assert tf.lookup("elsewhere", "camera_optical_frame", 99 * S).translation == pytest.approx([7.2, 0.0, 1.2])
    with pytest.raises(TransformError, match="'base_footprint' and 'odom' are not connected"):
        tf.lookup("odom", "base_footprint", 0)


def test_quaternions_are_normalised_and_zero_or_non_finite_ones_refused() -> None:
    tf = TransformBuffer()
    tf.add("a", "b", 0, (0.0, 0.0, 0.0), (0.0, 0.0, 2.0, 2.0), static=True)  # 90° about z, twice too long
    assert tf.lookup("a", "b", 0).apply([1.0, 0.0, 0.0]) == pytest.approx([0.0, 1.0, 0.0], abs=1e-12)
    for quaternion in [(0.0, 0.0, 0.0, 0.0), (math.nan, 0.0, 0.0, 1.0), (0.0, 0.0, math.inf, 1.0), (0.0, 0.0, 1.0)]:
        with pytest.raises(TransformError, match="quaternion"):
            tf.add("a", "c", 0, (0.0, 0.0, 0.0), quaternion, static=False)
    with pytest.raises(TransformError, match="translation"):
        tf.add("a", "c", 0, (0.0, math.nan, 0.0), (0.0, 0.0, 0.0, 1.0), static=False)
    with pytest.raises(TransformError, match="two named frames"):
        tf.add("a", "a", 0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), static=False)
    assert tf.frames() == ["a", "b"]  # nothing refused was kept


def test_samples_older_than_the_cache_behind_the_newest_are_dropped() -> None:
    tf = TransformBuffer(cache_s=1.0)
    for k in range(7):  # every 0.5 s up to 3 s
        tf.add("odom", "base", k * S // 2, (float(k), 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), static=False)
    assert tf.lookup("odom", "base", 2 * S).translation[0] == 4.0 and tf.lookup("odom", "base", 3 * S).translation[0] == 6.0
    with pytest.raises(TransformError, match="known from 2000000000 to 3000000000 ns"):
        tf.lookup("odom", "base", 2 * S - 1)
    tf.add("odom", "base", S, (99.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), static=False)  # too old to keep
    assert not tf.can_transform("odom", "base", S)
    tf.add("odom", "base", 5 * S // 2, (-1.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), static=False)  # re-sent: replaces
    assert tf.lookup("odom", "base", 5 * S // 2).translation[0] == -1.0


def test_samples_arriving_out_of_order_are_sorted() -> None:
    tf = TransformBuffer()
    tf.add("odom", "base", 2 * S, (2.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), static=False)
    tf.add("odom", "base", 0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), static=False)
    tf.add("odom", "base", S, (10.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), static=False)
    assert tf.lookup("odom", "base", S // 2).translation[0] == pytest.approx(5.0)
    assert tf.lookup("odom", "base", 3 * S // 2).translation[0] == pytest.approx(6.0)


def test_the_error_is_a_facing_error_with_its_own_code() -> None:
    assert issubclass(TransformError, FacingError) and TransformError.code == "no_transform"


def test_a_transform_composes_inverts_and_takes_a_matrix() -> None:
    matrix = Rotation.from_euler("z", 90, degrees=True).as_matrix()
    turn = Transform.from_matrix(matrix, [1.0, 0.0, 0.0])
    also = Transform(matrix, np.array([1.0, 0.0, 0.0]))  # type: ignore[arg-type]  # a matrix where a Rotation goes is taken too
    assert isinstance(also.rotation, Rotation) and also.isclose(turn) and turn.yaw == pytest.approx(math.pi / 2)
    assert turn.apply([1.0, 0.0, 0.0]) == pytest.approx([1.0, 1.0, 0.0])
    # turn after turn: (1, 0, 0) → (0, 1, 0) + (1, 0, 0) = (1, 1, 0) → (−1, 1, 0) + (1, 0, 0) = (0, 1, 0)
    assert turn.compose(turn).apply([1.0, 0.0, 0.0]) == pytest.approx([0.0, 1.0, 0.0])
    assert turn.compose(turn).yaw == pytest.approx(math.pi) and turn.compose(turn).translation == pytest.approx([1.0, 1.0, 0.0])
    assert turn.inverse().apply(turn.apply([0.3, -0.4, 2.0])) == pytest.approx([0.3, -0.4, 2.0])
    assert turn.matrix @ np.array([1.0, 0.0, 0.0, 1.0]) == pytest.approx([1.0, 1.0, 0.0, 1.0])
    with pytest.raises(ValueError):
        turn.translation[0] = 5.0  # read-only: a looked-up transform cannot change what the buffer holds


QUATERNIONS = st.tuples(*[st.floats(-1.0, 1.0)] * 4).filter(lambda q: math.hypot(*q) > 0.1)
TRANSLATIONS = st.tuples(*[st.floats(-10.0, 10.0)] * 3)
EDGES = st.tuples(st.booleans(), TRANSLATIONS, QUATERNIONS, TRANSLATIONS, QUATERNIONS)  # static?, at t = 0, at t = 1 s
# f0 ← f1 ← f2 ← f3, and a branch f1 ← g2 ← g3: each edge static or sampled at 0 and 1 s.
TREE = [("f0", "f1"), ("f1", "f2"), ("f2", "f3"), ("f1", "g2"), ("g2", "g3")]
FRAMES = ["f0", "f1", "f2", "f3", "g2", "g3"]


Edge = tuple[bool, tuple[float, ...], tuple[float, ...], tuple[float, ...], tuple[float, ...]]


def random_tree(edges: list[Edge]) -> TransformBuffer:
    tf = TransformBuffer()
    for (parent, child), (static, t0, q0, t1, q1) in zip(TREE, edges):
        tf.add(parent, child, 0, t0, q0, static)
        if not static:
            tf.add(parent, child, S, t1, q1, static)
    return tf


def points() -> NDArray[np.float64]:
    return np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, -3.0]])


@given(st.lists(EDGES, min_size=5, max_size=5), st.sampled_from(FRAMES), st.sampled_from(FRAMES), st.integers(0, S))
def test_there_and_back_is_the_identity(edges: list[Edge], a: str, b: str, stamp: int) -> None:
    tf = random_tree(edges)
    round_trip = tf.lookup(a, b, stamp).compose(tf.lookup(b, a, stamp))
    assert round_trip.isclose(Transform.identity(), atol=1e-9)


@given(
    st.lists(EDGES, min_size=5, max_size=5), st.sampled_from(FRAMES), st.sampled_from(FRAMES), st.sampled_from(FRAMES), st.integers(0, S)
)
def test_a_lookup_through_a_chain_is_the_composition_of_its_parts(edges: list[Edge], a: str, b: str, c: str, stamp: int) -> None:
    tf = random_tree(edges)
    direct, chained = tf.lookup(a, c, stamp), tf.lookup(a, b, stamp).compose(tf.lookup(b, c, stamp))
    assert direct.apply(points()) == pytest.approx(chained.apply(points()), abs=1e-9)


@given(st.lists(EDGES, min_size=5, max_size=5), st.integers(0, S))
def test_a_lookup_up_the_tree_is_each_edges_sample_composed_by_hand(edges: list[Edge], stamp: int) -> None:
    tf = random_tree(edges)
    expected = Transform.identity()
    for static, t0, q0, t1, q1 in edges[:3]:  # f0 ← f1 ← f2 ← f3
        if static or stamp == 0:
            edge = Transform.from_quaternion(t0, q0)
        else:  # by hand: linear translation, rotation turned by the ratio of the relative rotation vector
            ratio = stamp / S
            r0, r1 = Rotation.from_quat(q0), Rotation.from_quat(q1)
            rotation = r0 * Rotation.from_rotvec(ratio * (r0.inv() * r1).as_rotvec())
            edge = Transform(rotation, np.array(t0) + ratio * (np.array(t1) - np.array(t0)))
        expected = expected.compose(edge)
    assert tf.lookup("f0", "f3", stamp).apply(points()) == pytest.approx(expected.apply(points()), abs=1e-9)
