"""The report's interactive viewer in a real browser (headless Chromium from the system packages,
driven by selenium): the page loads with no console error, the skeleton is drawn (pixels of the
limb colours in a screenshot of its canvas), scrubbing and clicking move the cursor, a stride row
jumps to its stride, playing advances the frame. Skipped where no browser is installed.

MKMQUAD_VIEWER_SCREENSHOT=path keeps the screenshot (docs/viewer.png is made so)."""

from __future__ import annotations

import io
import os
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest
from testdata import DOG_SAMPLE
from typer.testing import CliRunner

from mkmquad_cli.cli.app import app

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
DRIVER = shutil.which("chromedriver")
webdriver = pytest.importorskip("selenium.webdriver", reason="selenium is not installed")
pytestmark = [pytest.mark.skipif(not (CHROMIUM and DRIVER), reason="no chromium/chromedriver "
                                 "installed (apt-get install chromium chromium-driver)"),
              pytest.mark.slow]


@pytest.fixture(scope="module")
def browser():
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    profile = tempfile.mkdtemp(prefix="mkmquad-chromium-")
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                "--disable-background-networking", "--disable-component-update",
                "--disable-sync", "--no-first-run", "--window-size=1400,1000",
                f"--user-data-dir={profile}"):
        opts.add_argument(arg)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    drv = webdriver.Chrome(service=Service(DRIVER), options=opts)
    try:
        yield drv
    finally:
        drv.quit()
        shutil.rmtree(profile, ignore_errors=True)


@pytest.fixture(scope="module")
def page(tmp_path_factory, browser):
    out = tmp_path_factory.mktemp("viewer")
    res = CliRunner().invoke(app, ["analyze", str(DOG_SAMPLE), "-o", str(out), "--format", "html"])
    assert res.exit_code == 0, res.output
    html = out / "report.html"
    browser.get(html.as_uri())
    for _ in range(100):
        if browser.execute_script("return !!window.mkmViewer"):
            break
        time.sleep(0.1)
    return browser, html


def _state(drv):
    return drv.execute_script("return window.mkmViewer.state()")


def _limb_pixels(png: bytes) -> dict[str, int]:
    from PIL import Image

    img = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)
    out = {}
    for k, hexc in {"LF": "1f77b4", "RF": "d62728", "LH": "2ca02c", "RH": "ff7f0e"}.items():
        rgb = np.array([int(hexc[i:i + 2], 16) for i in (0, 2, 4)])
        out[k] = int((np.abs(img - rgb).sum(axis=-1) < 40).sum())
    return out


def test_the_page_is_self_contained_and_loads_without_console_errors(page):
    drv, html = page
    text = html.read_text()
    assert "<script src" not in text and "http://" not in text.split("<script>")[-1]
    assert "https://" not in text.split("<script>")[-1]
    errors = [e for e in drv.get_log("browser") if e["level"] in ("SEVERE", "ERROR")]
    assert not errors, errors


def test_the_skeleton_is_drawn(page):
    drv, _ = page
    drv.execute_script("window.mkmViewer.seek(300)")
    st = _state(drv)
    assert st["drawn"] > 20  # bones and feet actually drawn
    assert st["video"] is None  # a BVH: the 3-D skeleton, no video frame
    canvas = drv.find_element("id", "mkm-skel")
    png = canvas.screenshot_as_png
    pixels = _limb_pixels(png)
    assert all(n > 30 for n in pixels.values()), pixels  # every leg in its colour
    keep = os.environ.get("MKMQUAD_VIEWER_SCREENSHOT")
    if keep:
        box = drv.find_element("id", "mkm-viewer")
        drv.execute_script("arguments[0].scrollIntoView()", box)
        box.screenshot(keep)


def test_scrubbing_and_clicking_the_strip_move_the_cursor(page):
    drv, _ = page
    drv.execute_script("window.mkmViewer.seek(0)")
    x0 = float(drv.find_element("id", "mkm-strip").get_attribute("data-cursor-x"))
    scrub = drv.find_element("id", "mkm-scrub")
    drv.execute_script("arguments[0].value = 400; arguments[0].dispatchEvent(new Event('input'))",
                       scrub)
    st = _state(drv)
    assert st["frame"] == 400 and st["cursorX"] > x0 + 100
    strip = drv.find_element("id", "mkm-strip")
    from selenium.webdriver.common.action_chains import ActionChains

    # The strip maps frames 0..548 to x = 28..716 of its 720 px: a click a quarter of the way
    # along lands near frame 137.
    w = strip.size["width"]
    ActionChains(drv).move_to_element_with_offset(strip, int(-w / 2 + 28 + (w - 32) * 0.25),
                                                  0).click().perform()
    assert abs(_state(drv)["frame"] - 548 * 0.25) < 548 * 0.02


def test_a_stride_row_jumps_to_its_stride_and_play_advances(page):
    drv, _ = page
    row = drv.find_element("css selector", "tr[data-stride='6']")
    drv.execute_script("arguments[0].click()", row)
    st = _state(drv)
    assert st["frame"] == 402 and st["loop"] == [402, 432]  # trot stride 6: frames 402-432
    assert "current" in row.get_attribute("class")
    info = drv.find_element("id", "mkm-info").text
    assert "stride 6" in info and "trot" in info
    drv.execute_script("window.mkmViewer.play(true)")
    time.sleep(0.6)
    drv.execute_script("window.mkmViewer.play(false)")
    st = _state(drv)
    assert 402 <= st["frame"] < 432 and st["frame"] != 402  # moved, looping inside the stride


# A 2-D track over its video: a synthetic trot filmed by a panning camera (tests/video_track.py,
# made here: its screenshot is docs/viewer_video.png), and the DeepLabCut horse with the video it
# was made from (shared data, no licence: read from that folder, never copied into the repo).
BOB = "horse_dlc/20210201 Bob walk_28_1612213393134"


def _open(browser, track, out, *extra):
    res = CliRunner().invoke(app, ["analyze", str(track), "-o", str(out), "--format", "html",
                                   *extra])
    assert res.exit_code == 0, res.output
    browser.get((out / "report.html").as_uri())
    for _ in range(100):
        if browser.execute_script("return !!window.mkmViewer"):
            break
        time.sleep(0.1)
    return out / "report.html"


def _frame_under_points(drv, video, frame: int, shown: int, width: int, height: int):
    """Seek to ``frame``: the canvas shows kept frame ``shown``, and its picture is the video's
    frame (decoded here with OpenCV, compared pixel by pixel over the top of the picture, where
    no keypoint is), letterboxed; the legs are drawn over it in their colours."""
    import cv2
    from PIL import Image

    drv.execute_script(f"window.mkmViewer.seek({frame})")
    for _ in range(50):  # the JPEG decodes asynchronously
        st = _state(drv)
        if st["video"]["shown"] != "":
            break
        time.sleep(0.1)
    assert st["video"]["shown"] == str(shown), st
    errors = [e for e in drv.get_log("browser") if e["level"] in ("SEVERE", "ERROR")]
    assert not errors, errors
    png = drv.find_element("id", "mkm-skel").screenshot_as_png
    shot = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(float)
    cap = cv2.VideoCapture(str(video))
    cap.set(cv2.CAP_PROP_POS_FRAMES, frame)
    ok, picture = cap.read()
    cap.release()
    assert ok
    b = (shot.shape[1] - 720) // 2  # the canvas is 720 x 360 inside a 1-px border
    shot = shot[b:shot.shape[0] - b, b:shot.shape[1] - b]
    h, w = shot.shape[:2]
    s = min(w / width, h / height)
    fw, fh = round(width * s), round(height * s)
    ox, oy = (w - fw) // 2, (h - fh) // 2
    want = cv2.cvtColor(cv2.resize(picture, (fw, fh), interpolation=cv2.INTER_AREA),
                        cv2.COLOR_BGR2RGB).astype(float)
    got = shot[oy:oy + fh, ox:ox + fw]
    band = slice(int(0.08 * fh), int(0.3 * fh))  # the top of the picture: no keypoint there
    assert np.abs(got[band] - want[band]).mean() < 20
    if want[band].std() > 5:
        assert np.corrcoef(got[band].ravel(), want[band].ravel())[0, 1] > 0.9
    if ox > 2:
        assert shot[:, : ox - 2].mean() < 10  # letterbox black, outside the picture
    pixels = _limb_pixels(png)
    assert sum(n > 15 for n in pixels.values()) >= 3, pixels  # the legs drawn over it
    return st


def test_the_keypoints_are_drawn_over_the_frame_of_a_synthetic_video(tmp_path, browser):
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from video_track import HEIGHT, WIDTH, write_video_track

    track, video = write_video_track(tmp_path / "clip")
    html = _open(browser, track, tmp_path / "report")
    assert html.stat().st_size < 3_000_000
    st = _frame_under_points(browser, video, 60, 20, WIDTH, HEIGHT)  # 30 fps: one in 3 kept
    assert st["video"]["kept"] >= 40
    keep = os.environ.get("MKMQUAD_VIEWER_VIDEO_SCREENSHOT")
    if keep:
        box = browser.find_element("id", "mkm-viewer")
        browser.execute_script("arguments[0].scrollIntoView()", box)
        box.screenshot(keep)
    _open(browser, track, tmp_path / "none", "--no-video")
    assert _state(browser)["video"] is None  # --no-video: the points alone


def test_the_keypoints_are_drawn_over_the_frame_of_the_dlc_horse(tmp_path, browser):
    from testdata import shared_file

    h5 = shared_file(BOB + "DLC_resnet101_Main_Model_FullResNov1shuffle1_1030000.h5")
    video = shared_file(BOB + ".avi")
    html = _open(browser, h5, tmp_path)
    assert html.stat().st_size < 3_000_000
    st = _frame_under_points(browser, video, 20, 10, 2208, 1242)  # 15 fps: one in 2 kept
    assert st["video"]["kept"] >= 20
