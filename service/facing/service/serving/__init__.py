"""Serving: how clients reach Facing, transport only.

Owns what the server holds (``runtime``: the networks, the stored maps, the frame slots, the
Foxglove view), the REST schemas (``schemas``, ``plan_schemas``), the WebSocket stream's session
(``stream``), its typed messages (``protocol``) and rate limit (``rate_limit``), logs and metrics,
the HTTP layer in ``http/`` (the app, a router per resource, the key, the counting and the body
limit, errors → status codes) and the live page in ``static/``. A frame's path is the frames
room's; serving converts its answers to the wire. Nothing imports serving but the entry points.
"""
