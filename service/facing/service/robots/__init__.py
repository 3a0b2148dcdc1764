"""Where robots' own formats meet Facing: ROS 2 bags in and out (``rosbags``).

A bag's frames go through the frame path's stream (``facing.service.frames.stream``) exactly as a
WebSocket stream's would, and may be shown on the Foxglove view. May import ``frames``,
``foxglove``, ``config``, the perception, tracking and planning rooms and ``facing.core``; never
serving.
"""
