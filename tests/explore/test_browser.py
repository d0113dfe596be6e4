"""The explorer in a real browser: Debian's chromium through chromedriver (Selenium), headless.

The page is served by ``cavis explore`` in a subprocess; the test moves the
page's own sliders with the keyboard and reads the views as the browser
shows them. The rendered clouds of a step must equal, within 2/255, the
clouds view of that step made in this process without any browser.

Without chromium, chromedriver or Selenium the tests skip, saying which is
missing, unless ``CAVIS_REQUIRE_BROWSER=1`` (CI), where that is a failure.
``CAVIS_ARTIFACTS=DIR`` keeps the page's screenshots before and after.
The latency of each interaction is measured by ``benchmarks/explore.py``.
"""

from __future__ import annotations

import os
import shutil
import time
from pathlib import Path

import numpy as np
import pytest

pytestmark = [pytest.mark.gl, pytest.mark.slow]


@pytest.fixture(scope="module")
def page(paper_run_path):
    from .browser import Page, ServedExplorer, browser_missing

    missing = browser_missing()
    if missing:
        if os.environ.get("CAVIS_REQUIRE_BROWSER") == "1":
            pytest.fail(f"CAVIS_REQUIRE_BROWSER=1 but {missing}")
        pytest.skip(missing)
    with ServedExplorer(paper_run_path) as served, Page(served.url) as page:
        page.first = page.wait_views()
        yield page


def _wait(predicate, timeout=30.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value is not None and value is not False:
            return value
        time.sleep(0.1)
    raise TimeoutError


def _keep(page, tmp_path, name):
    path = tmp_path / name
    page.screenshot(path)
    if os.environ.get("CAVIS_ARTIFACTS"):
        Path(os.environ["CAVIS_ARTIFACTS"]).mkdir(parents=True, exist_ok=True)
        shutil.copy(path, Path(os.environ["CAVIS_ARTIFACTS"]) / name)


def _settled(page, view, before=None):
    """The view's pixels once two reads a moment apart agree (and differ from ``before``)."""
    def read():
        a = page.view_pixels(view)
        time.sleep(0.3)
        b = page.view_pixels(view)
        changed = before is None or a.shape != before.shape or np.abs(a.astype(int) - before).max() > 0
        return b if np.array_equal(a, b) and changed else None
    return _wait(read)


def test_moving_the_time_and_slice_sliders_redraws_the_views(page, paper_run, tmp_path):
    from cavis.explore.session import Explorer

    steps = [int(s) for s in paper_run["step"].values]
    assert page.label().startswith(f"step {steps[-1]} ")
    _keep(page, tmp_path, "explore-before.png")
    lattice0, clouds0 = page.first["lattice"], page.first["clouds"]
    plot0 = page.view_pixels("plot")

    page.press("step", "ARROW_LEFT", times=2)  # two saved steps back
    _wait(lambda: page.label().startswith(f"step {steps[-3]} "))
    clouds1 = _settled(page, "clouds", clouds0)
    lattice1 = _settled(page, "lattice", lattice0)
    assert np.abs(page.view_pixels("plot").astype(int) - plot0).max() > 30  # the marker moved

    # the browser shows the clouds of step N as the server draws them without a browser, at the page's size
    with Explorer(paper_run, size=clouds1.shape[1::-1]) as reference:
        reference.set_step(steps[-3])
        expected = reference.clouds_image()
    assert clouds1.shape == expected.shape
    difference = np.abs(clouds1.astype(int) - expected)
    print(f"browser against server-side clouds: max {difference.max()}, mean {difference.mean():.4f}")
    assert difference.max() <= 2

    page.press("slice_z", "ARROW_LEFT", times=3)  # the z slice three cells down
    lattice2 = _settled(page, "lattice", lattice1)
    assert np.abs(lattice2.astype(int) - lattice1).max() > 30
    assert np.array_equal(page.view_pixels("clouds"), clouds1)  # a slice does not touch the clouds
    _keep(page, tmp_path, "explore-after.png")


def test_the_play_button_plays_and_pauses(page):
    """Play shows new steps; pause turns the button back (that play stops is test_app's to show)."""
    from selenium.webdriver.common.by import By

    from cavis.explore.app import IDS

    button = page.driver.find_element(By.ID, IDS["play"])
    icon = lambda: button.get_attribute("innerHTML")  # noqa: E731
    assert "mdi-play" in icon()
    labels = {page.label()}
    button.click()

    def two_more_steps():
        labels.add(page.label())
        return len(labels) >= 3

    _wait(two_more_steps)
    assert "mdi-pause" in icon()
    button.click()
    _wait(lambda: "mdi-play" in icon())


def test_dragging_in_the_lattice_view_turns_its_camera_only(page):
    from selenium.webdriver.common.action_chains import ActionChains

    lattice, clouds = _settled(page, "lattice"), _settled(page, "clouds")
    ActionChains(page.driver).move_to_element(page._image_element("lattice")).click_and_hold() \
        .move_by_offset(60, 10).move_by_offset(60, 10).release().perform()
    turned = _settled(page, "lattice", lattice)
    assert np.abs(turned.astype(int) - lattice).max() > 30
    assert np.array_equal(page.view_pixels("clouds"), clouds)  # the clouds keep the scene's camera


def test_the_views_share_the_width_of_the_page(page):
    """Two columns fill the main area, each view in the Explorer's aspect ratio, drawn at the size shown."""
    from cavis.explore.session import Explorer

    width = page.driver.execute_script("return document.querySelector('.v-main .v-container').clientWidth;")
    lattice, clouds = page.view_pixels("lattice"), page.view_pixels("clouds")
    assert lattice.shape == clouds.shape
    height, columns = lattice.shape[:2]
    assert 2 * columns + 8 >= width - 16 - 4  # the container's padding (pa-2) and the gap between the columns
    assert columns > 480  # wider than the Explorer's own size on this 1400-pixel page
    default = Explorer.__init__.__kwdefaults__["size"]
    assert abs(height / columns - default[1] / default[0]) < 0.01
