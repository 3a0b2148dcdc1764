"""Hypothesis strategies shared by the tests that throw garbage at the server."""

from __future__ import annotations

from hypothesis import strategies as st

# Any JSON document, small: what a confused or hostile client may put in a field or a message.
JSON_VALUES = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=True) | st.text(max_size=20),
    lambda children: st.lists(children, max_size=5) | st.dictionaries(st.text(max_size=10), children, max_size=4),
    max_leaves=20,
)

# A stream's control messages: known and unknown types, each known key with any JSON value.
STREAM_CONTROL = st.fixed_dictionaries(
    {"type": st.sampled_from(["config", "frame", "dance", 3])},
    optional={
        key: JSON_VALUES
        for key in ("budget_ms", "detector", "detect_every", "camera", "robot", "map_id", "walking_fusion", "frame_id", "timestamp")
    },
)
