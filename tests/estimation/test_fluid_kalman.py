"""Kalman force estimation in water (theory 16.4): designed with the
fluid-loaded model it recovers a step force simulated from the fluid-loaded
DPM (itself within 0.3 % of the exact fluid PDE, tests/models); designed for
vacuum it rings at the vacuum resonance on the same record."""

import warnings

import numpy as np
import pytest

from piezocantilever import presets
from piezocantilever.beam.fluid import Fluid, water
from piezocantilever.estimation.kalman import KalmanEstimator
from piezocantilever.models import dpm

DT = 1e-6
STEP = 10e-9


def _record(sensor):
    t = np.arange(0, 1.2e-3, DT)
    f = STEP * (t >= 0.2e-3)
    v = dpm(sensor, 10, form="static-correction").simulate(t, force=f)["voltage"]
    return t, f, v


@pytest.mark.parametrize("base_input", ["acceleration", "position"])
@pytest.mark.parametrize("liquid", [water(), Fluid(name="buffer", density=1010.0,
                                                   viscosity=1.1e-3)], ids=["water", "buffer"])
def test_fluid_designed_kalman_recovers_step_vacuum_designed_does_not(base_input, liquid):
    vacuum = presets.prc400()
    wet = vacuum.with_fluid(liquid)
    t, f, v = _record(wet)
    window = (t > 0.5e-3) & (t < 0.8e-3)  # 0.3 ms after the step
    errors = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for label, design in (("fluid", wet), ("vacuum", vacuum)):
            est = KalmanEstimator(design, dt=DT, n_modes=4, base_input=base_input,
                                  bandwidth_hz=20e3)
            fh = est.estimate(t=t, voltage=v, base=np.zeros_like(t)).force
            errors[label] = (abs(np.mean(fh[window]) / STEP - 1),
                             np.max(np.abs(fh[window] - f[window])) / STEP)
    assert errors["fluid"][0] < 5e-3 and errors["fluid"][1] < 5e-3
    # it still rings with its Q = 160 vacuum mode: ten times the fluid design's bound
    assert errors["vacuum"][1] > 0.03
