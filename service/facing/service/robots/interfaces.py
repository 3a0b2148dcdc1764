"""ROS 2 message types, from one source: ROS 2 Humble's standard types (``rosbags``' type store)
and Facing's own, read from the interface package's ``.msg`` files (``ros/facing_msgs/msg``, shipped
in this package as ``msg/``). The bag writer serialises with the type store; the live DDS node
uses Cyclone DDS types generated here from the same definitions, field by field, under the names
ROS 2 gives them on the wire (``pkg::msg::dds_::Type_``), so a ROS 2 node reads what Facing
publishes and the bag, the node and a robot's ``colcon build`` never drift apart.

A message is a time (``Stamp``: ROS's integer seconds and nanoseconds, never a float, so that a
stamp copied from an image comes out exactly as it went in) and fields.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from importlib.resources import files
from typing import Any

import numpy as np
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

PERSON, PERSON_ARRAY = "facing_msgs/msg/Person", "facing_msgs/msg/PersonArray"
IMAGE = "sensor_msgs/msg/Image"
COMPRESSED = "sensor_msgs/msg/CompressedImage"
CAMERA_INFO = "sensor_msgs/msg/CameraInfo"
TF_MESSAGE = "tf2_msgs/msg/TFMessage"
ODOMETRY = "nav_msgs/msg/Odometry"
POSE_ARRAY = "geometry_msgs/msg/PoseArray"
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
MARKER_ARRAY = "visualization_msgs/msg/MarkerArray"


@dataclass(frozen=True, order=True)
class Stamp:
    """A ROS time (``builtin_interfaces/msg/Time``): whole seconds and nanoseconds."""

    sec: int
    nanosec: int

    @classmethod
    def of(cls, message_time: Any) -> Stamp:
        return cls(int(message_time.sec), int(message_time.nanosec))

    @classmethod
    def from_ns(cls, nanoseconds: int) -> Stamp:
        return cls(*divmod(int(nanoseconds), 1_000_000_000))

    @property
    def ns(self) -> int:
        return self.sec * 1_000_000_000 + self.nanosec

    @property
    def seconds(self) -> float:
        """For clocks that need no more than microseconds (the tracker's); never written back."""
        return self.sec + self.nanosec * 1e-9


def facing_definitions() -> dict[str, str]:
    """The interface package's messages: type name → ``.msg`` text."""
    folder = files("facing.service.robots") / "msg"
    return {f"facing_msgs/msg/{f.name.removesuffix('.msg')}": f.read_text() for f in folder.iterdir() if f.name.endswith(".msg")}


@cache
def typestore() -> Typestore:
    """ROS 2 Humble's standard types and Facing's (shared: a type store is only read once made)."""
    store = get_typestore(Stores.ROS2_HUMBLE)
    types: dict[str, Any] = {}
    for name, text in facing_definitions().items():
        types.update(get_types_from_msg(text, name))
    store.register(types)
    return store


def dds_name(msgtype: str) -> str:
    """The name ROS 2's DDS middlewares give a type on the wire: ``pkg::msg::dds_::Type_``."""
    package, kind, name = msgtype.split("/")
    return f"{package}::{kind}::dds_::{name}_"


@cache
def dds_type(msgtype: str) -> Any:
    """A Cyclone DDS type of a ROS message, made from its definition in ``typestore()``. Its CDR is
    the bytes ``typestore().serialize_cdr`` writes (tests/service/robots/test_interfaces.py)."""
    from cyclonedds.idl import make_idl_struct
    from cyclonedds.idl._machinery import BytesMachine

    _, fields = typestore().fielddefs[msgtype]
    made = make_idl_struct(msgtype.rsplit("/", 1)[1], dds_name(msgtype), {name: _dds_field(kind) for name, kind in fields})
    octets = [name for name, kind in fields if _is_octets(kind)]
    if octets:
        # An image's pixels as one ``bytes`` (the same CDR: a length, then the octets), where the
        # binding would pack and unpack a Python int per byte: 80 ms for each 768 × 576 frame.
        made.__idl__.populate()  # type: ignore[no-untyped-call]
        for machine in (made.__idl__.v1_machine, made.__idl__.v2_machine):
            for name in octets:
                machine.members_machines[name] = BytesMachine()  # type: ignore[attr-defined, no-untyped-call]
    return made


def _is_octets(kind: Any) -> bool:
    nodetype, detail = kind
    return bool(nodetype.name == "SEQUENCE" and detail[0][0].name == "BASE" and detail[0][1][0] in ("uint8", "byte", "char"))


def _dds_field(kind: Any) -> Any:
    from cyclonedds.idl import types

    nodetype, detail = kind
    if nodetype.name == "BASE":
        return _DDS_BASE[detail[0]](types)
    if nodetype.name == "NAME":
        return dds_type(detail)
    element, size = detail
    inner = _dds_field(element)
    return types.array[inner, size] if nodetype.name == "ARRAY" else types.sequence[inner]  # type: ignore[misc]


_DDS_BASE: dict[str, Any] = {
    "bool": lambda t: bool,
    "byte": lambda t: t.uint8,
    "char": lambda t: t.uint8,
    "int8": lambda t: t.int8,
    "uint8": lambda t: t.uint8,
    "int16": lambda t: t.int16,
    "uint16": lambda t: t.uint16,
    "int32": lambda t: t.int32,
    "uint32": lambda t: t.uint32,
    "int64": lambda t: t.int64,
    "uint64": lambda t: t.uint64,
    "float32": lambda t: t.float32,
    "float64": lambda t: t.float64,
    "string": lambda t: str,
}


def to_dds(message: Any, msgtype: str) -> Any:
    """Any message with ``msgtype``'s fields (a type-store message, a ROS 1 bag's) as the Cyclone
    DDS sample of the same type, field by field."""
    return rebuilt(message, msgtype, dds_type, bytes_of=lambda v: np.asarray(v, dtype=np.uint8).tobytes(), array_of=_listed)


def as_ros2(message: Any, msgtype: str) -> Any:
    """Any message with ``msgtype``'s fields (a DDS sample, a ROS 1 bag's message with its extra
    ``seq``) as ROS 2 Humble's type-store message, ready for ``serialize_cdr``."""
    return rebuilt(message, msgtype, lambda name: typestore().types[name], bytes_of=_uint8s, array_of=_uint8s_or_array)


def rebuilt(message: Any, msgtype: str, make: Any, bytes_of: Any, array_of: Any) -> Any:
    """``message`` rebuilt as ``make(msgtype)``'s type, reading each of the type's fields by name."""
    _, fields = typestore().fielddefs[msgtype]
    return make(msgtype)(**{name: _value(getattr(message, name), kind, make, bytes_of, array_of) for name, kind in fields})


def _value(value: Any, kind: Any, make: Any, bytes_of: Any, array_of: Any) -> Any:
    nodetype, detail = kind
    if nodetype.name == "BASE":
        return value.item() if isinstance(value, np.generic) else value
    if nodetype.name == "NAME":
        return rebuilt(value, detail, make, bytes_of, array_of)
    element, _ = detail
    if element[0].name == "NAME":
        return [rebuilt(item, element[1], make, bytes_of, array_of) for item in value]
    if element[1][0] in ("uint8", "byte", "char"):
        return bytes_of(value) if nodetype.name == "SEQUENCE" else array_of(value, element[1][0])
    return array_of(value, element[1][0])


def _listed(value: Any, _: str) -> list[Any]:
    return np.asarray(value).tolist() if isinstance(value, np.ndarray) else list(value)


def _uint8s(value: Any) -> Any:
    return np.frombuffer(value, dtype=np.uint8) if isinstance(value, bytes | bytearray | memoryview) else np.asarray(value, dtype=np.uint8)


_NUMPY = {"float64": np.float64, "float32": np.float32, "int32": np.int32, "uint32": np.uint32, "int64": np.int64, "uint64": np.uint64}


def _uint8s_or_array(value: Any, base: str) -> Any:
    if base in ("uint8", "byte", "char"):
        return _uint8s(value)
    if base in _NUMPY:
        return np.asarray(value, dtype=_NUMPY[base])
    return list(value)
