"""Eigenvalues and mode shapes against exact Euler-Bernoulli values."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from piezocantilever import ParameterError, presets
from piezocantilever.beam import eigenvalues, frequency_equation, mode_set

# Reference roots (docs/theory.md section 2; e.g. Blevins, Formulas for Natural
# Frequency and Mode Shape, table 8-1, and the tip-mass tables there).
MU0 = [1.8751041, 4.6940911, 7.8547574, 10.9955407]
MU05 = [1.4199644, 4.1111334, 7.1903352]


def test_roots_without_tip_mass():
    np.testing.assert_allclose(eigenvalues(4, 0.0), MU0, atol=5e-8)


def test_roots_with_tip_mass():
    np.testing.assert_allclose(eigenvalues(3, 0.5), MU05, atol=5e-8)


def test_high_roots_approach_asymptote():
    # Without tip mass lambda_i -> (2i - 1) pi / 2, the error decaying like e^{-lambda}
    lam = eigenvalues(60, 0.0)
    i = np.arange(1, 61)
    assert np.all(np.abs(lam[5:] - (2 * i[5:] - 1) * np.pi / 2) < 1e-6)


def test_heavy_tip_mass_limit():
    # mu -> infinity: roots of tan(lambda) = tanh(lambda) for the higher modes
    lam = eigenvalues(4, 1e6)
    np.testing.assert_allclose(lam[1:3], [3.9266023, 7.0685827], rtol=1e-5)


@given(mu=st.floats(0.0, 20.0), n=st.integers(1, 30))
@settings(max_examples=30, deadline=None)
def test_roots_solve_the_frequency_equation(mu, n):
    lam = eigenvalues(n, mu)
    assert np.all(np.diff(lam) > 0)
    # the scaled equation is O(1) in size; its roots are found to round-off
    assert np.max(np.abs(frequency_equation(lam, mu))) < 1e-9 * max(1.0, mu * lam[-1])


def _mass_matrix(ms, points, panels):
    """int m phi_i phi_j + m_t phi_i(L) phi_j(L) by composite Gauss-Legendre
    (``points`` per panel, independent of the library's own rule)."""
    g, w = np.polynomial.legendre.leggauss(points)
    edges = np.linspace(0, ms.length, panels + 1)
    xs = ((edges[:-1] + edges[1:])[:, None] / 2 + np.diff(edges)[:, None] / 2 * g).ravel()
    ws = (np.diff(edges)[:, None] / 2 * w).ravel()
    P = ms.shape(xs)
    assert np.all(np.isfinite(P))
    return ms.mass_per_length * (P * ws) @ P.T + ms.tip_mass * np.outer(ms.tip(), ms.tip())


@pytest.mark.slow
@pytest.mark.parametrize("n, mt, tol", [(50, 0.0, 1e-10), (50, 2e-10, 1e-10),
                                        (200, 2e-10, 1e-9)])
def test_mass_orthonormal_up_to_the_mode_cap(n, mt, tol):
    # 200 = limits.MAX_MODES: the shapes stay orthonormal to round-off up to the cap
    s = presets.prc400().with_cantilever(tip_mass=mt)
    ms = mode_set(s, n)
    M = _mass_matrix(ms, 60 if n <= 50 else 30, 4 * n if n <= 50 else 2 * n)
    assert np.max(np.abs(M - np.eye(n))) < tol


def test_orthonormal_against_quad_low_modes():
    s = presets.prc400().with_cantilever(tip_mass=1e-10)
    ms = mode_set(s, 3)
    for i in range(3):
        for j in range(3):
            val = quad(lambda x: ms.mass_per_length * ms.shape(x)[i, 0] * ms.shape(x)[j, 0],
                       0, ms.length, epsabs=1e-14, limit=200)[0]
            val += ms.tip_mass * ms.tip()[i] * ms.tip()[j]
            assert abs(val - (i == j)) < 1e-9


def test_shapes_satisfy_boundary_conditions():
    s = presets.prc400().with_cantilever(tip_mass=3e-10)
    ms = mode_set(s, 40)
    EI = s.bending_stiffness
    assert np.max(np.abs(ms.shape(0.0)[:, 0])) < 1e-9 * np.max(np.abs(ms.tip()))
    assert np.max(np.abs(ms.shape(0.0, 1)[:, 0] / ms.beta)) < 1e-9 * np.max(np.abs(ms.tip()))
    # free end: no moment; shear balances the tip mass inertia EI phi''' = -m_t omega^2 phi
    np.testing.assert_allclose(ms.tip(2) / ms.beta ** 2, 0, atol=1e-9 * np.max(np.abs(ms.tip())))
    np.testing.assert_allclose(EI * ms.tip(3), -ms.tip_mass * ms.omega ** 2 * ms.tip(),
                               rtol=1e-8)


def test_shapes_satisfy_the_beam_equation():
    # EI phi'''' = m omega^2 phi, checked by differentiating phi''' numerically
    s = presets.prc400()
    ms = mode_set(s, 6)
    x = np.linspace(0.1, 0.9, 9) * ms.length
    h = 1e-4 * ms.length
    d4 = (ms.shape(x + h, 3) - ms.shape(x - h, 3)) / (2 * h)
    np.testing.assert_allclose(s.bending_stiffness * d4,
                               ms.mass_per_length * ms.omega[:, None] ** 2 * ms.shape(x),
                               rtol=1e-5, atol=1e-6 * np.abs(ms.shape(x)).max()
                               * ms.mass_per_length * ms.omega.max() ** 2)


def test_first_frequency_of_the_preset():
    # docs/theory.md section 4: f_1 = 30.1 kHz for the PRC-400-like beam
    ms = mode_set(presets.prc400(), 1)
    assert ms.frequencies_hz[0] == pytest.approx(30.1e3, rel=2e-3)


@pytest.mark.parametrize("n", [0, -1, 2.5, True])
def test_bad_mode_count(n):
    with pytest.raises(ParameterError, match="number of modes"):
        eigenvalues(n)


def test_positions_off_the_beam():
    ms = mode_set(presets.prc400(), 2)
    with pytest.raises(ParameterError, match="outside the beam"):
        ms.shape(1.0)


def test_vectorised_roots_match_literature():
    lam = eigenvalues(4, np.array([0.0, 0.5]))
    np.testing.assert_allclose(lam[0], MU0, atol=5e-8)
    np.testing.assert_allclose(lam[1, :3], MU05, atol=5e-8)


def test_tabulated_brackets_against_brent():
    # many ratios take the tabulated-bracket path; an independent root finder agrees
    from scipy.optimize import brentq
    mu = np.random.default_rng(5).uniform(0.0, 3.0, 4000)
    lam = eigenvalues(3, mu)
    for i in (0, 17, 1234, 3999):
        for k in range(3):
            ref = brentq(lambda x: float(frequency_equation(x, mu[i])), max(k * np.pi, 1e-9),
                         (k + 1) * np.pi, xtol=1e-15, rtol=1e-15)
            assert lam[i, k] == pytest.approx(ref, rel=1e-13)


def test_high_roots_approach_their_asymptotes_up_to_the_cap():
    from piezocantilever.limits import MAX_MODES
    # without tip mass lambda_i -> (i - 1/2) pi, the error decaying like e^{-lambda}
    lam0 = eigenvalues(MAX_MODES, 0.0)
    np.testing.assert_allclose(lam0[10:], (np.arange(11, MAX_MODES + 1) - 0.5) * np.pi,
                               atol=1e-12)


def test_mode_count_is_capped():
    from piezocantilever.errors import ResourceError
    from piezocantilever.limits import MAX_MODES
    with pytest.raises(ResourceError, match=f"number of modes = {MAX_MODES + 1} is more than"):
        mode_set(presets.prc400(), MAX_MODES + 1)
    with pytest.raises(ResourceError, match="number of modes = 1000000000"):
        eigenvalues(10 ** 9)


def _beyond_the_tip_mass_limit():
    """Every way to ask for a sensor: each must refuse mu = 1.01 MAX_TIP_MASS_RATIO
    (at 1e20 the DPM-1 read 0 V/N against the exact 1183 V/N)."""
    import dataclasses

    import numpy as np

    from piezocantilever.config import load_config_text
    from piezocantilever.design.sweep import sweep
    from piezocantilever.parameters import MAX_TIP_MASS_RATIO, SensorArrays
    base = presets.prc400()
    heavy = 1.01 * MAX_TIP_MASS_RATIO * base.beam_mass
    return {
        "config": lambda: load_config_text(f'preset = "prc400"\n[cantilever]\n'
                                           f'tip_mass = {heavy!r}\n'),
        "with_cantilever": lambda: base.with_cantilever(tip_mass=heavy),
        "replace": lambda: dataclasses.replace(
            base, cantilever=dataclasses.replace(base.cantilever, tip_mass=heavy)),
        "thinner beam": lambda: base.with_cantilever(
            tip_mass=0.99 * MAX_TIP_MASS_RATIO * base.beam_mass).with_cantilever(
            thickness=0.9 * base.cantilever.thickness),
        "sweep": lambda: sweep(base, vary={"tip_mass": [0.0, heavy]}),
        "design arrays": lambda: SensorArrays.around(
            base, {"tip_mass": np.array([heavy])}).sensor(0),
        "eigenvalues": lambda: eigenvalues(2, 1e20),
    }


@pytest.mark.parametrize("path", sorted(_beyond_the_tip_mass_limit()))
def test_every_path_to_a_sensor_refuses_a_tip_mass_beyond_the_limit(path):
    from piezocantilever.errors import PiezocantileverError
    with pytest.raises(PiezocantileverError, match="exceeds 1e\\+12"):
        _beyond_the_tip_mass_limit()[path]()


def test_a_fitted_tip_mass_stays_within_the_limit():
    # the fit's bounds of tip mass and thickness, both at their ends, give a sensor
    # inside the limit: no fit can stop on a refused design
    from piezocantilever.calibration.parameters import build_sensor, calibration_parameter
    from piezocantilever.parameters import MAX_TIP_MASS_RATIO
    base = presets.prc400()
    names = ("thickness", "tip_mass")
    theta = {n: calibration_parameter(n).bounds(base, names) for n in names}
    s = build_sensor(base, {"thickness": theta["thickness"][0],
                            "tip_mass": theta["tip_mass"][1]}, n_modes=3)
    assert s.cantilever.thickness == pytest.approx(0.1 * base.cantilever.thickness)
    assert s.tip_mass_ratio == pytest.approx(MAX_TIP_MASS_RATIO, rel=1e-9)


def test_heavy_tip_mass_up_to_the_limit_and_refused_beyond():
    # mu -> infinity: the beam is a massless spring under a point mass, whose
    # only mode has the static tip-load shape, so the classical DPM-1 sensitivity
    # tends to the exact C_pz D2, with a relative error ~ (33/140) / mu
    # (Rayleigh's effective mass 33/140 m L)
    from piezocantilever.models import dpm
    from piezocantilever.parameters import MAX_TIP_MASS_RATIO
    from piezocantilever.readout import static_sensitivity
    base = presets.prc400()
    for mu in (1e4, 1e8, MAX_TIP_MASS_RATIO):
        s = base.with_cantilever(tip_mass=mu * base.beam_mass)
        assert dpm(s, 1, form="classical").sensitivity() / static_sensitivity(s) - 1 == pytest.approx(
            0.0, abs=max(1e-6, 0.03 / mu))
        lam = eigenvalues(1, mu)[0]
        assert lam ** 4 * mu / 3 == pytest.approx(1 - 33 / 140 / mu, abs=1e-9)
    with pytest.raises(ParameterError, match="exceeds 1e\\+12.*use the LPM"):
        base.with_cantilever(tip_mass=1.01 * MAX_TIP_MASS_RATIO * base.beam_mass)
    with pytest.raises(ParameterError, match="exceeds"):
        eigenvalues(2, 1e20)
