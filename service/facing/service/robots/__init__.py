"""Where robots' own formats meet Facing: ROS 2 bags in and out (``rosbags``).

May import facing.core and the perception, tracking and planning rooms; not serving's HTTP layer.
"""
