"""The compiled loops (numba, cached on disk). Imported only when a
simulation runs, so that ``import piezocantilever`` never pays numba's
import or compile time.

All loops run in a fixed evaluation order and without ``fastmath``: the
sums are never reassociated, so a run split into chunks gives the same
bits as one run over the whole record (MODEL.md section 10).

Shapes (``n_m`` retained modes, ``n_in`` inputs, ``n_out`` outputs,
``n`` samples):

- ``u`` (n_in, n), C-contiguous; ``y`` (n_out, n) or (n,) for one output;
- mode multipliers ``mr, mi`` (n_m,): real and imaginary parts of the
  discrete eigenvalue mu_i = e^{lambda_i dt};
- input weights ``wr, wi`` (n_m, n_in); output weights ``gr, gi``
  (n_out, n_m); feedthrough ``d`` (n_out, n_in) or (n_in,);
- state ``zr, zi`` (n_m,), updated in place so the next chunk starts where
  this one ended.
"""

from __future__ import annotations

import numba as nb
import numpy as np

__all__ = ["modal_folded", "modal_general", "dense"]

_OPTS = dict(cache=True, nogil=True, fastmath=False, boundscheck=False, error_model="numpy")


_BLOCK = 512  # samples per transposed input block (fits in L1 with the state)


@nb.njit(**_OPTS)
def modal_folded(mr, mi, wr, wi, d, zr, zi, u, y):  # pragma: no cover - compiled
    """One output with C folded into the modal states.

    State zeta_i = g_i z_i, so y[k] = d . u[k] + sum_i Re zeta_i[k] and
    zeta_i[k+1] = mu_i zeta_i[k] + (g_i w_i) . u[k]. The inputs are copied
    block by block into sample-major order, so that one sample's inputs sit
    together in a cache line (about 2x faster than reading n_in rows).
    """
    n_m = mr.shape[0]
    n_in = u.shape[0]
    n = u.shape[1]
    ub = np.empty((_BLOCK, n_in))
    for k0 in range(0, n, _BLOCK):
        m = min(_BLOCK, n - k0)
        for j in range(n_in):
            for k in range(m):
                ub[k, j] = u[j, k0 + k]
        for k in range(m):
            uk = ub[k]
            acc = 0.0
            for j in range(n_in):
                acc += d[j] * uk[j]
            for i in range(n_m):
                a = zr[i]
                b = zi[i]
                acc += a
                dr = 0.0
                di = 0.0
                for j in range(n_in):
                    dr += wr[i, j] * uk[j]
                    di += wi[i, j] * uk[j]
                zr[i] = mr[i] * a - mi[i] * b + dr
                zi[i] = mr[i] * b + mi[i] * a + di
            y[k0 + k] = acc


@nb.njit(**_OPTS)
def modal_general(mr, mi, wr, wi, gr, gi, d, zr, zi, u, y):  # pragma: no cover
    """Several outputs: y[o, k] = Re sum_i g_oi z_i[k] + d_o . u[k]."""
    n_m = mr.shape[0]
    n_in = u.shape[0]
    n_out = gr.shape[0]
    n = u.shape[1]
    ub = np.empty((_BLOCK, n_in))
    for k0 in range(0, n, _BLOCK):
        m = min(_BLOCK, n - k0)
        for j in range(n_in):
            for k in range(m):
                ub[k, j] = u[j, k0 + k]
        for k in range(m):
            uk = ub[k]
            for o in range(n_out):
                acc = 0.0
                for j in range(n_in):
                    acc += d[o, j] * uk[j]
                for i in range(n_m):
                    acc += gr[o, i] * zr[i] - gi[o, i] * zi[i]
                y[o, k0 + k] = acc
            for i in range(n_m):
                a = zr[i]
                b = zi[i]
                dr = 0.0
                di = 0.0
                for j in range(n_in):
                    dr += wr[i, j] * uk[j]
                    di += wi[i, j] * uk[j]
                zr[i] = mr[i] * a - mi[i] * b + dr
                zi[i] = mr[i] * b + mi[i] * a + di


@nb.njit(**_OPTS)
def dense(ad, bd, c, d, x, u, y, scratch):  # pragma: no cover
    """The plain recursion x[k+1] = Ad x[k] + Bd u[k], y[k] = C x[k] + D u[k].

    The fallback when the eigenvector matrix is ill-conditioned (nearly
    coincident modes). ``x`` (n_states,) is updated in place; ``scratch``
    has the same shape.
    """
    ns = ad.shape[0]
    n_in = u.shape[0]
    n_out = c.shape[0]
    n = u.shape[1]
    for k in range(n):
        for o in range(n_out):
            acc = 0.0
            for j in range(n_in):
                acc += d[o, j] * u[j, k]
            for i in range(ns):
                acc += c[o, i] * x[i]
            y[o, k] = acc
        for i in range(ns):
            acc = 0.0
            for j in range(ns):
                acc += ad[i, j] * x[j]
            for j in range(n_in):
                acc += bd[i, j] * u[j, k]
            scratch[i] = acc
        for i in range(ns):
            x[i] = scratch[i]
