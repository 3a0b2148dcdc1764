"""The live Foxglove view of every stream and of the bag command, and its MCAP recording: pure
functions from a stream's plain answers to Foxglove's messages (``scene``) and the server that
publishes them (``view``). May import ``frames``, ``config``, the domain rooms, ``facing.core``
and the client's label layout; serving and robots publish to it.
"""
