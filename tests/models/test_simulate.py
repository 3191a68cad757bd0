"""ZOH time simulation against scipy's reference simulators and exact statics."""

import numpy as np
import pytest
import scipy.signal

from piezocantilever import ParameterError, presets
from piezocantilever.models import dpm, lpm
from piezocantilever.models.simulate import simulate_linear


def _inputs(n, dt, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(n) * dt
    f = 100e-9 * (t > 5e-6) + 5e-9 * rng.standard_normal(n)
    a = 2e3 * np.sin(2 * np.pi * 7e3 * t) + 50 * rng.standard_normal(n)
    return t, f, a


@pytest.mark.parametrize("form", ["classical", "static-correction"])
def test_matches_lsim_without_interpolation(form):
    m = dpm(presets.prc400(), 6, form=form, points=[2e-4])
    t, f, a = _inputs(5000, 1e-7)
    r = m.simulate(t, force=f, base_acceleration=a)
    _, y, _ = scipy.signal.lsim(m.realization.to_scipy(), np.vstack([a, f]).T, t, interp=False)
    scale = np.max(np.abs(y), axis=0)
    assert np.max(np.abs(r.y.T - y) / scale) < 1e-9


def test_matches_dlsim_of_the_discretised_model():
    m = lpm(presets.prc400())
    t, f, a = _inputs(3000, 2e-7, seed=1)
    dt = t[1] - t[0]
    sysd = scipy.signal.cont2discrete((m.realization.A, m.realization.B, m.realization.C,
                                       m.realization.D), dt, method="zoh")
    _, y, _ = scipy.signal.dlsim(sysd[:4] + (dt,), np.vstack([a, f]).T, t)
    r = m.simulate(t, force=f, base_acceleration=a)
    np.testing.assert_allclose(r.y.T, y, rtol=1e-9, atol=1e-12 * np.abs(y).max())


def test_step_settles_to_static_sensitivity():
    s = presets.prc400().with_damping(20.0)
    m = dpm(s, 4, form="static-correction")
    t = np.arange(40000) * 1e-7
    r = m.simulate(t, force=np.full(len(t), 100e-9))
    assert r["voltage"][-1] == pytest.approx(100e-9 * m.sensitivity(), rel=1e-4)
    assert r["tip_deflection"][-1] == pytest.approx(100e-9 / s.stiffness, rel=1e-4)


def test_deflection_field_matches_outputs():
    s = presets.prc400()
    L = s.cantilever.length
    m = dpm(s, 5, form="static-correction", points=[0.5 * L])
    t, f, a = _inputs(2000, 1e-7, seed=2)
    r = m.simulate(t, force=f, base_acceleration=a, field_points=[0.5 * L, L])
    np.testing.assert_allclose(r.extra["w_field"][1], r["tip_deflection"], rtol=1e-9,
                               atol=1e-15)
    np.testing.assert_allclose(r.extra["w_field"][0], r[f"w@{0.5 * L:.6g}"], rtol=1e-9,
                               atol=1e-15)


def test_dense_fallback_agrees(monkeypatch):
    import piezocantilever.kernels.modal as modal
    m = dpm(presets.prc400(), 3)
    t, f, a = _inputs(1500, 1e-7, seed=3)
    ref = m.simulate(t, force=f, base_acceleration=a, return_states=True)
    monkeypatch.setattr(modal, "COND_LIMIT", 0.0)
    dense = m.simulate(t, force=f, base_acceleration=a, return_states=True)
    np.testing.assert_allclose(dense.y, ref.y, rtol=1e-9, atol=1e-12 * np.abs(ref.y).max())
    np.testing.assert_allclose(dense.x, ref.x, rtol=1e-9, atol=1e-12 * np.abs(ref.x).max())


def test_result_columns_and_names():
    m = dpm(presets.prc400(), 2)
    t, f, a = _inputs(100, 1e-7)
    r = m.simulate(t, force=f, base_acceleration=a)
    cols = r.columns()
    assert list(cols)[:3] == ["time", "voltage", "tip_deflection"]
    assert r.y.shape == (2, 100) and r.u.shape == (2, 100)
    np.testing.assert_array_equal(r["force"], f)
    with pytest.raises(KeyError, match="no signal"):
        r["current"]


@pytest.mark.parametrize("t, match", [
    (np.array([0.0, 1e-7, 3e-7, 4e-7]), "uniformly"),
    (np.array([0.0, 1e-7, 1e-7, 3e-7]), "increase"),
    (np.array([0.0]), "at least 2"),
])
def test_bad_time_vectors(t, match):
    m = dpm(presets.prc400(), 2)
    with pytest.raises(ParameterError, match=match):
        m.simulate(t)


def test_non_finite_input_is_named():
    m = dpm(presets.prc400(), 2)
    t = np.arange(10) * 1e-7
    f = np.zeros(10)
    f[4] = np.nan
    with pytest.raises(ParameterError, match="sample 4"):
        m.simulate(t, force=f)


def test_simulate_linear_shape_check():
    m = dpm(presets.prc400(), 2).realization
    with pytest.raises(ParameterError, match="shape"):
        simulate_linear(m, np.arange(5) * 1e-7, np.zeros((3, 5)))


def _first_order(a: float):
    """x' = -a x + u, y = x: the step response is (1 - e^{-a t}) / a."""
    from piezocantilever.models.statespace import LinearModel
    return LinearModel(A=np.array([[-a]]), B=np.array([[1.0]]), C=np.array([[1.0]]),
                       D=np.array([[0.0]]), input_names=("u",), output_names=("y",),
                       state_names=("x",))


def test_a_model_is_immutable_and_a_changed_copy_is_simulated_anew():
    """A model keeps its sampled forms, so its matrices are read-only; a copy
    with other dynamics (dataclasses.replace) follows its own."""
    import dataclasses
    t = np.arange(2000) * 1e-4
    u = np.ones((1, len(t)))
    m = _first_order(50.0)
    with pytest.raises(ValueError, match="read-only"):
        m.A[0, 0] = -200.0
    for a in (50.0, 50.0, 200.0, 50.0):
        m = dataclasses.replace(m, A=np.array([[-a]]))
        y = simulate_linear(m, t, u).y[0]
        np.testing.assert_allclose(y, (1 - np.exp(-a * t)) / a, rtol=1e-9, atol=1e-15)


def test_a_model_samples_and_factorises_once_per_sample_time():
    """The sampled model and its modal form are the model's own: a second
    run at one dt reuses them (read-only), another dt gets its own,
    Ad = e^{-a dt} for x' = -a x + u."""
    m = _first_order(50.0)
    a, b = m.discretize(1e-4), m.discretize(1e-4)
    assert a is b and a.realization is b.realization
    assert not a.Ad.flags.writeable
    c = m.discretize(2e-4)
    assert c is not a
    assert c.Ad[0, 0] == pytest.approx(np.exp(-50.0 * 2e-4), rel=1e-14)
    assert a.Ad[0, 0] == pytest.approx(np.exp(-50.0 * 1e-4), rel=1e-14)


def test_repeated_runs_start_from_rest():
    """A kept simulator is handed out fresh: a second run of the same model
    starts from rest, whatever the first left in its state."""
    t = np.arange(500) * 1e-4
    m = _first_order(30.0)
    simulate_linear(m, t, np.full((1, len(t)), 7.0))
    y = simulate_linear(m, t, np.ones((1, len(t)))).y[0]
    np.testing.assert_allclose(y, (1 - np.exp(-30.0 * t)) / 30.0, rtol=1e-9, atol=1e-15)
