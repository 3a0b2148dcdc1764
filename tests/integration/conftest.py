"""A real ``python -m facing.service`` on loopback, started once for the integration tests."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import httpx
import pytest
import uvicorn
from fastapi import FastAPI

REPO = Path(__file__).resolve().parents[2]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def start_server(
    extra_args: list[str], env: dict[str, str] | None = None, log_path: Path | None = None
) -> tuple[subprocess.Popen[bytes], str]:
    port = free_port()
    log = open(log_path, "wb") if log_path else subprocess.DEVNULL  # noqa: SIM115 - closed with the process
    process = subprocess.Popen(
        [sys.executable, "-m", "facing.service", "--server.host", "127.0.0.1", "--server.port", str(port), *extra_args],
        cwd=REPO,
        env={**os.environ, **(env or {})},
        stdout=log,
        stderr=subprocess.STDOUT,
    )
    return process, f"http://127.0.0.1:{port}"


def is_ready(url: str, timeout_s: float, gone: Callable[[], bool] = lambda: False) -> bool:
    """Whether ``url`` answers ``/readyz`` within ``timeout_s``; False at once when ``gone()`` says
    that what should answer is no longer there."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and not gone():
        try:
            if httpx.get(f"{url}/readyz", timeout=1.0).status_code == 200:
                return True
        except httpx.TransportError:
            pass
        time.sleep(0.1)
    return False


def wait_ready(process: subprocess.Popen[bytes], url: str, timeout_s: float = 60.0) -> None:
    if not is_ready(url, timeout_s, lambda: process.poll() is not None):
        if process.poll() is not None:
            raise RuntimeError(f"the server exited with {process.returncode} before it was ready")
        raise RuntimeError(f"the server at {url} was not ready within {timeout_s} s")


def stop(process: subprocess.Popen[bytes]) -> None:
    process.terminate()
    try:
        process.wait(timeout=15)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait()


@contextmanager
def running_server(extra_args: list[str], env: dict[str, str] | None = None, log_path: Path | None = None) -> Iterator[str]:
    """``python -m facing.service`` with these flags and environment, ready; stopped on leaving."""
    process, url = start_server(extra_args, env, log_path)
    try:
        wait_ready(process, url)
        yield url
    finally:
        stop(process)


@contextmanager
def serve_in_thread(app: FastAPI) -> Iterator[str]:
    """A real uvicorn server on loopback for an app built in this process (with what it was given)."""
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=free_port(), log_config=None, ws_per_message_deflate=False))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    try:
        deadline = time.monotonic() + 60
        while not server.started:
            if not thread.is_alive() or time.monotonic() > deadline:
                raise RuntimeError("the in-process server did not start")
            time.sleep(0.05)
        yield f"http://127.0.0.1:{server.config.port}"
    finally:
        server.should_exit = True
        thread.join(timeout=30)


@pytest.fixture(scope="session")
def server_url(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    log_path = tmp_path_factory.mktemp("server") / "server.log"
    process, url = start_server([], log_path=log_path)
    try:
        wait_ready(process, url)
        yield url
    finally:
        stop(process)
        # uvicorn shuts down cleanly on SIGTERM, then re-raises it, so the code is −15.
        log = log_path.read_text()
        assert process.returncode in (0, -15), log[-2000:]
        assert "Application shutdown complete" in log, log[-2000:]
        assert "Traceback" not in log, log[-4000:]


@pytest.fixture
def http(server_url: str) -> Iterator[httpx.Client]:
    with httpx.Client(base_url=server_url, timeout=60.0) as client:
        yield client


@pytest.fixture(scope="session")
def guarded_server() -> Iterator[str]:
    """A server that needs the API key 's3cret' and serves one stream at a time."""
    with running_server([], env={"FACING_SERVER__API_KEY": "s3cret", "FACING_STREAM__MAX_STREAMS": "1"}) as url:
        yield url


@pytest.fixture(scope="session")
def movenet_server() -> Iterator[str]:
    """A server that detects with the bundled MoveNet at 512 px, for PETS's small people."""
    with running_server(["--detectors.default", "movenet", "--detectors.movenet.size", "512"]) as url:
        yield url
