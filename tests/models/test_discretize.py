"""LinearModel.discretize against scipy.signal.cont2discrete and a fine
continuous-time integration (docs/theory.md section 10.1)."""

import numpy as np
import pytest
import scipy.signal
from scipy.integrate import solve_ivp

from piezocantilever.errors import ParameterError
from piezocantilever.models import LinearModel
from piezocantilever.models.statespace import hold_integrals


def _model(rng, n=4, m=2, p=2):
    A = rng.normal(size=(n, n)) - 3 * np.eye(n)
    return LinearModel(A=A, B=rng.normal(size=(n, m)), C=rng.normal(size=(p, n)),
                       D=rng.normal(size=(p, m)), input_names=tuple(f"u{i}" for i in range(m)),
                       output_names=tuple(f"y{i}" for i in range(p)),
                       state_names=tuple(f"x{i}" for i in range(n)))


@pytest.mark.parametrize("hold,method", [("zoh", "zoh"), ("triangle", "foh")])
def test_matches_scipy(hold, method):
    lm = _model(np.random.default_rng(1))
    dm = lm.discretize(0.05, hold=hold)
    Ad, Bd, Cd, Dd, _ = scipy.signal.cont2discrete((lm.A, lm.B, lm.C, lm.D), 0.05, method=method)
    for a, b in ((dm.Ad, Ad), (dm.Bd, Bd), (dm.C, Cd), (dm.D, Dd)):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-13)


def test_mixed_holds_follow_a_piecewise_linear_and_a_held_input():
    """Input 0 linear between samples, input 1 held: the discrete outputs equal
    the continuous system's at the sample instants."""
    rng = np.random.default_rng(2)
    lm = _model(rng)
    dt, n = 0.1, 30
    u = rng.normal(size=(n + 1, 2))
    dm = lm.discretize(dt, hold=("triangle", "zoh"))

    def u_of(t):
        k = min(int(t / dt), n - 1)
        a = t / dt - k
        return np.array([u[k, 0] + a * (u[k + 1, 0] - u[k, 0]), u[k, 1]])

    tk = dt * np.arange(n)
    sol = solve_ivp(lambda t, x: lm.A @ x + lm.B @ u_of(t), (0, tk[-1]), np.zeros(4),
                    t_eval=tk, rtol=1e-11, atol=1e-13, max_step=dt / 50)
    y_ref = (lm.C @ sol.y).T + u[:n] @ lm.D.T
    y = np.empty((n, 2))
    # x(0) = 0, so the causal state starts at xi = -Gamma2 u[0] for the triangle input
    _, _, G2 = hold_integrals(lm.A, lm.B, dt)
    xi = -G2[:, 0] * u[0, 0]
    for k in range(n):
        y[k] = dm.C @ xi + dm.D @ u[k]
        xi = dm.Ad @ xi + dm.Bd @ u[k]
    np.testing.assert_allclose(y, y_ref, atol=1e-8)


def test_refuses_unknown_hold():
    lm = _model(np.random.default_rng(3))
    with pytest.raises(ParameterError, match="hold"):
        lm.discretize(0.1, hold="cubic")
    with pytest.raises(ParameterError, match="2 inputs"):
        lm.discretize(0.1, hold=("zoh",))
