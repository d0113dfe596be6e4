"""Drive the explorer's page in a real browser: a served ``cavis explore`` and headless Chromium.

A helper of the tests, not part of the package: the browser tests import it
(``from .browser import ...``) and ``benchmarks/explore.py`` loads it by path.

- :class:`ServedExplorer` runs ``cavis explore`` in a subprocess on a free
  loopback port and gives its URL once it listens;
- :class:`Page` opens that URL in Debian's ``chromium`` through its
  ``chromedriver`` (Selenium; nothing is downloaded), moves the page's own
  controls with the keyboard, and reads the views as the browser shows
  them (element screenshots at device scale 1, so one image pixel is one
  screen pixel).

:func:`browser_missing` says why no browser can be driven here (None when
one can).
"""

from __future__ import annotations

import io
import os
import queue
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np

from cavis.explore.app import IDS

#: where Debian puts the browser and its driver
CHROMIUM = ("chromium", "chromium-browser")
CHROMEDRIVER = ("chromedriver",)

#: records, in the page, when each view last changed (performance.now() milliseconds)
_WATCH = """
window.__cavis = {};
for (const id of arguments[0]) {
  const root = document.getElementById(id);
  new MutationObserver(() => { window.__cavis[id] = performance.now(); })
    .observe(root, {attributes: true, childList: true, subtree: true, characterData: true});
}
"""


def _which(names):
    for name in names:
        found = shutil.which(name) or (f"/usr/bin/{name}" if os.path.exists(f"/usr/bin/{name}") else None)
        if found:
            return found
    return None


def browser_missing():
    """Why the page cannot be driven here, or None: Selenium, chromium and chromedriver are needed."""
    import importlib.util

    if importlib.util.find_spec("selenium") is None:
        return "selenium is not installed (pip install 'cavis[test]')"
    if _which(CHROMIUM) is None:
        return "no chromium (Debian: apt-get install chromium chromium-driver; scripts/run test installs it)"
    if _which(CHROMEDRIVER) is None:
        return "no chromedriver (Debian: apt-get install chromium-driver; scripts/run test installs it)"
    try:
        socket.getaddrinfo("localhost", None)  # Selenium reaches chromedriver at localhost
    except OSError:
        return "the name localhost does not resolve (no /etc/hosts?): Selenium cannot reach chromedriver"
    return None


class ServedExplorer:
    """``cavis explore SOURCE ARGS`` in a subprocess, until :meth:`stop` (SIGINT, as Ctrl-C).

    Parameters
    ----------
    source : str or os.PathLike
        A run file, or a scene (give ``--steps`` in ``args``).
    args : sequence of str
        More options of ``cavis explore``.
    timeout : float
        Seconds to wait for the server to listen.

    Attributes
    ----------
    url : str
        The page, as the command printed it.
    """

    def __init__(self, source, args=(), *, timeout=120.0):
        self._errors = tempfile.TemporaryFile(mode="w+")  # read after the end: a pipe could fill and stall
        self.process = subprocess.Popen(
            [sys.executable, "-m", "cavis", "explore", str(source), *map(str, args)],
            stdout=subprocess.PIPE, stderr=self._errors, text=True,
            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))  # stopped by it even from a background job
        lines = queue.Queue()
        threading.Thread(target=lambda: [lines.put(line) for line in self.process.stdout], daemon=True).start()
        self.url = None
        deadline = time.monotonic() + timeout
        while self.url is None and time.monotonic() < deadline and self.process.poll() is None:
            try:
                line = lines.get(timeout=0.5)
            except queue.Empty:
                continue
            if "serving http" in line:
                self.url = line.split("serving ", 1)[1].split()[0]
        if self.url is None:
            self.stop()
            raise RuntimeError(f"cavis explore did not start: {self.stderr()[-2000:]}")

    def stderr(self):
        """What the server wrote on stderr so far."""
        self._errors.flush()
        self._errors.seek(0)
        return self._errors.read()

    def stop(self):
        """Interrupt the server (as Ctrl-C) and return its exit code."""
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGINT)
            try:
                self.process.wait(30)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        return self.process.returncode

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.stop()


class Page:
    """The explorer's page in headless Chromium.

    Parameters
    ----------
    url : str
    size : (int, int)
        The browser window's size in pixels.
    """

    def __init__(self, url, size=(1400, 1000)):
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service

        options = webdriver.ChromeOptions()
        options.binary_location = _which(CHROMIUM)
        for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                    f"--window-size={size[0]},{size[1]}", "--force-device-scale-factor=1",
                    "--force-color-profile=srgb", "--hide-scrollbars"):
            options.add_argument(arg)
        self.driver = webdriver.Chrome(service=Service(_which(CHROMEDRIVER)), options=options)
        try:
            self.driver.get(url)
        except BaseException:
            self.driver.quit()
            raise

    def close(self):
        self.driver.quit()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # ---------------------------------------------------------------- reading
    def _image_element(self, view):
        from selenium.webdriver.common.by import By

        return self.driver.find_element(By.CSS_SELECTOR, f"img#{IDS[view]}, #{IDS[view]} img")

    def view_pixels(self, view):
        """What the page shows of ``view`` ("lattice", "clouds" or "plot"): uint8 RGB (height, width, 3)."""
        from PIL import Image

        png = self._image_element(view).screenshot_as_png
        return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))

    def label(self):
        """The text of the step label."""
        from selenium.webdriver.common.by import By

        return self.driver.find_element(By.ID, IDS["label"]).text

    def wait_views(self, timeout=60.0):
        """Wait until both 3D views show an image and the page has settled; return their pixels."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            try:
                ready = all(self._image_element(v).get_attribute("src") for v in ("lattice", "clouds"))
            except Exception:  # noqa: BLE001 -- not rendered yet
                ready = False
            if ready:
                shots = {v: self.view_pixels(v) for v in ("lattice", "clouds")}
                if all(s.std() > 0 for s in shots.values()):
                    return shots
            time.sleep(0.2)
        raise TimeoutError("the explorer's views did not appear")

    def screenshot(self, path):
        """Save the whole page as PNG."""
        self.driver.save_screenshot(str(path))

    # ---------------------------------------------------------------- moving
    def press(self, control, key, times=1):
        """Press ``key`` (a Selenium ``Keys`` name, e.g. "ARROW_LEFT") on a slider's thumb ``times`` times."""
        from selenium.webdriver.common.by import By
        from selenium.webdriver.common.keys import Keys

        thumb = self.driver.find_element(By.CSS_SELECTOR, f"#{IDS[control]} .v-slider-thumb")
        for _ in range(times):
            thumb.send_keys(getattr(Keys, key))

    def latency(self, control, key, views, settle=0.8, timeout=10.0):
        """Milliseconds from pressing ``key`` on ``control`` to the last change of ``views`` in the page.

        The page records each view's changes (a MutationObserver: a new
        image, a new label); the time runs from just before the key is
        sent (so it includes the driver's own delay) to the latest change
        within ``settle`` seconds of all ``views`` having changed.
        """
        ids = [IDS[v] for v in views]
        self.driver.execute_script(_WATCH + "window.__t0 = performance.now();", ids)
        self.press(control, key)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            t0, seen = self.driver.execute_script("return [window.__t0, window.__cavis];")
            if all(i in seen for i in ids):
                break
            time.sleep(0.02)
        else:
            raise TimeoutError(f"{', '.join(views)} did not change after {key} on {control}")
        time.sleep(settle)
        t0, seen = self.driver.execute_script("return [window.__t0, window.__cavis];")
        return max(seen[i] for i in ids) - t0
