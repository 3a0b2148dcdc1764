"""A stream's waiting slot, with no socket: the latest frame wins, the rate limit refuses and counts."""

from __future__ import annotations

from facing.service.serving.protocol import FrameHeaderMessage
from facing.service.serving.rate_limit import FrameRateLimit
from facing.service.serving.stream import FrameSlot


def test_the_latest_frame_replaces_the_one_waiting_and_is_counted_dropped() -> None:
    slot = FrameSlot(FrameRateLimit(fps=30.0, burst=10))
    assert slot.offer(b"a", now=0.0) == (0, True)
    assert slot.offer(b"b", now=0.01) == (1, True)  # a waits no more: b replaced it
    frame = slot.take()
    assert frame is not None and frame.data == b"b" and frame.frame_id == 1 and slot.take() is None
    assert (slot.counts.received, slot.counts.dropped, slot.counts.rate_limited) == (2, 1, 0)


def test_a_header_describes_the_next_frame_alone() -> None:
    slot = FrameSlot(FrameRateLimit(fps=30.0, burst=10))
    slot.header = FrameHeaderMessage(type="frame", frame_id=17, timestamp=12.5)
    slot.offer(b"a", now=1.0)
    first = slot.take()
    assert first is not None and (first.frame_id, first.capture_timestamp, first.when) == (17, 12.5, 12.5)
    slot.offer(b"b", now=2.0)
    second = slot.take()
    assert second is not None and (second.frame_id, second.capture_timestamp, second.when) == (1, None, 2.0)


def test_frames_past_the_burst_are_refused_and_counted_both_ways() -> None:
    slot = FrameSlot(FrameRateLimit(fps=1.0, burst=2))
    offered = [slot.offer(b"x", now=0.0) for _ in range(4)]
    assert [taken for _, taken in offered] == [True, True, False, False]
    assert (slot.counts.received, slot.counts.dropped, slot.counts.rate_limited) == (4, 3, 2)  # one replaced, two refused
