"""The interface package (``ros/facing_msgs``) against what Facing writes and publishes: the
``.msg`` files the package ships are the ones the bag writer and the DDS types are made from, the
package builds them as a ROS workspace expects, and a DDS sample's bytes are a bag message's bytes
for random values of every type Facing uses."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ElementTree
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from facing.service.robots.interfaces import (
    CAMERA_INFO,
    COMPRESSED,
    IMAGE,
    MARKER_ARRAY,
    PERSON,
    PERSON_ARRAY,
    POSE_ARRAY,
    POSE_STAMPED,
    TF_MESSAGE,
    Stamp,
    as_ros2,
    dds_name,
    dds_type,
    facing_definitions,
    to_dds,
    typestore,
)

PACKAGE = Path(__file__).parents[3] / "ros" / "facing_msgs"
USED = [
    PERSON_ARRAY,
    PERSON,
    POSE_ARRAY,
    POSE_STAMPED,
    MARKER_ARRAY,
    TF_MESSAGE,
    IMAGE,
    COMPRESSED,
    CAMERA_INFO,
]  # what Facing reads and writes


def test_the_shipped_definitions_are_the_interface_packages() -> None:
    on_disk = {f"facing_msgs/msg/{p.stem}": p.read_text() for p in (PACKAGE / "msg").glob("*.msg")}
    assert on_disk == facing_definitions() and set(on_disk) == {PERSON, PERSON_ARRAY}


def test_the_package_builds_every_message_with_the_packages_they_use() -> None:
    xml = ElementTree.parse(PACKAGE / "package.xml").getroot()
    assert xml.get("format") == "3" and xml.findtext("name") == "facing_msgs"
    assert [e.text for e in xml.iter("member_of_group")] == ["rosidl_interface_packages"]
    assert {e.text for e in xml.iter("buildtool_depend")} >= {"ament_cmake", "rosidl_default_generators"}
    cmake = (PACKAGE / "CMakeLists.txt").read_text()
    listed = re.findall(r'"(msg/\w+\.msg)"', cmake)
    assert sorted(listed) == sorted(f"msg/{p.name}" for p in (PACKAGE / "msg").glob("*.msg"))
    # Every package a message names is a dependency of the package and of the generation.
    named = {m.split("/")[0] for text in facing_definitions().values() for m in re.findall(r"^(\w+/\w+)", text, re.M)}
    dependencies = set(re.search(r"DEPENDENCIES ([\w ]+)", cmake).group(1).split())  # type: ignore[union-attr]
    assert named == dependencies == {e.text for e in xml.iter("depend")}
    assert all(f"find_package({name} REQUIRED)" in cmake for name in named)


def test_angles_are_radians_as_rep_103_says() -> None:
    person = facing_definitions()[PERSON]
    assert re.search(r"^float64 theta$", person, re.M) and "_deg" not in person


def test_dds_type_names_are_ros_2s() -> None:
    assert dds_name("sensor_msgs/msg/CompressedImage") == "sensor_msgs::msg::dds_::CompressedImage_"
    assert dds_type(PERSON_ARRAY).__name__ == "PersonArray"


def random_message(msgtype: str, rng: np.random.Generator) -> Any:
    """A message of ``msgtype`` with random values in every field, from the type store's definition."""
    store = typestore()
    _, fields = store.fielddefs[msgtype]
    return store.types[msgtype](**{name: random_value(kind, rng) for name, kind in fields})


NUMPY = {"float64": np.float64, "float32": np.float32, "int32": np.int32, "uint32": np.uint32, "uint8": np.uint8, "int8": np.int8}


def random_value(kind: Any, rng: np.random.Generator) -> Any:
    nodetype, detail = kind
    if nodetype.name == "BASE":
        return scalar(detail[0], rng)
    if nodetype.name == "NAME":
        return random_message(detail, rng)
    element, size = detail
    count = size if nodetype.name == "ARRAY" else int(rng.integers(0, 4))
    if element[0].name == "NAME":
        return [random_message(element[1], rng) for _ in range(count)]
    base = element[1][0]
    if base in NUMPY:
        return np.array([scalar(base, rng) for _ in range(count)], dtype=NUMPY[base])
    return [scalar(base, rng) for _ in range(count)]


def scalar(base: str, rng: np.random.Generator) -> Any:
    if base == "string":
        return "".join(rng.choice(list("abcxyz/_é°"), size=int(rng.integers(0, 6))))
    if base == "bool":
        return bool(rng.integers(0, 2))
    if base.startswith("float"):
        return float(np.float32(rng.normal(0, 1e3))) if base == "float32" else float(rng.normal(0, 1e3))
    bits = int(re.sub(r"\D", "", base) or 8)
    low, high = (0, 2**bits) if base.startswith("u") or base in ("byte", "char") else (-(2 ** (bits - 1)), 2 ** (bits - 1))
    return int(rng.integers(low, high, dtype=np.int64 if bits < 64 else np.uint64)) if bits < 64 else int(rng.integers(0, 2**62))


@settings(max_examples=60, deadline=None)
@given(msgtype=st.sampled_from(USED), seed=st.integers(0, 2**32 - 1))
def test_a_dds_sample_is_byte_for_byte_the_bags_message(msgtype: str, seed: int) -> None:
    message = random_message(msgtype, np.random.default_rng(seed))
    cdr = bytes(typestore().serialize_cdr(message, msgtype))
    sample = to_dds(message, msgtype)
    assert sample.serialize() == cdr
    assert bytes(typestore().serialize_cdr(as_ros2(dds_type(msgtype).deserialize(cdr), msgtype), msgtype)) == cdr


@pytest.mark.parametrize("nanoseconds", [0, 1, 999_999_999, 1_700_000_000_142_857_142, 2**63 - 1])
def test_a_stamp_is_integers_both_ways(nanoseconds: int) -> None:
    stamp = Stamp.from_ns(nanoseconds)
    assert stamp.ns == nanoseconds and 0 <= stamp.nanosec < 1_000_000_000
