"""The stream's frame-rate limit holds on average and forgives jitter up to its burst."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from facing.service.serving.rate_limit import FrameRateLimit

fps_values = st.floats(1.0, 60.0)
bursts = st.integers(1, 20)


@given(
    fps=fps_values,
    burst=bursts,
    extra_gaps=st.lists(st.floats(0.0, 0.5), min_size=1, max_size=200),
    delay_shares=st.lists(st.floats(0.0, 1.0), min_size=200, max_size=200),
)
def test_a_client_at_the_rate_is_never_refused_when_its_frames_are_held_up_less_than_the_burst(
    fps: float, burst: int, extra_gaps: list[float], delay_shares: list[float]
) -> None:
    # Sent at most fps frames a second, each held up by up to (burst - 1) / fps on the way,
    # arriving in order (one TCP stream): the bucket lets every one through.
    sent = np.cumsum([1.0 / fps + gap for gap in extra_gaps])
    most_delay = (burst - 1) / fps
    arrived = np.maximum.accumulate(sent + np.array(delay_shares[: len(sent)]) * most_delay)
    limit = FrameRateLimit(fps, burst)
    assert all(limit.admit(float(t)) for t in arrived)


@given(fps=fps_values, burst=bursts, gaps=st.lists(st.floats(0.0, 0.2), min_size=1, max_size=300))
def test_no_window_lets_more_than_the_burst_plus_the_rate_through(fps: float, burst: int, gaps: list[float]) -> None:
    arrived = np.cumsum(gaps)
    limit = FrameRateLimit(fps, burst)
    admitted = np.array([t for t in arrived if limit.admit(float(t))])
    for i, start in enumerate(admitted):
        in_window = admitted[i:]
        assert np.all(np.arange(1, len(in_window) + 1) <= burst + fps * (in_window - start) + 1e-6)


def test_a_burst_beyond_the_bucket_is_refused_and_the_bucket_refills_at_the_rate() -> None:
    limit = FrameRateLimit(fps=10.0, burst=3)
    assert [limit.admit(0.0) for _ in range(5)] == [True, True, True, False, False]
    assert not limit.admit(0.05)  # half a token back
    assert limit.admit(0.1)


@pytest.mark.parametrize(("fps", "burst"), [(0.0, 3), (-1.0, 3), (10.0, 0)])
def test_a_limit_that_admits_nothing_is_refused(fps: float, burst: int) -> None:
    with pytest.raises(ValueError):
        FrameRateLimit(fps, burst)
