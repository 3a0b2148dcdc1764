"""SIGTERM while requests are in flight: they finish, new ones are refused, the process exits cleanly."""

from __future__ import annotations

import signal
import time
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait

import httpx
import pytest

from tests.frames import encode, frame_rgb
from tests.integration.conftest import start_server, wait_ready

pytestmark = pytest.mark.slow


def test_sigterm_lets_in_flight_requests_finish_and_refuses_new_ones() -> None:
    # One frame analysed at a time: when the first of six answers, the other five are still in
    # flight, however fast the machine, and the signal comes then.
    process, url = start_server(["--limits.max-concurrent-frames", "1"])
    wait_ready(process, url)
    jpeg = encode(frame_rgb())

    def post() -> tuple[int, float]:
        with httpx.Client(timeout=60) as client:
            status = client.post(f"{url}/v1/frames", content=jpeg, headers={"Content-Type": "image/jpeg"}).status_code
        return status, time.monotonic()

    with ThreadPoolExecutor(6) as pool:
        in_flight = [pool.submit(post) for _ in range(6)]
        wait(in_flight, return_when=FIRST_COMPLETED)
        signalled = time.monotonic()
        process.send_signal(signal.SIGTERM)
        time.sleep(0.5)
        with pytest.raises(httpx.TransportError):
            httpx.post(f"{url}/v1/frames", content=jpeg, headers={"Content-Type": "image/jpeg"}, timeout=5)
        answers = [f.result(timeout=60) for f in in_flight]
    assert [status for status, _ in answers] == [200] * 6
    assert sum(done > signalled for _, done in answers) >= 4, "the signal came after the requests had finished: nothing was in flight"
    assert process.wait(timeout=30) in (0, -signal.SIGTERM)
