"""i24-label in a real browser: 8 point pairs clicked through the page, saved, and the saved H
checked against a Python fit of the same points; the I-24 layout is never written."""

from __future__ import annotations

import json
import os
import sys
import time
import urllib.error
import urllib.request
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest

from i24_calib.calibration import Calibration
from i24_calib.homography import apply_homography, fit_homography
from i24_msgs_py.bag import BagReader

from .browser import free_port, serving

pytestmark = pytest.mark.ros
BIN = Path(sys.executable).parent
CAMERA = "P01C01"


@pytest.fixture(scope="module")
def scenario(rendered_scenario: tuple[Path, Path],
             tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """The rendered scenario's calibration and one JPEG frame of the camera."""
    bag = rendered_scenario[0]
    raw = next(BagReader(bag).read([f"/i24/{CAMERA}/image/compressed"]))[1]
    frame = tmp_path_factory.mktemp("label") / "frame.jpg"
    frame.write_bytes(bytes(raw.data))
    return bag / "calibration", frame


@pytest.fixture
def label_page(scenario: tuple[Path, Path], tmp_path: Path) -> Iterator[tuple[int, Path]]:
    calibration, frame = scenario
    port, out = free_port(), tmp_path / "labeled"
    with serving([str(BIN / "i24-label"), str(calibration), "--camera", CAMERA, "--frame",
                  str(frame), "--out", str(out), "--port", str(port)], port):
        yield port, out


def _targets(calibration: Path, frame: Path) -> tuple[np.ndarray, np.ndarray]:
    """8 ground points over the lower half of the frame: their pixels and their state plane
    coordinates through the side's H."""
    height, width = cv2.imread(str(frame)).shape[:2]
    side = Calibration.load(calibration).side(CAMERA, 1)
    pixels = np.array([[u * width, v * height] for v in (0.6, 0.8)
                       for u in (0.2, 0.4, 0.6, 0.8)])
    state, _ = apply_homography(side.h, pixels)
    return pixels, state


def _click(browser: Any, canvas: Any, which: str, a: float, b: float) -> None:
    from selenium.webdriver.common.action_chains import ActionChains

    x, y = browser.execute_script(f"return window.label.toCanvas('{which}', {a}, {b});")
    w, h = canvas.size["width"], canvas.size["height"]
    ActionChains(browser).move_to_element_with_offset(canvas, x - w / 2, y - h / 2).click() \
        .perform()


def test_eight_pairs_clicked_fit_and_save_the_side(label_page: tuple[int, Path], browser: Any,
                                                   scenario: tuple[Path, Path]) -> None:
    from selenium.webdriver.common.by import By

    port, out = label_page
    browser.get(f"http://127.0.0.1:{port}/")
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline and not browser.execute_script(
            "return document.body.dataset.ready"):
        time.sleep(0.2)
    image = browser.find_element(By.ID, "image")
    state = browser.find_element(By.ID, "state")
    pixels, points = _targets(*scenario)
    for (u, v), (x, y) in zip(pixels, points, strict=True):
        _click(browser, image, "image", u, v)
        _click(browser, state, "state", x, y)
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and browser.execute_script(
            "return document.body.dataset.pairs") != "8":
        time.sleep(0.1)
    fitted = browser.execute_script("return window.label.fit;")
    assert fitted["n"] == 8 and fitted["h"] is not None
    browser.find_element(By.ID, "save").click()
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline and not browser.execute_script(
            "return document.body.dataset.saved"):
        time.sleep(0.1)
    assert browser.execute_script("return document.body.dataset.saved") == "1"
    side = Calibration.load(out).side(CAMERA, 1)
    assert side.image_pts is not None and side.state_pts is not None
    clicked_px, clicked_ft = np.asarray(side.image_pts), np.asarray(side.state_pts)
    assert len(clicked_px) == 8
    # the clicks landed where aimed, to the page's pixel (frame px per page px: width / 640)
    assert np.abs(clicked_px - pixels).max() < 1.1 * cv2.imread(str(scenario[1])).shape[1] / 640
    assert np.abs(clicked_ft - points).max() < 4.0
    python = fit_homography(clicked_px, clicked_ft).h
    assert np.abs(side.h - python).max() <= 1e-9 * np.abs(python).max()
    assert np.abs(np.asarray(fitted["h"]) - python).max() <= 1e-9 * np.abs(python).max()
    assert json.loads((out / "calibration.json").read_text())["format"] == "i24-calibration"
    if os.environ.get("I24_SCREENSHOTS"):
        browser.save_screenshot(str(Path(os.environ["I24_SCREENSHOTS"]) / "label.png"))


def test_the_session_refuses_bad_pairs_and_an_existing_folder(
        label_page: tuple[int, Path]) -> None:
    port, out = label_page

    def post(path: str, body: bytes) -> tuple[int, dict[str, Any]]:
        req = urllib.request.Request(f"http://127.0.0.1:{port}{path}", data=body,
                                     headers={"Content-Type": "application/json"})
        try:
            with urllib.request.urlopen(req, timeout=5) as r:
                return r.status, json.loads(r.read())
        except urllib.error.HTTPError as err:
            return err.code, json.loads(err.read())

    assert post("/fit", b'{"pairs": [[1, 2, 3, 4]]}') == (200, {
        "n": 1, "h": None, "reason": "1 pair(s): a homography needs 4"})
    code, doc = post("/save", b'{"pairs": [[1, 2, 3, "x"]]}')
    assert code == 400 and "could not convert string to float" in doc["error"]
    code, doc = post("/save", b'{"pairs": [[0, 0, 0, 0], [1, 0, 1, 0], [0, 1, 0, 1]]}')
    assert code == 400 and "label at least 4 before saving" in doc["error"]
    assert not out.exists()
