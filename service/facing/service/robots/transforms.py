"""A tf2-like transform buffer: what a ROS node or the bag command needs to resolve ``/tf`` and
``/tf_static`` without ROS.

A ``tf2_msgs/TFMessage`` holds ``geometry_msgs/TransformStamped`` s: ``header.frame_id`` is the
parent, ``child_frame_id`` the child, and the transform maps points in the child to the parent
(parent ← child), as tf2 has it. ``TransformBuffer.add`` takes one; ``lookup(target, source, t)``
gives target ← source at time t, as tf2's ``lookupTransform(target, source, time)``: walking the
tree up from both frames to their nearest common ancestor. Static transforms hold at every time;
dynamic ones are interpolated between the two samples around t (translation linearly, rotation by
slerp), exact at a sample, and refused (``TransformError``) before the first or after the last
sample, beyond ``extrapolation_ns``: tf2 does not guess either.

Pure Python over numpy and ``scipy.spatial.transform``; a lock makes one buffer safe to fill from
a subscriber's thread while another looks up.
"""

from __future__ import annotations

import bisect
import math
import threading
import warnings
from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation, Slerp

from facing.core.errors import FacingError

NS_PER_S = 1_000_000_000


class TransformError(FacingError):
    """No transform between two frames at a time: unknown or unconnected frames, a loop, a time
    outside what the buffer holds, or a transform that is not one."""

    code = "no_transform"


@dataclass(frozen=True, eq=False)
class Transform:
    """A rigid transform target ← source: ``apply`` maps a point p in the source frame to
    R p + t in the target frame. ``rotation`` may be given as a 3 × 3 matrix; it is kept as a
    ``Rotation``. Not comparable with ``==`` (floats): use ``isclose``."""

    rotation: Rotation
    translation: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        rotation = (
            self.rotation if isinstance(self.rotation, Rotation) else Rotation.from_matrix(np.asarray(self.rotation, dtype=np.float64))
        )
        translation = np.array(self.translation, dtype=np.float64)
        if translation.shape != (3,) or not np.isfinite(translation).all():
            raise TransformError(f"a translation is 3 finite numbers, not {self.translation!r}")
        translation.flags.writeable = False  # frozen all the way down: a looked-up transform cannot change the buffer's
        object.__setattr__(self, "rotation", rotation)
        object.__setattr__(self, "translation", translation)

    @classmethod
    def identity(cls) -> Transform:
        return cls(Rotation.identity())

    @classmethod
    def from_matrix(cls, rotation: ArrayLike, translation: ArrayLike) -> Transform:
        """From a 3 × 3 rotation matrix (the typed spelling of ``Transform(matrix, translation)``)."""
        return cls(Rotation.from_matrix(np.asarray(rotation, dtype=np.float64)), np.asarray(translation, dtype=np.float64))

    @classmethod
    def from_quaternion(cls, translation: ArrayLike, quaternion_xyzw: ArrayLike) -> Transform:
        """From geometry_msgs' translation and rotation (x, y, z, w); normalised, refused if zero or not finite."""
        return cls(Rotation.from_quat(unit_quaternion(quaternion_xyzw)), np.asarray(translation, dtype=np.float64))

    @property
    def matrix(self) -> NDArray[np.float64]:
        """The 4 × 4 homogeneous matrix."""
        out = np.eye(4)
        out[:3, :3] = self.rotation.as_matrix()
        out[:3, 3] = self.translation
        return out

    @property
    def quaternion_xyzw(self) -> NDArray[np.float64]:
        return np.asarray(self.rotation.as_quat(), dtype=np.float64)

    def compose(self, other: Transform) -> Transform:
        """``self`` after ``other``: (a ← b).compose(b ← c) is a ← c. (Translations are copied for
        scipy's ``apply``, which takes no read-only buffer.)"""
        return Transform(self.rotation * other.rotation, self.rotation.apply(other.translation.copy()) + self.translation)

    def inverse(self) -> Transform:
        """source ← target."""
        inverse = self.rotation.inv()
        return Transform(inverse, -inverse.apply(self.translation.copy()))

    def apply(self, points: ArrayLike) -> NDArray[np.float64]:
        """Points (3,) or (n, 3) in the source frame, in the target frame."""
        return np.asarray(self.rotation.apply(np.array(points, dtype=np.float64)) + self.translation, dtype=np.float64)

    @property
    def yaw(self) -> float:
        """The rotation's ZYX (yaw, pitch, roll) yaw, radians in [−π, π]: a robot's heading on the floor."""
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # gimbal lock (pitched ±90°): the yaw scipy keeps is as good as any
            return float(self.rotation.as_euler("ZYX")[0])

    def isclose(self, other: Transform, atol: float = 1e-9) -> bool:
        """Whether both map every point within about ``atol`` of each other (a rotation and its negated quaternion are one)."""
        return bool(
            np.allclose(self.rotation.as_matrix(), other.rotation.as_matrix(), atol=atol)
            and np.allclose(self.translation, other.translation, atol=atol)
        )


def unit_quaternion(quaternion_xyzw: ArrayLike) -> NDArray[np.float64]:
    """(x, y, z, w) scaled to unit length: recorders round, and some publish (0, 0, 0, 0) for "none";
    a zero or non-finite one is refused rather than read as some rotation."""
    q = np.asarray(quaternion_xyzw, dtype=np.float64)
    if q.shape != (4,) or not np.isfinite(q).all():
        raise TransformError(f"a quaternion is 4 finite numbers (x, y, z, w), not {quaternion_xyzw!r}")
    norm = float(np.linalg.norm(q))
    if norm < 1e-12:
        raise TransformError(f"a zero quaternion {quaternion_xyzw!r} is no rotation")
    return np.asarray(q / norm, dtype=np.float64)


@dataclass
class _Edge:
    """parent ← child: one static transform, or dynamic samples sorted by stamp."""

    parent: str
    static: Transform | None = None
    stamps: list[int] = field(default_factory=list)
    samples: list[tuple[NDArray[np.float64], Rotation]] = field(default_factory=list)


class TransformBuffer:
    """The frame tree of ``/tf`` and ``/tf_static``, answering target ← source at a time.

    Each child has one parent, as in tf2: a child added under another parent (or switched between
    static and dynamic) is re-parented and its earlier transforms are forgotten. Dynamic samples
    more than ``cache_s`` older than the newest sample of their edge are dropped (and a sample that
    old is not stored), so a live robot's buffer stays bounded by rate × ``cache_s`` per edge; a
    lookup that far back is refused like any time before the first sample. ``extrapolation_ns``:
    how far before the first or after the last sample a lookup still gets the end sample (0: none).
    """

    def __init__(self, cache_s: float = 10.0, extrapolation_ns: int = 0) -> None:
        if not cache_s > 0 or not math.isfinite(cache_s):
            raise ValueError(f"cache_s must be a positive number of seconds, not {cache_s!r}")
        if extrapolation_ns < 0:
            raise ValueError(f"extrapolation_ns must be at least 0, not {extrapolation_ns!r}")
        self.cache_ns = int(cache_s * NS_PER_S)
        self.extrapolation_ns = int(extrapolation_ns)
        self._edges: dict[str, _Edge] = {}  # by child
        self._lock = threading.Lock()

    def add(self, parent: str, child: str, stamp_ns: int, translation: ArrayLike, quaternion_xyzw: ArrayLike, static: bool = False) -> None:
        """One TransformStamped: parent ← child at ``stamp_ns`` (ignored for a static one)."""
        if not parent or not child or parent == child:
            raise TransformError(f"a transform joins two named frames, not {parent!r} → {child!r}")
        transform = Transform.from_quaternion(translation, quaternion_xyzw)
        stamp = int(stamp_ns)
        with self._lock:
            edge = self._edges.get(child)
            if edge is None or edge.parent != parent or (edge.static is not None) != static:
                edge = self._edges[child] = _Edge(parent)
            if static:
                edge.static = transform
                return
            i = bisect.bisect_left(edge.stamps, stamp)
            if i < len(edge.stamps) and edge.stamps[i] == stamp:  # a sample re-sent: the newer word wins
                edge.samples[i] = (transform.translation, transform.rotation)
                return
            if edge.stamps and stamp < edge.stamps[-1] - self.cache_ns:
                return  # older than the cache keeps
            edge.stamps.insert(i, stamp)
            edge.samples.insert(i, (transform.translation, transform.rotation))
            cut = bisect.bisect_left(edge.stamps, edge.stamps[-1] - self.cache_ns)
            del edge.stamps[:cut], edge.samples[:cut]

    def parent_of(self, child: str) -> str | None:
        """The frame ``child`` hangs from, or None where no transform names it as a child."""
        with self._lock:
            edge = self._edges.get(child)
            return None if edge is None else edge.parent

    def frames(self) -> list[str]:
        """Every frame named by a transform, sorted."""
        with self._lock:
            return sorted({*self._edges, *(e.parent for e in self._edges.values())})

    def can_transform(self, target_frame: str, source_frame: str, stamp_ns: int | None) -> bool:
        try:
            self.lookup(target_frame, source_frame, stamp_ns)
        except TransformError:
            return False
        return True

    def lookup(self, target_frame: str, source_frame: str, stamp_ns: int | None) -> Transform:
        """target ← source at ``stamp_ns`` (maps points in ``source_frame`` into ``target_frame``),
        through their nearest common ancestor. ``stamp_ns`` None: the latest time every dynamic
        edge on the path has, as tf2's ``Time(0)``."""
        with self._lock:
            known = {*self._edges, *(e.parent for e in self._edges.values())}
            for frame in (target_frame, source_frame):
                if frame not in known:
                    raise TransformError(f"unknown frame {frame!r} (known frames: {', '.join(sorted(known)) or 'none'})")
            up_source, up_target = self._ancestry(source_frame), self._ancestry(target_frame)
            common = next((f for f in up_source if f in up_target), None)
            if common is None:
                raise TransformError(
                    f"{source_frame!r} and {target_frame!r} are not connected: their trees' roots are {up_source[-1]!r} and "
                    f"{up_target[-1]!r} (known frames: {', '.join(sorted(known))})"
                )
            path = [*up_source[: up_source.index(common)], *up_target[: up_target.index(common)]]  # the children of the edges used
            if stamp_ns is None:
                newest = [self._edges[c].stamps[-1] for c in path if self._edges[c].static is None]
                stamp_ns = min(newest, default=0)
            stamp = int(stamp_ns)
            common_from_source = self._chain(up_source[: up_source.index(common)], stamp, target_frame, source_frame)
            common_from_target = self._chain(up_target[: up_target.index(common)], stamp, target_frame, source_frame)
        return common_from_target.inverse().compose(common_from_source)

    def _ancestry(self, frame: str) -> list[str]:
        """``frame``, its parent, and so up to its tree's root; refused if it loops."""
        chain, seen = [frame], {frame}
        while (edge := self._edges.get(chain[-1])) is not None:
            if edge.parent in seen:
                raise TransformError(
                    f"the frames form a loop: {' → '.join([*chain[chain.index(edge.parent) :], edge.parent])} (child → parent)"
                )
            chain.append(edge.parent)
            seen.add(edge.parent)
        return chain

    def _chain(self, children: Iterable[str], stamp: int, target: str, source: str) -> Transform:
        """ancestor ← first child, through each child's edge in turn up the tree."""
        out = Transform.identity()
        for child in children:
            out = self._sample(child, stamp, target, source).compose(out)
        return out

    def _sample(self, child: str, stamp: int, target: str, source: str) -> Transform:
        """parent ← child at ``stamp``: static, exact at a sample, else interpolated between the two around it."""
        edge = self._edges[child]
        if edge.static is not None:
            return edge.static
        stamps = edge.stamps
        if stamp < stamps[0] - self.extrapolation_ns or stamp > stamps[-1] + self.extrapolation_ns:
            before = stamp < stamps[0]
            gap = stamps[0] - stamp if before else stamp - stamps[-1]
            raise TransformError(
                f"no transform {source!r} → {target!r} at {stamp} ns: {edge.parent!r} → {child!r} is known from {stamps[0]} to "
                f"{stamps[-1]} ns, {gap} ns ({gap / NS_PER_S:.3f} s) {'before its first' if before else 'after its last'} sample"
            )
        i = bisect.bisect_left(stamps, stamp)
        if i < len(stamps) and stamps[i] == stamp:
            return Transform(edge.samples[i][1], edge.samples[i][0])
        if i == 0 or i == len(stamps):  # within extrapolation_ns of an end: that end's sample
            translation, rotation = edge.samples[0 if i == 0 else -1]
            return Transform(rotation, translation)
        (t0, r0), (t1, r1) = edge.samples[i - 1], edge.samples[i]
        ratio = (stamp - stamps[i - 1]) / (stamps[i] - stamps[i - 1])
        rotation = Slerp([0.0, 1.0], Rotation.concatenate([r0, r1]))([ratio])[0]
        return Transform(rotation, t0 + ratio * (t1 - t0))
