"""The Kalman filter's steady-state covariance (structure-preserving doubling,
docs/theory.md section 6.7) against scipy's generalised-eigenvalue solver on
well-conditioned problems and against the Riccati equation itself on the
DPM-n designs, whose states span many decades."""

from unittest import mock

import numpy as np
import pytest
import scipy.linalg

from piezocantilever import presets
from piezocantilever.estimation import kalman, make_estimator

RNG = np.random.default_rng(11)


def _residual(F, H, Q, R, P):
    """The filter Riccati equation's residual, entry (i, j) relative to
    sqrt(P_ii P_jj)."""
    S = H @ P @ H.T + R
    res = F @ P @ F.T + Q - F @ P @ H.T @ np.linalg.solve(S, H @ P @ F.T) - P
    d = np.sqrt(np.abs(np.diag(P)))
    return np.max(np.abs(res) / np.outer(d, d))


@pytest.mark.parametrize("n", [1, 3, 8])
def test_doubling_matches_scipy_on_a_well_conditioned_problem(n):
    F = RNG.standard_normal((n, n))
    F *= 0.9 / max(np.abs(np.linalg.eigvals(F)))
    H = RNG.standard_normal((1, n))
    G = RNG.standard_normal((n, 2))
    Q = G @ G.T
    R = np.array([[0.5]])
    P = kalman._filter_riccati(F, H, Q, R)
    ref = scipy.linalg.solve_discrete_are(F.T, H.T, Q, R)
    np.testing.assert_allclose(P, ref, rtol=1e-10, atol=1e-12 * np.max(np.abs(ref)))


def test_an_unstable_unobservable_mode_has_no_solution():
    # a mode outside the unit circle that the measurement does not see: no
    # stabilising solution, and doubling says so (None) instead of returning one
    F = np.diag([1.2, 0.5])
    H = np.array([[0.0, 1.0]])
    Q = np.eye(2)
    assert kalman._filter_riccati(F, H, Q, np.array([[1.0]])) is None


@pytest.mark.parametrize("n_modes", [4, 30])
def test_the_design_solves_its_riccati_equation(n_modes):
    seen = {}
    real = kalman._filter_riccati

    def spy(F, H, Q, R, **kw):
        P = real(F, H, Q, R, **kw)
        seen.update(F=F, H=H, Q=Q, R=R, P=P)
        return P

    with mock.patch.object(kalman, "_filter_riccati", spy):
        make_estimator("kalman", presets.prc400(), dt=1e-6, n_modes=n_modes,
                       warn_nyquist=False)
    assert seen["P"] is not None
    assert _residual(seen["F"], seen["H"], seen["Q"], seen["R"], seen["P"]) < 1e-9
    # the covariance is symmetric positive semi-definite
    P = seen["P"]
    d = np.sqrt(np.abs(np.diag(P)))
    assert np.min(np.linalg.eigvalsh(P / np.outer(d, d))) > -1e-9
