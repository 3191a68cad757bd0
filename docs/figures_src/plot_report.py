"""
Force-map report (``characterize --report``)
============================================

The report of a small synthetic force map (12 x 10 Hertz curves, a soft
inclusion, three curves that never reach the surface), as headless Chromium
shows it: the run's counts, the map of Young's modulus (failed curves
crossed, flagged ones ringed), the histogram with the median and the
interquartile range, the table of curves and, on the right, the curve
clicked with its fit, residuals and baseline. Written by
:func:`~piezocantilever.plotting.report.write_report`; the map is
``docs/howto/_setup/force_map.py``. The screenshot is taken when the site
is built, where Chromium and its driver are installed.
"""

import runpy
import shutil
import tempfile
import time
from pathlib import Path

import matplotlib.image as mpimg
import matplotlib.pyplot as plt

from piezocantilever.characterization import FitOptions, identify_many

try:
    here = Path(__file__).resolve().parent
except NameError:  # run by sphinx-gallery from its own folder
    here = Path.cwd()
work = Path(tempfile.mkdtemp(prefix="report-shot-"))
setup = runpy.run_path(str(here.parent / "howto" / "_setup" / "force_map.py"))
setup["write_map"](work / "map.h5")
batch = identify_many(work / "map.h5", None, FitOptions(model="hertz", tip_radius=5e-6,
                                                        poisson=0.5), show_progress=False)
page = batch.report(work / "report.html")


def screenshot(html, png, *, size=(1500, 1250)):
    """``html`` in headless Chromium (selenium), with the curve of the soft
    inclusion's centre clicked; False where no browser is installed."""
    browser, driver = shutil.which("chromium"), shutil.which("chromedriver")
    try:
        from selenium import webdriver
        from selenium.common.exceptions import WebDriverException
        from selenium.webdriver.chrome.service import Service
    except ImportError:
        return False
    if browser is None or driver is None:
        return False
    opts = webdriver.ChromeOptions()
    opts.binary_location = browser
    for flag in ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                 "--no-first-run", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--hide-scrollbars",
                 f"--window-size={size[0]},{size[1]}",
                 f"--user-data-dir={work / 'profile'}"):
        opts.add_argument(flag)
    try:
        drv = webdriver.Chrome(service=Service(driver), options=opts)
    except WebDriverException:  # a browser that does not start
        return False
    try:
        drv.get(Path(html).resolve().as_uri())
        for _ in range(600):
            if drv.execute_script("return document.getElementById('curve-view')"
                                  ".dataset.curveId !== ''"):
                break
            time.sleep(0.1)
        drv.find_element("css selector", "#map [data-curve-id='map.h5:55']").click()
        drv.execute_script("window.scrollTo(0, 0)")
        time.sleep(1.0)
        drv.save_screenshot(str(png))
    finally:
        drv.quit()
    return True


if screenshot(page, work / "report.png"):
    image = mpimg.imread(work / "report.png")
    fig, ax = plt.subplots(figsize=(image.shape[1] / 100, image.shape[0] / 100), dpi=100)
    ax.imshow(image, interpolation="lanczos")
else:
    fig, ax = plt.subplots(figsize=(15, 4))
    ax.text(0.5, 0.5, "No browser to take the screenshot: install chromium and\n"
            "chromium-driver (and selenium), then build the site again.",
            ha="center", va="center", fontsize=16)
ax.set_axis_off()
fig.subplots_adjust(0, 0, 1, 1)
shutil.rmtree(work, ignore_errors=True)
