"""ROS 2's QoS conventions for Facing's topics, in the two forms they are used: Cyclone DDS
policies for the live node, and ``rosbags``' profiles for the bags it writes (``ros2 bag play``
republishes a topic with the profile its bag offers).

- ``SENSOR_DATA`` (rclcpp's ``SensorDataQoS``: best effort, keep last 5, volatile) for camera
  images: a late frame is worth less than the next one, and a best-effort reader also matches a
  reliable camera driver.
- ``RELIABLE`` (rclcpp's default: reliable, keep last 10, volatile) for Facing's answers and
  ``/tf``: every answer reaches a subscriber that keeps up.
- ``LATCHED`` (tf2's static broadcaster: reliable, keep last 1, transient local) for
  ``/tf_static`` and ``CameraInfo``: a subscriber that joins later still gets the last one.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime


@dataclass(frozen=True)
class Profile:
    reliable: bool
    depth: int
    transient_local: bool

    def dds(self, ignore_local: bool = False) -> Any:
        """Cyclone DDS's QoS of this profile; ``ignore_local``: a reader that does not read what its
        own participant writes (the node reads /tf and writes people's frames to it)."""
        from cyclonedds.core import Policy
        from cyclonedds.core import Qos as DdsQos
        from cyclonedds.util import duration

        reliability = Policy.Reliability.Reliable(duration(milliseconds=100)) if self.reliable else Policy.Reliability.BestEffort
        durability = Policy.Durability.TransientLocal if self.transient_local else Policy.Durability.Volatile
        policies = [reliability, durability, Policy.History.KeepLast(self.depth)]
        return DdsQos(*policies, Policy.IgnoreLocal.Participant) if ignore_local else DdsQos(*policies)

    def bag(self) -> Qos:
        """The profile a bag's topic offers (zero durations: the middleware's default, unbounded)."""
        unset = QosTime(0, 0)
        return Qos(
            QosHistory.KEEP_LAST,
            self.depth,
            QosReliability.RELIABLE if self.reliable else QosReliability.BEST_EFFORT,
            QosDurability.TRANSIENT_LOCAL if self.transient_local else QosDurability.VOLATILE,
            unset,
            unset,
            QosLiveliness.AUTOMATIC,
            unset,
            False,
        )


SENSOR_DATA = Profile(reliable=False, depth=5, transient_local=False)
RELIABLE = Profile(reliable=True, depth=10, transient_local=False)
LATCHED = Profile(reliable=True, depth=1, transient_local=True)
# tf2's listener keeps 100 static messages: one per broadcaster that ever published.
LATCHED_READER = Profile(reliable=True, depth=100, transient_local=True)
