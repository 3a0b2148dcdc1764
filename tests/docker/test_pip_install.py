"""The image's install step (``docker/pip-install.sh``) ends a failed install with its cause.

pip meets a refused certificate, retries with warnings, and ends on "no matching distribution";
the script says the certificate error again, last, with the CA-bundle mount that fixes it. The
refusal is real: an HTTPS index on loopback whose self-signed certificate pip does not trust.
"""

from __future__ import annotations

import http.server
import os
import ssl
import subprocess
import sys
import threading
from collections.abc import Iterator
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
SCRIPT = REPO / "docker" / "pip-install.sh"


@pytest.fixture
def untrusted_index(tmp_path: Path) -> Iterator[str]:
    key, cert = tmp_path / "key.pem", tmp_path / "cert.pem"
    subprocess.run(
        ["openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-subj", "/CN=127.0.0.1", "-addext", "subjectAltName=IP:127.0.0.1"]
        + ["-keyout", str(key), "-out", str(cert), "-days", "1"],
        check=True,
        capture_output=True,
        timeout=60,
    )
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), http.server.SimpleHTTPRequestHandler)
    context = ssl.SSLContext(ssl.PROTOCOL_TLS_SERVER)
    context.load_cert_chain(cert, key)
    server.socket = context.wrap_socket(server.socket, server_side=True)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"https://127.0.0.1:{server.server_address[1]}/simple"
    finally:
        server.shutdown()
        server.server_close()


def install(tmp_path: Path, *args: str) -> subprocess.CompletedProcess[str]:
    environment = {
        **os.environ,
        "PATH": f"{Path(sys.executable).parent}:{os.environ['PATH']}",  # `python` is this venv's
        "PIP_CONFIG_FILE": os.devnull,  # this machine's own indexes and find-links stay out of it
        "PIP_FIND_LINKS": "",
        "PIP_RETRIES": "1",
        "PIP_TARGET": str(tmp_path / "target"),
    }
    return subprocess.run(["bash", str(SCRIPT), *args], capture_output=True, text=True, env=environment, timeout=120)


def test_a_refused_certificate_is_said_last_with_the_mount_that_fixes_it(tmp_path: Path, untrusted_index: str) -> None:
    done = install(tmp_path, "--index-url", untrusted_index, "six==1.16.0")
    assert done.returncode == 1
    tail = done.stderr.strip().splitlines()[-4:]
    assert "pip install failed" in done.stderr and "No matching distribution" in done.stdout + done.stderr
    assert any("CERTIFICATE_VERIFY_FAILED" in line for line in tail), tail
    assert tail[-1].strip() == "-v /etc/ssl/certs/ca-certificates.crt:/etc/ssl/certs/ca-certificates.crt:ro"


def test_a_successful_install_says_little_and_exits_zero(tmp_path: Path) -> None:
    wheel_dir = tmp_path / "wheels"
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "--no-build-isolation", "-w", str(wheel_dir), str(REPO / "client")],
        check=True,
        capture_output=True,
        timeout=300,
    )
    done = install(tmp_path, "--no-index", "--no-deps", str(next(wheel_dir.glob("*.whl"))))
    assert done.returncode == 0, done.stdout + done.stderr
    assert "Successfully installed facing-client" in done.stdout and len(done.stdout.splitlines()) <= 3
