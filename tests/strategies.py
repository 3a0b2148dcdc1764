"""Hypothesis strategies shared by the tests that throw garbage at the server."""

from __future__ import annotations

from hypothesis import strategies as st

# Any JSON document, small: what a confused or hostile client may put in a field or a message.
JSON_VALUES = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=True) | st.text(max_size=20),
    lambda children: st.lists(children, max_size=5) | st.dictionaries(st.text(max_size=10), children, max_size=4),
    max_leaves=20,
)
