"""The API's own documentation works offline, and /metrics names every route and counts every person."""

from __future__ import annotations

import json
import re
import time

import httpx
import pytest
from websockets.sync.client import connect

from tests.frames import encode, frame_rgb
from tests.metrics import metric

pytestmark = pytest.mark.slow


def test_the_docs_page_loads_its_assets_from_this_server(http: httpx.Client) -> None:
    page = http.get("/docs")
    assert page.status_code == 200
    sources = re.findall(r'(?:src|href)="([^"]+)"', page.text)
    assert sources and all(s.startswith("/") for s in sources), sources  # nothing from a CDN
    for source in sources:
        asset = http.get(source)
        assert asset.status_code == 200 and len(asset.content) > 1000, source
    assert "'/openapi.json'" in page.text or '"/openapi.json"' in page.text


def test_metrics_name_every_route_and_count_the_persons_of_streams(http: httpx.Client, server_url: str) -> None:
    for path in ("/docs", "/openapi.json", "/static/index.html", "/no/such/route"):
        http.get(path)
    before = http.get("/metrics").text
    with connect(server_url.replace("http", "ws") + "/v1/stream", max_size=None) as ws:
        for _ in range(3):
            time.sleep(0.05)
            ws.send(encode(frame_rgb()))
            answer = json.loads(ws.recv(timeout=30))
            assert answer["type"] == "result" and answer["persons"], answer
    after = http.get("/metrics").text
    assert metric(after, "facing_requests_total", route="/docs", status="200") >= 1
    assert metric(after, "facing_requests_total", route="/openapi.json", status="200") >= 1
    assert metric(after, "facing_requests_total", route="/static/{path}", status="200") >= 1
    assert metric(after, "facing_requests_total", route="unmatched", status="404") >= 1
    # The three frames' persons, counted as REST's are (a stream of 800 frames once left the counter at 16).
    assert metric(after, "facing_persons_total") - metric(before, "facing_persons_total") >= 3
