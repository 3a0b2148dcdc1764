"""Where robots meet Facing, in ROS 2's own terms: bags in and out (``bag``, with ``rosbags``) and a
live node on a robot's DDS graph (``ros2``, with Cyclone DDS, no ROS installation).

Both run their frames through the frame path's stream (``facing.service.frames.stream``) exactly as
a WebSocket stream's would, place people with the camera's mount and the robot's pose at each
frame's stamp (``situation``, from tf: ``transforms``), and answer with the same messages
(``answers``), whose types come from the interface package's ``.msg`` files (``interfaces``;
``ros/facing_msgs`` in the repository) and whose QoS follow ROS 2's conventions (``qos``). May
import ``frames``, ``foxglove``, ``config``, the perception, tracking and planning rooms and
``facing.core``; never serving.
"""
