"""The service: five rooms, with arrows one way (``tests/test_imports.py`` enforces them).

- ``serving``: the HTTP and WebSocket layer, the stream, the settings and what the server holds;
  it may import every other room.
- ``perception``: people and which way they face, from a frame; ``tracking``: people over frames;
  ``planning``: where the robot should go. These three import ``facing.core`` alone, not each other
  and not ``serving``.
- ``robots``: robots' own formats (ROS 2 bags with ``rosbags``, the ``robots`` extra); it may import
  every room but serving's HTTP layer, and none imports it.
- ``models/``: the networks the service serves, with their cards.

``python -m facing.service`` (``__main__``) starts the server; ``healthcheck`` is the container's probe.
Nothing here imports torch or training code.
"""
