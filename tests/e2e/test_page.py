"""The live page in a real browser: headless Chromium (Debian's) fed a fake camera made from vtest.avi.

Chromium plays a Y4M file as its webcam; the page streams it to a real server over the
WebSocket and draws the answers. The test waits for answers and overlays and saves a screenshot.
"""

from __future__ import annotations

import base64
import shutil
from collections.abc import Iterator
from pathlib import Path

import cv2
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
    pytest.fail("Chromium is missing: apt-get install -y chromium (the README's test command does it)")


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
