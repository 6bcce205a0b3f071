"""Drive a headless Chromium for the report tests: load a page, read its DOM, screenshot it.

The browser is found as ``$WELDPATH_BROWSER`` or ``chromium`` / ``chromium-browser`` /
``google-chrome`` on the PATH. Tests skip without one, unless ``WELDPATH_REQUIRE_BROWSER=1``
(set by ``.ci/run``, which installs Chromium): then a missing browser fails.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

NAMES = ("chromium", "chromium-browser", "google-chrome")
FLAGS = (
    "--headless=new",
    "--no-sandbox",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    # the page's layers composited in software: the same screenshot (WebGL still draws on
    # SwiftShader), and each report page loads in 6-8 s instead of 9-12 s on 2 shared cores
    "--disable-gpu-compositing",
    "--disable-dev-shm-usage",
    "--hide-scrollbars",
    "--no-first-run",
    "--enable-logging=stderr",
    "--v=0",
)
TIMEOUT = 120  #: s per browser run


def find_browser() -> str | None:
    env = os.environ.get("WELDPATH_BROWSER")
    if env:
        return env
    for name in NAMES:
        path = shutil.which(name)
        if path:
            return path
    return None


def require_browser() -> str:
    """The browser, or skip (fail under ``WELDPATH_REQUIRE_BROWSER=1``)."""
    path = find_browser()
    if path is None:
        msg = (
            "no headless browser: install chromium (apt-get install -y chromium) or set "
            "WELDPATH_BROWSER"
        )
        if os.environ.get("WELDPATH_REQUIRE_BROWSER") == "1":
            pytest.fail(msg + " (WELDPATH_REQUIRE_BROWSER=1)")
        pytest.skip(msg)
    return path


@dataclass(frozen=True)
class Loaded:
    """What the browser saw of a page."""

    dom: str  #: the DOM after load, serialised
    console: list[str]  #: console messages the browser logged (all levels)

    def body(self, attribute: str) -> str | None:
        m = re.search(r"<body[^>]*\s" + re.escape(attribute) + r'="([^"]*)"', self.dom)
        return m.group(1) if m else None

    def uncaught(self) -> list[str]:
        return [c for c in self.console if "Uncaught" in c]


def colours(img: np.ndarray) -> int:
    """How many distinct RGB colours an (h, w, 3) uint8 image holds (each pixel packed into
    one integer: 20 times faster than unique rows on a 1280 x 1600 screenshot)."""
    rgb = img.reshape(-1, 3).astype(np.uint32)
    return len(np.unique((rgb[:, 0] << 16) | (rgb[:, 1] << 8) | rgb[:, 2]))


def _run(browser: str, *args: str, tmp: Path) -> subprocess.CompletedProcess[str]:
    profile = tmp / "chromium-profile"
    profile.mkdir(parents=True, exist_ok=True)
    cmd = [browser, *FLAGS, f"--user-data-dir={profile}", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=TIMEOUT, check=False)


def load(
    browser: str,
    page: Path,
    tmp: Path,
    screenshot: Path | None = None,
    size: str = "1280,1600",
    fragment: str = "",
) -> Loaded:
    """Load ``page`` (its scripts run; ``fragment``: the URL's ``#...`` part) and return its
    DOM and console messages; with ``screenshot``, the same run also writes a PNG of the page
    at window ``size`` after its timers have run (up to 20 s of virtual time). One browser
    run for all: a report page takes 3-4 s to load on 2 cores."""
    shot = (
        ("--virtual-time-budget=20000", f"--window-size={size}", f"--screenshot={screenshot}")
        if screenshot is not None
        else ()
    )
    r = _run(browser, "--dump-dom", *shot, page.resolve().as_uri() + fragment, tmp=tmp)
    console = [line for line in r.stderr.splitlines() if ":CONSOLE" in line]
    return Loaded(r.stdout, console)
