"""
Force estimators compared (``reproduce --only estimation``)
===========================================================

A synthetic record of the twelve-mode model (static-correction form),
sampled at 1 MHz with the bridge's Johnson noise and a base position
sensor's noise, and three estimators on DPM-4 recovering two test forces of
the estimation study: each estimate over the true force, and its error
beside it. Drawn by
:func:`~piezocantilever.plotting.estimation.plot_estimator_comparison`; the
study's second figure, the rms error of every estimator on every force, by
:func:`~piezocantilever.plotting.estimation.plot_estimation_errors`.
"""

import warnings

from piezocantilever import presets
from piezocantilever.estimation import NyquistWarning, make_estimator
from piezocantilever.plotting import plot_estimator_comparison
from piezocantilever.studies.estimation import DT, scenario

sensor = presets.prc400()
sc = scenario(sensor, 2000)
tests = ("step", "sine")
estimates = {name: {} for name in tests}
with warnings.catch_warnings():
    warnings.simplefilter("ignore", NyquistWarning)  # modes 3-4 lie above 500 kHz
    for label in ("inverse", "kalman", "offline"):
        est = make_estimator(label, sensor, dt=DT)
        for name in tests:
            estimates[name][label] = est.estimate(sc["t"], sc["signals"][name]["V_meas"],
                                                  sc["S_meas"]).force
fig = plot_estimator_comparison(
    sc["t"], {name: sc["signals"][name]["force"] for name in tests}, estimates,
    truth="DPM-12-sc", estimator_model="DPM-4-sc",
    title="Force estimators on a step and a sine (synthetic record)")
