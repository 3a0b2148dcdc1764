"""The limits in front of a socket's messages, with no socket: the message rate, the replies to
refusals and the refusals a client may earn (the same on a real server: tests/integration/test_attacks_stream.py)."""

from __future__ import annotations

from facing.service.config.settings import LimitSettings, StreamSettings
from facing.service.serving.stream import REFUSAL_REPLIES_PER_S, MessageGuard


def test_messages_over_the_rate_are_refused_and_a_second_later_admitted() -> None:
    guard = MessageGuard.of(LimitSettings(ws_max_messages_per_s=100), StreamSettings())
    assert all(guard.messages.admit(0.0) for _ in range(100))  # a second's worth at once
    assert not guard.messages.admit(0.0)
    assert guard.messages.admit(0.011)  # one more each 1/100 s


def test_replies_to_refusals_are_rate_limited_and_the_rest_counted_in_the_next() -> None:
    guard = MessageGuard.of(LimitSettings(ws_max_protocol_errors=20), StreamSettings())
    sent = [guard.reply("no", now=0.0) for _ in range(1000)]
    assert sum(text is not None for text in sent) == 20 and guard.unanswered == 980
    later = guard.reply("no", now=1.0)
    assert later is not None and "980 refusals before this one were not answered" in later and guard.unanswered == 0
    # Over ten seconds of a flood, at most the burst and a few a second are answered.
    answered = sum(guard.reply("no", now=1.0 + k / 1000) is not None for k in range(10_000))
    assert answered <= REFUSAL_REPLIES_PER_S * 11  # ten seconds of refill and the second before


def test_a_client_earns_ws_max_protocol_errors_refusals_then_no_more_and_is_forgiven_slowly() -> None:
    guard = MessageGuard.of(LimitSettings(ws_max_protocol_errors=20), StreamSettings())
    assert all(guard.errors.admit(0.0) for _ in range(20))
    assert not guard.errors.admit(0.0)  # the 21st: the session closes the stream with 1008
    assert guard.errors.admit(3.1)  # one forgiven each 3 s (twenty a minute)


def test_a_client_keeping_to_the_frame_rate_with_headers_is_never_over_the_message_rate() -> None:
    guard = MessageGuard.of(LimitSettings(ws_max_messages_per_s=120), StreamSettings(max_fps=100))
    # 100 frames a second, each after its header, for ten seconds.
    assert all(guard.messages.admit(k / 200) for k in range(2000))
