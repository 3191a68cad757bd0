"""A headless Chromium driven by selenium, for the report tests.

Debian's ``chromium`` and ``chromium-driver`` (``.ci/run`` installs them
where missing). The tests are skipped, with the reason, only where no
browser is installed.
"""

from __future__ import annotations

import shutil
import sys
import tempfile
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--window-size=1400,1200")


def _executables():
    browser = next((shutil.which(n) for n in ("chromium", "chromium-browser", "google-chrome")
                    if shutil.which(n)), None)
    driver = shutil.which("chromedriver")
    return browser, driver


@pytest.fixture(scope="session")
def browser():
    pytest.importorskip("selenium", reason="selenium is not installed (the test extra has it)")
    pytest.importorskip("plotly", reason="plotly is not installed (the report extra)")
    exe, driver = _executables()
    if exe is None or driver is None:
        pytest.skip("no browser: chromium and chromium-driver are not installed (apt-get "
                    "install chromium chromium-driver; .ci/run does it where apt exists)")
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    profile = tempfile.TemporaryDirectory(prefix="report-chromium-")
    opts = webdriver.ChromeOptions()
    opts.binary_location = exe
    for flag in FLAGS:
        opts.add_argument(flag)
    opts.add_argument(f"--user-data-dir={profile.name}")
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    drv = webdriver.Chrome(service=Service(driver), options=opts)
    drv.set_page_load_timeout(120)
    try:
        yield drv
    finally:
        drv.quit()
        profile.cleanup()
