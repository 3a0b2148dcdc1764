"""The live page in a real browser: headless Chromium (Debian's) fed a fake camera made from vtest.avi.

Chromium plays a Y4M file as its webcam; the page streams it to a real server over the
WebSocket and draws the answers. The test waits for answers and overlays and saves a screenshot.
"""

from __future__ import annotations

import base64
import json
import shutil
import time
from collections.abc import Iterator
from pathlib import Path

import cv2
import httpx
import pytest
from playwright.sync_api import Browser, sync_playwright

from facing.model import pets

pytestmark = pytest.mark.slow
REPO = Path(__file__).resolve().parents[2]
SCREENSHOT = REPO / "runs" / "e2e" / "page.png"


def chromium_executable() -> str:
    # Debian's /usr/bin/chromium is a wrapper script; Playwright wants the binary itself.
    for candidate in ("/usr/lib/chromium/chromium", shutil.which("chromium") or ""):
        if candidate and Path(candidate).is_file():
            return candidate
    pytest.fail("Chromium is missing: apt-get install -y chromium (scripts/test does it)")


def write_y4m(path: Path, frames: int = 60, size: tuple[int, int] = (640, 480)) -> Path:
    """vtest.avi's first frames as a Y4M file (YUV 4:2:0), the format Chromium's fake camera plays."""
    capture = cv2.VideoCapture(str(pets.default_video_path()))
    with path.open("wb") as out:
        out.write(f"YUV4MPEG2 W{size[0]} H{size[1]} F7:1 Ip A1:1 C420jpeg\n".encode())
        for _ in range(frames):
            ok, frame = capture.read()
            if not ok:
                break
            out.write(b"FRAME\n" + cv2.cvtColor(cv2.resize(frame, size, interpolation=cv2.INTER_AREA), cv2.COLOR_BGR2YUV_I420).tobytes())
    capture.release()
    return path


@pytest.fixture(scope="module")
def browser(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Browser]:
    camera = write_y4m(tmp_path_factory.mktemp("camera") / "vtest.y4m")
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(
            executable_path=chromium_executable(),
            headless=True,
            args=[
                "--no-sandbox",
                "--disable-gpu",
                "--disable-background-networking",
                "--use-fake-device-for-media-stream",
                "--use-fake-ui-for-media-stream",
                f"--use-file-for-fake-video-capture={camera}",
            ],
        )
        try:
            yield browser
        finally:
            browser.close()


# Pixels drawn in the page's overlay colours: video frames hardly ever hold these exact values.
COUNT_OVERLAY_PIXELS = """() => {
  const canvas = document.getElementById("view");
  const data = canvas.getContext("2d").getImageData(0, 0, canvas.width, canvas.height).data;
  const palette = [[66, 135, 245], [245, 130, 48], [60, 180, 75], [230, 25, 75], [145, 30, 180], [70, 240, 240], [240, 50, 230], [210, 245, 60]];
  let count = 0;
  for (let i = 0; i < data.length; i += 4)
    for (const [r, g, b] of palette) if (data[i] === r && data[i + 1] === g && data[i + 2] === b) { count++; break; }
  return count;
}"""


def test_the_page_streams_the_camera_and_draws_overlays(browser: Browser, server_url: str) -> None:
    page = browser.new_page(viewport={"width": 900, "height": 760})
    errors: list[str] = []
    page.on("pageerror", lambda error: errors.append(str(error)))
    page.goto(f"{server_url}/")
    page.click("#start")
    page.wait_for_function("window.facing.answered >= 3 && window.facing.drawn > 3", timeout=90_000)
    page.wait_for_function("window.facing.lastResult && window.facing.lastResult.persons.length > 0", timeout=60_000)
    state = page.evaluate(
        "({sent: facing.sent, answered: facing.answered, persons: facing.lastResult.persons.length, age: facing.lastResult.age_ms})"
    )
    assert state["sent"] >= state["answered"] >= 3 and state["persons"] > 0 and state["age"] > 0
    assert page.evaluate(COUNT_OVERLAY_PIXELS) > 50, "no overlays on the canvas"
    assert "persons" in page.inner_text("#status")
    SCREENSHOT.parent.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(SCREENSHOT))
    assert SCREENSHOT.stat().st_size > 10_000
    page.click("#stop")
    page.wait_for_function("window.facing.closed !== null", timeout=10_000)
    assert not errors, errors


def test_the_page_stamps_each_frame_with_the_wall_clock(browser: Browser, server_url: str) -> None:
    """The frame header's ``timestamp`` is the capture time in seconds since 1970, as the stream's
    other clients' are (not seconds since the page loaded), and it only goes forward."""
    page = browser.new_page()
    sent: list[str] = []
    page.on("websocket", lambda ws: ws.on("framesent", lambda payload: sent.append(payload) if isinstance(payload, str) else None))
    try:
        page.goto(f"{server_url}/")
        before_s = time.time()
        page.click("#start")
        page.wait_for_function("window.facing.answered >= 3", timeout=90_000)
        after_s = time.time()
        page.click("#stop")
    finally:
        page.close()
    stamps = [m["timestamp"] for m in map(json.loads, sent) if m.get("type") == "frame"]
    assert len(stamps) >= 3
    # The browser's clock and this one are the machine's; a second either side for their rounding.
    assert all(before_s - 1 <= s <= after_s + 1 for s in stamps), (before_s, stamps, after_s)
    assert stamps == sorted(stamps)


def test_a_wrong_api_key_is_shown_not_crashed(browser: Browser, guarded_server: str) -> None:
    page = browser.new_page()
    page.goto(f"{guarded_server}/")
    page.fill("#key", "wrong")
    page.click("#start")
    page.wait_for_function("window.facing.closed !== null", timeout=30_000)
    assert "1008" in page.evaluate("window.facing.closed") and "closed" in page.inner_text("#status")


def test_the_page_draws_keypoints_when_the_server_gives_them(browser: Browser, movenet_server: str) -> None:
    page = browser.new_page(viewport={"width": 900, "height": 760})
    errors: list[str] = []
    page.on("pageerror", lambda error: errors.append(str(error)))
    page.goto(f"{movenet_server}/")
    page.click("#start")
    page.wait_for_function(
        "window.facing.lastResult && window.facing.lastResult.persons.some((p) => p.keypoints) && window.facing.drawn > 3", timeout=90_000
    )
    assert page.evaluate(COUNT_OVERLAY_PIXELS) > 50, "no overlays on the canvas"
    page.click("#stop")
    page.wait_for_function("window.facing.closed !== null", timeout=10_000)
    assert not errors, errors


def test_the_api_docs_render_without_internet(browser: Browser, server_url: str) -> None:
    # This machine reaches no CDN: Swagger UI renders only if the server serves its assets itself.
    page = browser.new_page()
    try:
        page.goto(f"{server_url}/docs")
        page.get_by_text("/v1/frames", exact=True).first.wait_for(timeout=30_000)
        assert page.locator(".opblock").count() >= 5
    finally:
        page.close()


def test_the_clients_annotated_webm_plays_in_the_browser(browser: Browser, tmp_path: Path) -> None:
    from facing.client.cli import video_writer

    out = tmp_path / "annotated.webm"
    writer, _ = video_writer(out, 7.0, (320, 240))
    capture = cv2.VideoCapture(str(pets.default_video_path()))
    for _ in range(14):
        writer.write(cv2.resize(capture.read()[1], (320, 240)))
    capture.release()
    writer.release()
    page = browser.new_page()
    try:
        page.set_content(
            f'<video id="v" muted preload="auto" src="data:video/webm;base64,{base64.b64encode(out.read_bytes()).decode()}"></video>'
        )
        size = page.evaluate(
            """() => new Promise((done, fail) => {
                 const video = document.getElementById("v");
                 const answer = () => done([video.videoWidth, video.videoHeight, video.duration, video.error && video.error.code]);
                 if (video.readyState >= 1 || video.error) return answer();  // loaded before this ran
                 video.onloadedmetadata = answer;
                 video.onerror = () => fail(new Error("the browser cannot play it: " + video.error.code));
                 setTimeout(() => fail(new Error("no frame in 20 s")), 20000);
               })"""
        )
    finally:
        page.close()
    assert size[:2] == [320, 240] and size[2] > 1.5


# vtest.avi's camera (PETS09, about 7 m up, looking down) at the page's 640 × 480.
PETS_CAMERA = '{"fx": 667, "fy": 667, "cx": 320, "cy": 240, "height_m": 7.0, "pitch_rad": 0.6}'
FLOOR_SCREENSHOT = REPO / "runs" / "e2e" / "page-floor.png"

COUNT_FLOOR_PIXELS = """() => {
  const canvas = document.getElementById("floor");
  const data = canvas.getContext("2d").getImageData(0, 0, canvas.width, canvas.height).data;
  const palette = [[66, 135, 245], [245, 130, 48], [60, 180, 75], [230, 25, 75], [145, 30, 180], [70, 240, 240], [240, 50, 230], [210, 245, 60]];
  const counts = { people: 0, gold: 0, mapFree: 0 };
  for (let i = 0; i < data.length; i += 4) {
    const [r, g, b] = [data[i], data[i + 1], data[i + 2]];
    if (palette.some(([pr, pg, pb]) => r === pr && g === pg && b === pb)) counts.people++;
    else if (r === 255 && g === 215 && b === 0) counts.gold++;
    else if (r === g && g === b && r >= 120 && r <= 136) counts.mapFree++;  // free cells, white at 45 % over the background
  }
  return counts;
}"""


def test_the_bird_s_eye_view_draws_people_trails_goal_second_look_and_the_map(browser: Browser, server_url: str) -> None:
    # A hall in front of the robot (x from −5 to 35 m, y ±15 m), a pillar in it 20 m ahead, beyond the people.
    width, height = 400, 300
    cells = [0] * (width * height)
    for row in range(140, 160):
        for column in range(250, 270):
            cells[row * width + column] = 100
    hall = {"resolution": 0.1, "origin": [-5.0, -15.0, 0.0], "width": width, "height": height, "data": cells}
    assert httpx.put(f"{server_url}/v1/maps/e2e-hall", json=hall, timeout=30).status_code in (200, 201)
    page = browser.new_page(viewport={"width": 1250, "height": 900})
    errors: list[str] = []
    page.on("pageerror", lambda error: errors.append(str(error)))
    try:
        page.goto(f"{server_url}/")
        page.fill("#camera", PETS_CAMERA)
        page.fill("#robot", "0,0,0")
        page.fill("#map", "e2e-hall")
        page.click("#start")
        page.wait_for_function(
            "facing.floor.arrows > 0 && facing.floor.trails > 0 && facing.floor.goal && facing.floor.secondLook && facing.floor.map",
            timeout=120_000,
        )
        counts = page.evaluate(COUNT_FLOOR_PIXELS)
        assert counts["people"] > 30 and counts["gold"] > 10 and counts["mapFree"] > 5_000, counts
        labels = page.evaluate("facing.labels")
        for i, a in enumerate(labels):  # on the camera view, no two labels print over each other
            for b in labels[i + 1 :]:
                assert not (a["x"] < b["x"] + b["w"] and b["x"] < a["x"] + a["w"] and abs(a["y"] - b["y"]) < 16), (a, b)
        FLOOR_SCREENSHOT.parent.mkdir(parents=True, exist_ok=True)
        page.screenshot(path=str(FLOOR_SCREENSHOT))
        assert FLOOR_SCREENSHOT.stat().st_size > 10_000
        page.click("#stop")
        assert not errors, errors
    finally:
        page.close()
        httpx.delete(f"{server_url}/v1/maps/e2e-hall", timeout=30)


def test_a_bad_camera_model_is_said_on_the_page(browser: Browser, server_url: str) -> None:
    page = browser.new_page()
    try:
        page.goto(f"{server_url}/")
        page.fill("#camera", "{not json")
        page.click("#start")
        page.wait_for_function("document.getElementById('status').textContent.startsWith('bad stream settings')", timeout=10_000)
    finally:
        page.close()


def test_the_page_places_labels_exactly_as_the_one_python_layout_does(browser: Browser, server_url: str) -> None:
    """page.js's placeLabels and facing.client.labels.place_labels are one layout in two languages:
    on many random crowds (ties of height and rows at the image's edge among them) both place every
    label at the same spot."""
    import random

    from facing.client.labels import place_labels

    rng = random.Random(34)
    cases = []
    for _ in range(300):
        n = rng.randint(1, 9)
        boxes = [
            [rng.choice([rng.uniform(0, 600), 100.0]), rng.uniform(0, 460), rng.uniform(10, 80), rng.choice([rng.uniform(20, 300), 120.0])]
            for _ in range(n)
        ]
        cases.append(
            {"boxes": boxes, "widths": [rng.uniform(30, 120) for _ in range(n)], "height": rng.choice([480.0, 120.0, 20.0]), "line": 16.0}
        )
    page = browser.new_page()
    try:
        page.goto(server_url + "/")
        placed_by_page = page.evaluate("(cases) => cases.map((c) => placeLabels(c.boxes, c.widths, c.height, c.line))", cases)
    finally:
        page.close()
    for case, by_page in zip(cases, placed_by_page):
        by_python = place_labels(case["boxes"], case["widths"], case["height"], case["line"])
        assert [(p.x, p.y, p.width) for p in by_python] == [(p["x"], p["y"], p["w"]) for p in by_page], case


def test_the_page_streams_with_the_key_and_never_puts_it_in_the_url(browser: Browser, guarded_server: str) -> None:
    """The key goes as a subprotocol (docs/serving.md): Chromium accepts the server's answer, and the
    URL, which uvicorn and any proxy log, holds no key."""
    page = browser.new_page()
    urls: list[str] = []
    page.on("websocket", lambda ws: urls.append(ws.url))
    try:
        page.goto(f"{guarded_server}/")
        page.fill("#key", "s3cret")
        page.click("#start")
        page.wait_for_function("window.facing.answered >= 2", timeout=90_000)
        page.click("#stop")
        page.wait_for_function("window.facing.closed !== null", timeout=10_000)
    finally:
        page.close()
    assert urls and all("s3cret" not in url and "access_token" not in url for url in urls), urls
