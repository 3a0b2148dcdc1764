"""With ``server.api_key`` set, every route of a real server needs the key but the documented open
set (/healthz, /readyz, the page / and /static/*); the WebSocket takes the key from a header or a
subprotocol, never the URL, and only from the server's own origin or ``cors_origins``; CORS preflights
are answered before the key is asked; a key still put in a URL is redacted from the log."""

from __future__ import annotations

import base64
import json
import re
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
from starlette.routing import BaseRoute, Mount, Route, WebSocketRoute
from websockets.exceptions import ConnectionClosed, InvalidStatus
from websockets.sync.client import ClientConnection, connect
from websockets.typing import Origin, Subprotocol

from facing.service.config.settings import Settings
from facing.service.serving.http.app import create_app
from tests.integration.conftest import running_server

pytestmark = pytest.mark.slow

KEY = "s3cret"
ALLOWED = "http://dash.example"
# What README.md's and docs/serving.md's auth sections name as open with a key set.
OPEN = {"/healthz", "/readyz", "/", "/static/index.html", "/static/page.js", "/static/page.css", "/static/docs/swagger-ui.css"}
# The routes that OpenAPI does not list: the page, the docs and their assets.
NOT_IN_SCHEMA = {
    ("GET", "/"),
    ("GET", "/docs"),
    ("GET", "/docs/oauth2-redirect"),
    ("GET", "/redoc"),
    ("GET", "/openapi.json"),
    ("GET", "/static/index.html"),
    ("GET", "/static/page.js"),
    ("GET", "/static/page.css"),
    ("GET", "/static/docs/swagger-ui.css"),
    ("GET", "/nowhere"),  # no route: 401 still, so a caller without the key learns nothing of the routes
}


@pytest.fixture(scope="module")
def log_path(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("guarded") / "server.log"


@pytest.fixture(scope="module")
def server(log_path: Path) -> Iterator[str]:
    env = {"FACING_SERVER__API_KEY": KEY, "FACING_SERVER__CORS_ORIGINS": json.dumps([ALLOWED])}
    with running_server([], env=env, log_path=log_path) as url:
        yield url


def concrete(path: str) -> str:
    return re.sub(r"\{[^}]+\}", "x", path)


def walk(routes: list[BaseRoute]) -> Iterator[tuple[str, str]]:
    """Every (method, path template) the app routes, its included routers' and mounts' included."""
    for route in routes:
        if isinstance(route, WebSocketRoute):
            yield "WEBSOCKET", route.path
        elif isinstance(route, Route):
            yield from ((method, route.path) for method in route.methods or () if method != "HEAD")
        elif isinstance(route, Mount):
            yield "GET", route.path + "/{path}"
        elif hasattr(route, "original_router"):  # FastAPI's included router
            yield from walk(route.original_router.routes)
        else:
            raise AssertionError(f"a route this test does not know how to sweep: {route!r}")


def swept(server: str) -> set[tuple[str, str]]:
    """Every route of the server's OpenAPI schema, each method, and those it does not list."""
    schema = httpx.get(f"{server}/openapi.json", headers={"Authorization": f"Bearer {KEY}"}).json()
    in_schema = {(method.upper(), path) for path, methods in schema["paths"].items() for method in methods}
    return in_schema | NOT_IN_SCHEMA


def test_the_sweep_covers_every_route_the_app_has(server: str) -> None:
    """A route added without a place in this sweep fails here, not silently."""
    routes = set(walk(create_app(Settings()).routes))
    covered = {(m, p) for m, p in swept(server)} | {("WEBSOCKET", "/v1/stream")}
    mounts = {("GET", "/static/{path}"), ("GET", "/static/docs/{path}")}
    assert routes - mounts <= covered, routes - mounts - covered
    assert all(any(p.startswith(m[1].removesuffix("{path}")) for _, p in covered) for m in mounts & routes)


@pytest.mark.parametrize(
    "headers", [{}, {"Authorization": "Bearer wrong"}, {"Authorization": KEY}], ids=["no key", "wrong key", "no Bearer"]
)
def test_every_route_but_the_open_set_needs_the_key(server: str, headers: dict[str, str]) -> None:
    answers: dict[str, int] = {}
    for method, path in sorted(swept(server)):
        answer = httpx.request(method, f"{server}{concrete(path)}", headers=headers, timeout=30)
        answers[f"{method} {path}"] = answer.status_code
        if path in OPEN:
            assert answer.status_code == 200, (method, path, answer.status_code)
        else:
            assert answer.status_code == 401, (method, path, answer.status_code)
            assert answer.json()["error"]["code"] == "unauthorized" and answer.headers["www-authenticate"] == "Bearer"
    assert len(answers) >= 20, answers


def test_with_the_key_no_route_answers_401(server: str) -> None:
    for method, path in sorted(swept(server)):
        answer = httpx.request(method, f"{server}{concrete(path)}", headers={"Authorization": f"Bearer {KEY}"}, timeout=30)
        assert answer.status_code != 401, (method, path)
    assert httpx.get(f"{server}/metrics", headers={"Authorization": f"Bearer {KEY}"}).status_code == 200
    assert httpx.get(f"{server}/docs", headers={"Authorization": f"Bearer {KEY}"}).status_code == 200


def test_the_key_in_the_url_is_refused_saying_where_it_goes(server: str) -> None:
    refused = httpx.get(f"{server}/v1/model", params={"access_token": KEY})
    assert refused.status_code == 401 and "Authorization: Bearer KEY" in refused.json()["error"]["message"]
    assert "no longer" in refused.json()["error"]["message"]
    # With the key in its header too, the stray parameter is still refused, not ignored: the URL was logged somewhere.
    both = httpx.get(f"{server}/v1/model", params={"access_token": KEY}, headers={"Authorization": f"Bearer {KEY}"})
    assert both.status_code == 422 and "no longer" in both.json()["error"]["message"]


def ws(server: str) -> str:
    return server.replace("http://", "ws://") + "/v1/stream"


def key_protocol(key: str) -> Subprotocol:
    """What page.js offers: "bearer." and the key in base64url, unpadded."""
    return Subprotocol("bearer." + base64.urlsafe_b64encode(key.encode()).decode().rstrip("="))


def served(connection: ClientConnection) -> dict[str, Any]:
    connection.send(json.dumps({"type": "config"}))
    answer: dict[str, Any] = json.loads(connection.recv(timeout=30))
    return answer


def closed_with(server: str, **kwargs: Any) -> tuple[int, str]:
    with connect(ws(server), **kwargs) as connection, pytest.raises(ConnectionClosed) as info:
        connection.recv(timeout=10)
    assert info.value.rcvd is not None
    return info.value.rcvd.code, info.value.rcvd.reason


def test_the_stream_takes_the_key_from_a_header_or_a_subprotocol(server: str) -> None:
    with connect(ws(server), additional_headers={"Authorization": f"Bearer {KEY}"}) as connection:
        assert served(connection)["type"] == "config"
    offered = [Subprotocol("facing.v1"), key_protocol(KEY)]
    with connect(ws(server), subprotocols=offered) as connection:
        assert connection.subprotocol == "facing.v1"  # what a browser needs back; the key's protocol never echoed
        assert served(connection)["type"] == "config"


def test_the_stream_refuses_no_key_a_wrong_key_and_the_key_in_the_url(server: str) -> None:
    assert closed_with(server)[0] == 1008
    assert closed_with(server, additional_headers={"Authorization": "Bearer wrong"})[0] == 1008
    assert closed_with(server, subprotocols=[Subprotocol("facing.v1"), key_protocol("wrong")])[0] == 1008
    assert closed_with(server, subprotocols=[Subprotocol("facing.v1"), Subprotocol("bearer.%%%")])[0] == 1008
    with connect(ws(server) + f"?access_token={KEY}") as connection, pytest.raises(ConnectionClosed) as info:
        connection.recv(timeout=10)
    assert info.value.rcvd is not None and info.value.rcvd.code == 1008 and "no longer" in info.value.rcvd.reason


def test_the_stream_refuses_a_page_of_another_origin(server: str) -> None:
    key = {"Authorization": f"Bearer {KEY}"}
    for origin in ("http://evil.example", "http://127.0.0.1:1", "null"):
        with pytest.raises(InvalidStatus) as refused:
            connect(ws(server), origin=Origin(origin), additional_headers=key).close()
        assert refused.value.response.status_code == 403, origin
        body = json.loads(refused.value.response.body or b"{}")
        assert body["error"]["code"] == "forbidden_origin" and origin in body["error"]["message"], body
    own = server  # http://127.0.0.1:PORT, the page this server serves
    for origin in (own, ALLOWED):
        with connect(ws(server), origin=Origin(origin), additional_headers=key) as connection:
            assert served(connection)["type"] == "config", origin


def test_without_cors_origins_only_the_own_origin_may_stream(guarded_server: str) -> None:
    key = {"Authorization": "Bearer s3cret"}  # conftest's guarded_server: no cors_origins, one stream at a time
    with pytest.raises(InvalidStatus) as refused:
        connect(ws(guarded_server), origin=Origin(ALLOWED), additional_headers=key).close()
    assert refused.value.response.status_code == 403
    with connect(ws(guarded_server), origin=Origin(guarded_server), additional_headers=key) as connection:
        assert served(connection)["type"] == "config"


def test_a_cors_preflight_is_answered_before_the_key_is_asked(server: str) -> None:
    preflight = {"Origin": ALLOWED, "Access-Control-Request-Method": "POST", "Access-Control-Request-Headers": "authorization,content-type"}
    for path in ("/v1/frames", "/v1/model", "/v1/plan"):
        answer = httpx.options(f"{server}{path}", headers=preflight)
        assert answer.status_code == 200, (path, answer.status_code, answer.text)
        assert answer.headers["access-control-allow-origin"] == ALLOWED
    # The 401 itself carries CORS headers, so the page can read why it was refused.
    refused = httpx.get(f"{server}/v1/model", headers={"Origin": ALLOWED})
    assert refused.status_code == 401 and refused.headers["access-control-allow-origin"] == ALLOWED
    assert httpx.options(f"{server}/v1/frames", headers={**preflight, "Origin": "http://evil.example"}).status_code == 400


def test_a_key_put_in_a_url_is_never_logged(server: str, log_path: Path) -> None:
    httpx.get(f"{server}/v1/model", params={"access_token": KEY})
    httpx.get(f"{server}/static/page.js", params={"access_token": KEY})
    with connect(ws(server) + f"?access_token={KEY}") as connection, pytest.raises(ConnectionClosed):
        connection.recv(timeout=10)
    deadline = time.monotonic() + 10
    while "access_token=[redacted]" not in log_path.read_text() and time.monotonic() < deadline:
        time.sleep(0.1)
    log = log_path.read_text()
    # uvicorn logs each WebSocket with its URL, query and all: there, the key is cut.
    assert '"WebSocket /v1/stream?access_token=[redacted]"' in log, log[-3000:]
    assert KEY not in log, [line for line in log.splitlines() if KEY in line]
