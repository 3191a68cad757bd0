"""The variable-structure observer (paper eqs. 21-25) and Levant's differentiator."""

import numpy as np
import pytest

from piezocantilever.estimation.observer import (LevantDifferentiator,
                                                 VariableStructureObserver, vso_gains)

DT = 1e-6


def test_vso_differentiates_a_sine():
    w = 2 * np.pi * 5e3
    t = np.arange(20000) * DT
    q = np.sin(w * t)
    g = vso_gains(bandwidth_hz=100e3, bound=w ** 2)
    out = VariableStructureObserver(dt=DT, bound=w ** 2, **g).update_many(q)
    err = out[5000:, 1] - w * np.cos(w * t[5000:])
    # the estimate at sample k comes from q up to k: half a sample of lag, w^2 dt / 2,
    # plus the chattering of the switching term, k1 dt per sample
    assert np.max(np.abs(err)) < w ** 2 * DT / 2 + 3 * g["k1"] * DT + 1e-3 * w


def test_vso_without_switching_is_a_linear_observer():
    # k1 = 0: a second-order linear observer; a ramp q = c t is tracked with zero error
    t = np.arange(5000) * DT
    out = VariableStructureObserver(dt=DT, k0=2e5, k1=0.0, k2=1e10).update_many(3.0 * t)
    assert abs(out[-1, 1] - 3.0) < 1e-9


def test_levant_converges_on_a_parabola():
    # q = a t^2 / 2 has q'' = a < Lq: finite-time convergence, then error of order Lq dt
    a, L = 1e6, 2e6
    t = np.arange(20000) * DT
    out = LevantDifferentiator(dt=DT, lipschitz=L, bound=a).update_many(a * t ** 2 / 2)
    err = out[10000:, 1] - a * t[10000:]
    assert np.max(np.abs(err)) < 5 * L * DT


@pytest.mark.parametrize("cls,kw", [
    (VariableStructureObserver, dict(k0=2e5, k1=2e6, k2=1e10)),
    (LevantDifferentiator, dict(lipschitz=2e6)),
])
def test_streaming_equals_batch(cls, kw):
    q = np.sin(np.arange(500) * 0.05)
    a = cls(dt=DT, **kw).update_many(q)[:, 1]
    obs = cls(dt=DT, **kw)
    b = np.array([obs.update(x) for x in q])
    np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("kw,match", [
    (dict(k0=2e5, k1=5.0, k2=1e10, bound=10.0), r"k1 = 5.0 does not exceed .* 10.0"),
    (dict(k0=2e5, k1=10.0, k2=1e10, bound=10.0), r"k1 = 10.0 does not exceed"),
    (dict(k0=3e6, k1=1.0, k2=1e10), r"Euler step diverges"),
    (dict(k0=-1.0, k1=1.0, k2=1e10), r"k0 = -1 must be positive"),
    (dict(k0=1e5, k1=float("nan"), k2=1e10), r"k1 = nan must be"),
])
def test_vso_rejects_gains_that_cannot_converge(kw, match):
    with pytest.raises(ValueError, match=match):
        VariableStructureObserver(dt=DT, **kw)


def test_levant_rejects_small_lipschitz():
    with pytest.raises(ValueError, match=r"Lq = 1.0 does not exceed"):
        LevantDifferentiator(dt=DT, lipschitz=1.0, bound=2.0)
