"""The service: rooms with arrows one way, top to bottom (``tests/test_imports.py`` enforces them).

- ``serving``: transport only: HTTP and WebSocket, wire schemas, metrics, the key, the live page.
  ``robots``: ROS 2 bags in and out (``rosbags``, the ``robots`` extra). Nothing imports either.
- ``foxglove``: the live Foxglove view, which serving's streams and the bag command publish to.
- ``frames``: a frame's path with no socket: the networks, the perceiver, a stream's scheduler
  and frames. Serving, robots and the benchmarks build on it.
- ``config``: the one settings object, which every room above reads by its groups.
- ``perception``: people and which way they face, from a frame; ``tracking``: people over frames;
  ``planning``: where the robot should go. These three import ``facing.core`` alone.
- ``models/``: the networks the service serves, with their cards.

``python -m facing.service`` (``__main__``) starts the server; ``healthcheck`` is the container's probe.
Nothing here imports torch or training code.
"""
