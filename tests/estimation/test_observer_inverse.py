"""The observer-based inverse (the paper's path): observer-estimated V_o' into the stabilised differentiated inverse."""

import numpy as np
import pytest

from piezocantilever.estimation import make_estimator

DT = 1e-6


@pytest.mark.parametrize("base_input", ["acceleration", "position"])
def test_observer_reads_a_static_force_exactly(sensor, static_volts_per_newton, base_input):
    F = 100e-9
    n = 5000
    est = make_estimator("observer", sensor, dt=DT, base_input=base_input)
    f = est.update_many(np.full(n, static_volts_per_newton * F), np.zeros(n))
    # exact on average; the switching term keeps the observer's V^ chattering around V
    # by about k1 dt^2 (6 uV here), which the band limit reduces to a few 0.1 % of F
    assert np.mean(f[1000:]) == pytest.approx(F, rel=1e-5)
    chatter = est.info["observer"]["k1"] * DT ** 2 / static_volts_per_newton
    assert 0 < np.std(f[1000:]) < chatter


def test_observer_with_exact_inputs_tracks_the_inverse(sensor, truth12):
    # noise-free step: the observer path must settle like the inverse it wraps
    n = 2000
    t = np.arange(n) * DT
    F = np.where(t >= 200e-6, 100e-9, 0.0)
    V = truth12.simulate(t, force=F)["voltage"]
    p = make_estimator("observer", sensor, dt=DT, base_input="acceleration").update_many(V, 0 * t)
    assert np.max(np.abs(p - F)[500:]) < 5e-9
    est = make_estimator("observer", sensor, dt=DT)
    out = est.update_many_all(V, 0 * t)
    assert out.shape == (n, 4)
    assert any("complementary" in s for s in est.notes)


def test_observer_rejects_k1_below_bound(sensor):
    with pytest.raises(ValueError, match="does not exceed the bound"):
        make_estimator("observer", sensor, dt=DT, voltage_bound=1e6, k1=1e5)


def test_observer_warns_when_chattering_swamps_the_force(sensor):
    from piezocantilever.estimation import ChatteringWarning
    with pytest.warns(ChatteringWarning, match=r"k1 dt\^2 = .* exceeds 10 % of force_scale"):
        make_estimator("observer", sensor, dt=5e-6)
