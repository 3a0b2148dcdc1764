"""SIGTERM while requests are in flight: they finish, new ones are refused, the process exits cleanly."""

from __future__ import annotations

import signal
import time
from concurrent.futures import ThreadPoolExecutor

import httpx
import pytest

from tests.frames import encode, frame_rgb
from tests.integration.conftest import start_server, wait_ready

pytestmark = pytest.mark.slow


def test_sigterm_lets_in_flight_requests_finish_and_refuses_new_ones() -> None:
    process, url = start_server([])
    wait_ready(process, url)
    jpeg = encode(frame_rgb())

    def post() -> int:
        with httpx.Client(timeout=60) as client:
            return client.post(f"{url}/v1/frames", content=jpeg, headers={"Content-Type": "image/jpeg"}).status_code

    with ThreadPoolExecutor(6) as pool:
        in_flight = [pool.submit(post) for _ in range(6)]  # six frames queue behind two cores
        time.sleep(0.3)
        process.send_signal(signal.SIGTERM)
        time.sleep(0.5)
        with pytest.raises(httpx.TransportError):
            httpx.post(f"{url}/v1/frames", content=jpeg, headers={"Content-Type": "image/jpeg"}, timeout=5)
        assert [f.result(timeout=60) for f in in_flight] == [200] * 6
    assert process.wait(timeout=30) in (0, -signal.SIGTERM)
