"""The frame's path, with no socket: a frame in, every person in it with their orientation, place
and goal out, and over a stream, their tracks.

Owns the networks loaded from the settings (``networks``), the one perception path of a frame
(``perceiver``: perception, then each person placed by the planner), a stream's scheduler and
landmark budget (``scheduling``) and a stream's frames with their configuration (``stream``). Works
on plain domain types; its settings arrive as the groups it needs. May import ``config``,
``perception``, ``tracking``, ``planning`` and ``facing.core``; serving, robots and the
benchmarks build on it.
"""
