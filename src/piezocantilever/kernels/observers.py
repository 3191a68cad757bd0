"""Compiled derivative observers and the paper's estimation path (numba,
cached on disk; docs/theory.md sections 6.8 and 7).

The variable-structure observer step :func:`vso_step` is the one the
streaming observers, the paper path and the closed loop all run.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .jit import kernel
from .filters import dense_step

__all__ = ["VSO", "vso_step", "vso_run", "levant_run", "PaperPath", "paper_run"]


class VSO(NamedTuple):
    """Gains of one variable-structure observer (docs/theory.md section 7.1):
    ``q_hat' = p + k0 q~``, ``p' = k1 sgn(q~) + k2 q~``."""

    k0: float  # [1/s]
    k1: float  # [unit of q / s^2]
    k2: float  # [1/s^2]


@kernel(inline=True)
def vso_step(state, q, dt, k0, k1, k2):  # pragma: no cover - compiled
    """One explicit-Euler step of the variable-structure observer (paper eqs.
    21-25, docs/theory.md section 7.3). ``state`` = [q_hat, p] is updated in
    place; returns the derivative estimate p + k0 (q - q_hat) of the state
    before the update."""
    qh = state[0]
    p = state[1]
    e = q - qh
    sg = 1.0 if e > 0.0 else (-1.0 if e < 0.0 else 0.0)
    d = p + k0 * e
    state[0] = qh + dt * d
    state[1] = p + dt * (k1 * sg + k2 * e)
    return d


@kernel(entry=True)
def vso_run(q, state, dt, k0, k1, k2, out):  # pragma: no cover - compiled
    """:func:`vso_step` over a chunk; out (n_time, 2) gets [q_hat, estimate
    of q'] at each sample, from the state before the sample's update."""
    for k in range(q.shape[0]):
        out[k, 0] = state[0]
        out[k, 1] = vso_step(state, q[k], dt, k0, k1, k2)


@kernel(entry=True)
def levant_run(q, state, dt, lip, out):  # pragma: no cover - compiled
    """Levant's first-order robust exact differentiator (docs/theory.md section 7.4),
    explicit Euler at step ``dt``; state = [z0, z1], out (n_time, 2) = [z0, z1]."""
    z0 = state[0]
    z1 = state[1]
    a = 1.5 * np.sqrt(lip)
    b = 1.1 * lip
    for k in range(q.shape[0]):
        e = z0 - q[k]
        sg = 1.0 if e > 0.0 else (-1.0 if e < 0.0 else 0.0)
        out[k, 0] = z0
        out[k, 1] = z1
        z0n = z0 + dt * (-a * np.sqrt(abs(e)) * sg + z1)
        z1 = z1 - dt * b * sg
        z0 = z0n
    state[0] = z0
    state[1] = z1


class PaperPath(NamedTuple):
    """Constants of the paper's estimation path (docs/theory.md section 6.8), in
    the order :func:`paper_run` takes them (``paper_run(v, b, *path, ...)``;
    scalars pass to a compiled function faster than a record does)."""

    dt: float  # [s]
    eps: float  # complementary-filter crossover [rad/s]
    position: bool  # base input is a position (else the measured S'')
    v_k0: float  # observer of V_o' (VSO gains k0, k1, k2)
    v_k1: float
    v_k2: float
    s_k0: float  # S -> S' (position input)
    s_k1: float
    s_k2: float
    r_k0: float  # S' -> S''
    r_k1: float
    r_k2: float


@kernel(entry=True)
def paper_run(v, b, dt, eps, position, v_k0, v_k1, v_k2, s_k0, s_k1, s_k2, r_k0, r_k1, r_k2,
              obs, M, x, y, xn, out):  # pragma: no cover - compiled
    """The paper path over a chunk; out (n_time, 4) = [force, V_o', V_c, S''].

    The constants are the fields of :class:`PaperPath`; ``obs`` = [V_hat,
    p_V, S_hat, p_S, S'_hat, p_S', V_c] is updated in place; M, x, y, xn are
    the stabilised inverse as a dense
    :class:`~piezocantilever.kernels.filters.Recursion`, driven by V_c and S''.
    """
    denom = 1.0 + eps * dt
    sv = obs[0:2]
    sb = obs[2:4]
    sr = obs[4:6]
    for k in range(v.shape[0]):
        dv = vso_step(sv, v[k], dt, v_k0, v_k1, v_k2)
        if position:
            ds = vso_step(sb, b[k], dt, s_k0, s_k1, s_k2)
            acc = vso_step(sr, ds, dt, r_k0, r_k1, r_k2)
        else:
            acc = b[k]
        obs[6] = (obs[6] + dt * dv + eps * dt * v[k]) / denom
        u0 = obs[6]
        out[k, 0] = dense_step(M, x, u0, acc, y, xn)
        out[k, 1] = dv
        out[k, 2] = u0
        out[k, 3] = acc
