"""The sampled plant the estimators invert, against independent references."""

import numpy as np
import pytest
import scipy.signal

from piezocantilever.models.plant import sensor_model, sensor_plant
from piezocantilever.models import exact_frequency_response

DT = 1e-6


def test_position_form_is_s_squared_times_acceleration_form(sensor):
    # S'' = s^2 S: the position channel must be -omega^2 times the acceleration channel
    pos, _ = sensor_model(sensor, n_modes=4, base_input="position")
    acc, _ = sensor_model(sensor, n_modes=4, base_input="acceleration")
    f = np.array([1e3, 12e3, 47e3, 150e3])
    gp = pos.frequency_response(f)[0, 1]
    ga = acc.frequency_response(f)[0, 1]
    np.testing.assert_allclose(gp, -(2 * np.pi * f) ** 2 * ga, rtol=1e-9)


@pytest.mark.parametrize("freq", [2e3, 25e3])
def test_base_channel_matches_exact_pde(sensor, freq):
    # infinite-mode reference (docs/theory.md section 9), undamped: compare magnitudes, since
    # the model's modal damping (Q = 160) shifts the phase near resonance; 4 modes without
    # the S'' residual leave a small static-flexibility error on this channel
    acc, _ = sensor_model(sensor, n_modes=4, base_input="acceleration")
    g = acc.frequency_response([freq])[0, 1, 0]
    ref = exact_frequency_response(sensor, [freq], input="base-acceleration")[0]
    assert abs(abs(g) / abs(ref) - 1) < 2e-3


def test_force_channel_static_gain_is_exact(sensor, static_volts_per_newton):
    pl = sensor_plant(sensor, n_modes=2, base_input="position", dt=DT)
    dm = pl.discrete
    n = dm.Ad.shape[0]
    dc = dm.C[0] @ np.linalg.solve(np.eye(n) - dm.Ad, dm.Bd[:, 0]) + dm.D[0, 0]
    assert dc == pytest.approx(static_volts_per_newton, rel=1e-9)


def test_second_difference_tracks_a_sampled_sine(sensor):
    # steady state of the continuous model to S = a sin(w t), against the sampled model
    pl = sensor_plant(sensor, n_modes=3, base_input="position", dt=DT)
    f0 = 25e3
    w = 2 * np.pi * f0
    n = 40000
    t = np.arange(n) * DT
    S = 1e-9 * np.sin(w * t)
    dm = pl.discrete
    _, y, _ = scipy.signal.dlsim((dm.Ad, dm.Bd[:, [1]], dm.C[[0]], dm.D[[0]][:, [1]], DT), S)
    g = pl.continuous.frequency_response([f0])[0, 1, 0]
    ref = 1e-9 * np.abs(g) * np.sin(w * t + np.angle(g))
    # the Q = 160 transient of a sine started at t = 0 decays as exp(-zeta w1 t)
    tail = slice(n - 2000, n)
    err = np.max(np.abs(y[tail, 0] - ref[tail])) / np.max(np.abs(ref))
    # the centred second difference of a sine is short by (w dt)^2 / 12 (0.2 %); a
    # zero-order hold of S would lag by half a sample, w dt / 2 (7.9 %)
    assert err < 1.5 * (w * DT) ** 2 / 12
