"""Offline stable inversion: exact at the samples of its own model, noise floor by
Monte Carlo."""

import math

import numpy as np
import pytest
import scipy.signal

from piezocantilever.estimation import make_estimator
from piezocantilever.models.plant import sensor_plant
from piezocantilever.estimation.offline import noise_floor

DT = 1e-6


def _record(sensor, F, S, base_input="position", n_modes=4):
    dm = sensor_plant(sensor, n_modes=n_modes, base_input=base_input, dt=DT).discrete
    _, y, _ = scipy.signal.dlsim((dm.Ad, dm.Bd, dm.C[[0]], dm.D[[0]], DT), np.column_stack([F, S]))
    return y[:, 0]


@pytest.mark.parametrize("base_input", ["position", "acceleration"])
def test_exact_inverse_of_its_own_model(sensor, base_input):
    # 0-100 kHz chirp through the model, inverted with no band limit: exact except near
    # the end of the record, where the unknown final state of the anti-stable part enters
    n = 6000
    t = np.arange(n) * DT
    F = 100e-9 * np.sin(np.pi * 100e3 * t ** 2 / t[-1])
    S = 2e-9 * np.sin(2 * np.pi * 25e3 * t) * (1 if base_input == "position" else 5e10)
    V = _record(sensor, F, S, base_input)
    est = make_estimator("offline", sensor, dt=DT, base_input=base_input, bandwidth_hz=None)
    f = est.invert(V, S)
    assert est.info["anti_stable_poles"] >= 1
    assert np.max(np.abs(f - F)[: n - 600]) < 1e-9 * 100e-9


def test_noise_floor_matches_monte_carlo(sensor):
    # the floor is the error of a perfect-model inversion: run noise alone through it
    en = 3.64e-9
    sb = 1e-10
    n = 50000
    rng = np.random.default_rng(2)
    v = rng.normal(0, en * math.sqrt(0.5 / DT), n)
    b = rng.normal(0, sb, n)
    pl = sensor_plant(sensor, n_modes=4, base_input="position", dt=DT)
    # measured base noise b enters the estimate as -G_b/G_f b: give the inverter b as base
    est = make_estimator("offline", sensor, dt=DT, bandwidth_hz=70e3)
    f = est.invert(v, b)
    floor = noise_floor(pl, voltage_noise_density=en, base_noise_std=sb, dt=DT,
                        bandwidth_hz=70e3)
    assert np.std(f[1000:-1000]) == pytest.approx(floor, rel=0.05)
