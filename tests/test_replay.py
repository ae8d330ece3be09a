"""The 3-D replay page: self-contained, and drawn by a real (headless) browser at two times of the cycle."""

from __future__ import annotations

import io
import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from PIL import Image  # matplotlib's dependency

from tripod_opt.analysis.metrics import analyse_gait
from tripod_opt.config.load import parse_config
from tripod_opt.experiment import prepare
from tripod_opt.motion.baseline import baseline_trajectory
from tripod_opt.outputs.replay import write_replay
from tripod_opt.testing import transfer_schedule

CHROMIUM, CHROMEDRIVER = shutil.which("chromium"), shutil.which("chromedriver")
# the flags that work on a closed network (docs/developing.md "Checks"): no first-run page, no background fetches
CHROMIUM_FLAGS = ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync",
                  "--enable-unsafe-swiftshader", "--use-angle=swiftshader", "--window-size=800,600",
                  "--host-resolver-rules=MAP * ~NOTFOUND")  # no name resolves: a page that reached out would fail


@pytest.fixture(scope="module")
def replay(tmp_path_factory) -> tuple[Path, object]:
    """The replay of the baseline on the headline schedule (a transfer before each swing)."""
    cfg = parse_config({"gait": {"phases": transfer_schedule()}, "baseline": {"schedule": "experiment"}})
    prep = prepare(cfg)
    traj = baseline_trajectory(prep.robot, prep.gait, cfg.robot.knee_branch, cfg.baseline.blend_fraction, 0.01)
    path = write_replay(tmp_path_factory.mktemp("replay") / "replay_baseline.html", prep.robot, prep.gait,
                        analyse_gait(prep.robot, "baseline", traj))
    return path, prep.gait


def test_the_page_carries_every_asset_and_names_no_address(replay):
    """One file: the viewer's script inline (no src= or href= to anything), the scene and the animation in it;
    the only URL in it is the XHTML namespace name three.js passes to createElementNS, never fetched."""
    path, gait = replay
    html = path.read_text()
    assert set(re.findall(r"https?://[^\s\"'`)]*", html)) == {"http://www.w3.org/1999/xhtml"}
    assert not re.search(r"""<(script|link|img|iframe)[^>]*\b(src|href)\s*=""", html, re.I)
    assert "MeshCat.Viewer" in html and "tripodReplay" in html
    timeline = json.loads(re.search(r"const timeline = (\{.*?\});", html).group(1))
    assert timeline["duration_s"] == pytest.approx(gait.cycle_s)
    assert [p["swing_leg"] for p in timeline["phases"]] == [p.swing_leg for p in gait.phases]


def _browser():
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    options.page_load_strategy = "none"  # the page signals itself (tripodReplay.ready)
    for flag in CHROMIUM_FLAGS:
        options.add_argument(flag)
    options.set_capability("goog:loggingPrefs", {"performance": "ALL"})
    return webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)


def _canvas(driver) -> np.ndarray:
    from selenium.webdriver.common.by import By

    png = driver.find_element(By.TAG_NAME, "canvas").screenshot_as_png
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)


@pytest.mark.skipif(CHROMIUM is None or CHROMEDRIVER is None,
                    reason="no headless browser: install Debian's chromium and chromium-driver (.ci/run does)")
def test_the_replay_draws_the_robot_in_a_headless_browser(replay, tmp_path):
    """Debian's Chromium opens the file with every host name unresolvable, draws it, and at two times of the cycle
    (mid-swing of leg 1, mid-swing of leg 3) the canvas shows the scene (not one colour, legs 2 and 3 in their
    colours; leg 1's blue is the background's too) and the two pictures differ where the robot moved; every
    request the page made was for the file itself or data inside it."""
    pytest.importorskip("selenium", reason="selenium (the test extra) drives the browser")
    from selenium.webdriver.support.ui import WebDriverWait
    path, gait = replay
    swings = [p for p in gait.phases if p.is_swing]
    times = [swings[0].start_s + swings[0].duration_s / 2, swings[2].start_s + swings[2].duration_s / 2]
    driver = _browser()
    try:
        driver.get(f"{path.as_uri()}#t={times[0]}")
        WebDriverWait(driver, 60).until(lambda d: d.execute_script("return !!(window.tripodReplay || {}).ready"))
        driver.execute_script("document.getElementById('tripod-panel').style.display = 'none'")  # the scene alone
        assert driver.execute_script("return window.tripodReplay.viewer.animator.time") == pytest.approx(times[0])
        first = _canvas(driver)
        driver.execute_script(f"window.tripodReplay.show({times[1]})")
        second = _canvas(driver)
        requests = {json.loads(entry["message"])["message"]["params"]["request"]["url"].split(":", 1)[0]
                    for entry in driver.get_log("performance")
                    if json.loads(entry["message"])["message"]["method"] == "Network.requestWillBeSent"}
    finally:
        driver.quit()
    for name, image in (("first", first), ("second", second)):
        Image.fromarray(image.astype(np.uint8)).save(tmp_path / f"{name}.png")  # to look at, when this fails
        assert len(np.unique(image.reshape(-1, 3), axis=0)) > 200, f"{name}: a flat fill, not a shaded scene"
        for leg, colour in ((2, (255, 127, 14)), (3, (44, 160, 44))):  # the URDF's links in the legs' colours
            pixels = int((np.linalg.norm(image - np.array(colour), axis=2) < 60).sum())
            assert pixels > 100, f"{name}: leg {leg} not drawn ({pixels} pixels of its colour)"
    assert first.shape == second.shape
    moved = np.abs(first - second).max(axis=2) > 40
    assert moved.mean() > 0.002, f"only {moved.mean():.2%} of the pixels differ between t = {times}"
    assert requests <= {"file", "data", "chrome"}, requests  # chrome: the browser's own start page
