"""The sampled plant (stage + DPM cantilever, ZOH drive, FOH contact force)
against exact continuous solutions."""

import math

import numpy as np
import pytest
import scipy.linalg

from piezocantilever import presets
from piezocantilever.control import Stage
from piezocantilever.kernels.loop import solve_contact
from piezocantilever.models.plant import loop_plant, stage_and_beam
from piezocantilever.models import dpm

SENSOR = presets.prc400()
STAGE = Stage(hysteresis=None)


def _preloaded(n_modes, *, a0, z, ks):
    """Static equilibrium pressed into a spring: state and force."""
    A = stage_and_beam(SENSOR, STAGE, n_modes=n_modes).A
    m = dpm(SENSOR, n_modes, form="static-correction").realization
    k = SENSOR.stiffness
    f0 = ks * k / (ks + k) * (a0 - z)
    x = np.zeros(A.shape[0])
    nb = m.n_states
    x[:nb] = -np.linalg.solve(m.A, m.B[:, 1] * f0)
    x[nb] = a0
    return x, f0


def _run_plant(P, *, n, v, z, ks, a0):
    """Step the sampled plant with a held drive v and a spring contact."""
    x, f = _preloaded(P.n_modes, a0=a0, z=z, ks=ks)
    out = []
    for _ in range(n):
        xs = P.Phi @ x + P.gv * v + P.g0 * f
        ds = xs[P.ia] - z - P.cW @ xs
        rs = xs[P.iad] + P.DW * f / P.h - P.cWd @ xs
        f = solve_contact(0, ks, 0.0, ds, rs, P.alpha, P.beta)
        x = xs + P.g1 * f
        out.append((P.cW @ x + P.DW * f, f))
    return np.array(out)


def _exact_contact(P, *, times, v, z, ks, a0):
    """Coupled linear system in permanent contact, solved by expm."""
    model = stage_and_beam(SENSOR, STAGE, n_modes=P.n_modes)
    A, bv, bf = model.A, model.B[:, 0], model.B[:, 1]
    N = A.shape[0]
    ea = np.zeros(N)
    ea[P.ia] = 1.0
    c = ks / (1 + ks * P.DW)
    Ac = A + np.outer(bf, c * (ea - P.cW))
    const = bv * v - bf * c * z
    M = np.zeros((N + 1, N + 1))
    M[:N, :N] = Ac
    M[:N, N] = const
    x0 = np.zeros(N + 1)
    x0[:N] = _preloaded(P.n_modes, a0=a0, z=z, ks=ks)[0]
    x0[N] = 1.0
    res = []
    for t in times:
        X = scipy.linalg.expm(M * t) @ x0
        f = c * (X[P.ia] - P.cW @ X[:N] - z)
        res.append((P.cW @ X[:N] + P.DW * f, f))
    return np.array(res)


def test_free_stage_step_is_the_exact_second_order_response():
    P = loop_plant(SENSOR, STAGE, n_modes=4, h=2e-6)
    x = np.zeros(P.Phi.shape[0])
    v = 10e-9
    w, zt = STAGE.omega, STAGE.damping_ratio
    wd = w * math.sqrt(1 - zt ** 2)
    for k in range(1, 200):
        x = P.Phi @ x + P.gv * v
        t = k * P.h
        exact = v * (1 - math.exp(-zt * w * t) * (math.cos(wd * t)
                                                   + zt / math.sqrt(1 - zt ** 2) * math.sin(wd * t)))
        assert x[P.ia] == pytest.approx(exact, rel=1e-9, abs=1e-20)


def test_contact_converges_at_second_order_to_the_exact_coupled_solution():
    # pressed in by 100 nm at rest, then the drive steps by 30 nm
    z, ks, a0 = 2e-6, 5.0, 2e-6 + 100e-9
    v = a0 + 30e-9
    T = 120e-6
    errs = []
    for h in (1e-6, 0.5e-6, 0.25e-6):
        P = loop_plant(SENSOR, STAGE, n_modes=4, h=h)
        n = int(round(T / h))
        sim = _run_plant(P, n=n, v=v, z=z, ks=ks, a0=a0)
        fine = _exact_contact(P, times=np.linspace(0, T, 481), v=v, z=z, ks=ks, a0=a0)
        assert np.all(fine[:, 1] > 0)  # the bilateral reference never pulls
        ref = fine[[120, 240, 360, 480]]
        idx = [n // 4 - 1, n // 2 - 1, 3 * n // 4 - 1, n - 1]
        errs.append(np.max(np.abs(sim[idx, 1] - ref[:, 1])) / np.max(ref[:, 1]))
    assert errs[-1] < 1e-3
    # halving the sub-step divides the error by about four
    assert 3.0 < errs[0] / errs[1] < 5.0
    assert 3.0 < errs[1] / errs[2] < 5.0


def test_static_contact_equilibrium():
    # held drive, long wait: f = k_s (a - z - f/k) with k = 3 EI / L^3
    z, ks, v = 2e-6, 5.0, 2e-6 + 100e-9
    stage = Stage(hysteresis=None, damping_ratio=0.7)
    P = loop_plant(SENSOR, stage, n_modes=4, h=1e-6)
    x = np.zeros(P.Phi.shape[0])
    x[P.ia] = z
    f = 0.0
    for _ in range(20000):
        xs = P.Phi @ x + P.gv * v + P.g0 * f
        ds = xs[P.ia] - z - P.cW @ xs
        rs = xs[P.iad] + P.DW * f / P.h - P.cWd @ xs
        f = solve_contact(0, ks, 0.0, ds, rs, P.alpha, P.beta)
        x = xs + P.g1 * f
    k = SENSOR.stiffness
    assert f == pytest.approx(100e-9 * ks * k / (ks + k), rel=1e-6)
