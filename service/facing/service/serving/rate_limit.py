"""A stream's frame-rate limit: a token bucket, so that the limit holds on average, not frame by frame.

A minimum gap between frames refuses a client that keeps to the rate: frames that leave it
evenly spaced arrive bunched whenever the network or the server's own event loop holds them up,
and a client at exactly the limit loses a third of its frames to jitter. The bucket holds
``burst`` frames and refills at ``fps``: a client that sends at most ``fps`` frames a second is
never refused unless its frames are held up by more than ``(burst - 1) / fps`` seconds, and over
any window of t seconds at most ``burst + fps · t`` frames get through.
"""

from __future__ import annotations


class FrameRateLimit:
    def __init__(self, fps: float, burst: int) -> None:
        if fps <= 0 or burst < 1:
            raise ValueError(f"a rate limit needs fps > 0 and burst >= 1, not {fps} and {burst}")
        self.fps = fps
        self.burst = burst
        self.tokens = float(burst)
        self.last_s: float | None = None

    def admit(self, now_s: float) -> bool:
        """Whether a frame arriving at ``now_s`` (a monotonic clock, never going back) gets through."""
        if self.last_s is not None:
            self.tokens = min(float(self.burst), self.tokens + (now_s - self.last_s) * self.fps)
        self.last_s = now_s
        # A hair of slack so that frames spaced exactly 1/fps apart are not refused by rounding.
        if self.tokens >= 1.0 - 1e-9:
            self.tokens -= 1.0
            return True
        return False
