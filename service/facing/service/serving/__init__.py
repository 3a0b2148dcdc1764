"""Serving: what the server holds and how clients reach it.

Owns the one settings object (``settings``), the networks built from it (``detectors``,
``runtime``), the one path from a frame to its answer (``perceiver``: perception, then floor
positions and plans), the maps a server keeps (``maps``), the REST schemas (``schemas``,
``plan_schemas``), the WebSocket stream (``stream``, its typed messages ``protocol``, its landmark
budget ``stream_budget``, its rate limit ``rate_limit``), logs and metrics, and the HTTP layer in
``http/``. May import every room and ``facing.core``; nothing imports it but the entry points.
"""
