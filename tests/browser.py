"""Headless Debian Chromium driven by Selenium, for the browser tests.

The driver and browser paths are given explicitly (/usr/bin/chromedriver, /usr/bin/chromium),
so Selenium Manager never downloads anything; every host name but the loopback resolves to
nothing, so a test can never reach the network (map tiles fail as offline).
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import tempfile
import time
from pathlib import Path

import pytest

CHROMIUM = os.environ.get("DRONEMULE_CHROMIUM", "/usr/bin/chromium")
CHROMEDRIVER = os.environ.get("DRONEMULE_CHROMEDRIVER", "/usr/bin/chromedriver")
INSTALL = "apt-get update && apt-get install -y chromium chromium-driver (or: make setup)"


def require_browser() -> None:
    """Skip, naming the install command, where Chromium or its driver is missing."""
    for p in (CHROMIUM, CHROMEDRIVER):
        if not (Path(p).is_file() and os.access(p, os.X_OK)):
            pytest.skip(f"browser tests need {p}: {INSTALL}")
    pytest.importorskip("selenium", reason="pip install selenium (make setup)")


@contextlib.contextmanager
def chromium(width: int = 1280, height: int = 820, downloads: Path | None = None):
    """A fresh headless Chromium (own profile folder, removed afterwards)."""
    require_browser()
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    profile = tempfile.mkdtemp(prefix="dronemule-chromium-")
    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for a in ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
              "--no-first-run", "--disable-background-networking",
              "--disable-component-update", "--disable-sync", "--disable-dev-shm-usage",
              f"--user-data-dir={profile}", f"--window-size={width},{height}",
              "--host-resolver-rules=MAP * ~NOTFOUND, EXCLUDE 127.0.0.1"):
        opts.add_argument(a)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    if downloads is not None:
        opts.add_experimental_option("prefs", {"download.default_directory": str(downloads),
                                               "download.prompt_for_download": False})
    driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=opts)
    try:
        driver.set_page_load_timeout(60)
        yield driver
    finally:
        driver.quit()
        shutil.rmtree(profile, ignore_errors=True)


def wait_for(predicate, timeout: float = 60.0, what: str = "condition", step: float = 0.1):
    """Poll ``predicate()`` until it returns a true value (which is returned)."""
    end = time.monotonic() + timeout
    last = None
    while time.monotonic() < end:
        last = predicate()
        if last:
            return last
        time.sleep(step)
    raise AssertionError(f"timed out waiting for {what} (last: {last!r})")


def console_errors(driver) -> list[dict]:
    """Browser console entries of level SEVERE (errors, failed loads, exceptions)."""
    return [e for e in driver.get_log("browser") if e.get("level") == "SEVERE"]


def overlay_paths(driver, cls: str) -> list[str]:
    """The ``d`` attributes of the SVG paths of class ``cls`` in Leaflet's overlay pane."""
    return driver.execute_script(
        "return Array.from(document.querySelectorAll("
        "'.leaflet-overlay-pane svg path.' + arguments[0])).map(e => e.getAttribute('d'));", cls)


_NUM = r"-?\d+(?:\.\d+)?(?:e-?\d+)?"


def polyline_points(d: str) -> list[tuple[float, float]]:
    """Vertices of an SVG path made of M/L commands (Leaflet's polyline)."""
    return [(float(a), float(b)) for a, b in re.findall(rf"[ML]({_NUM}) ({_NUM})", d)]


def circle_centre(d: str) -> tuple[float, float]:
    """Centre of Leaflet's circle path ``M{x-r},{y}a{r},{r} 0 1,0 {2r},0 ...``."""
    m = re.match(rf"M({_NUM}),({_NUM})a({_NUM}),({_NUM})", d)
    assert m, d
    x, y, r = float(m.group(1)), float(m.group(2)), float(m.group(3))
    return x + r, y
