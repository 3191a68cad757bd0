"""The compiled loops (numba, cached on disk). Imported only when a
simulation runs, so that ``import piezocantilever`` never pays numba's
import or compile time.

Two loops, each compiled for one signature only (the arrays are always
float64, the inputs always passed the same way), so that a fresh install
compiles each at most once, on its first use, and later processes load it
from the disk cache (``cache=True``):

:func:`modal`
    the modal recursion of every model with a modal form, any number of
    inputs and outputs, optionally the states (as extra outputs);
:func:`dense`
    the plain recursion, the fallback for ill-conditioned eigenvectors.

Neither uses ``fastmath``: every sum is evaluated in an order fixed in the
source, so a run split into chunks gives the same bits as one run over the
whole record (docs/theory.md section 10.5).
"""

from __future__ import annotations

import numba as nb
import numpy as np


__all__ = ["LANES", "BLOCK", "modal", "dense"]

_OPTS = dict(cache=True, nogil=True, fastmath=False, boundscheck=False, error_model="numpy")

LANES = 8  # modes per group: two AVX2 vectors of float64; n_p is a multiple
BLOCK = 128  # samples per block: a block's drive terms stay in L1 cache
_BIG = 1.7976931348623157e308  # the largest float64: |v| <= _BIG is false for inf and NaN


@nb.njit(**_OPTS)
def _modal(mr, mi, wr, wi, hr, hi, d, fold, zr, zi, u0, u1, u2, u3, ux, t, tol,
           y, k_out):  # pragma: no cover - compiled
    """Advance the modal states over one chunk and write the outputs.

    The modes come in groups of :data:`LANES` (padding modes have mu = 0
    and zero weights, so their states stay zero); arrays indexed
    [..., group, lane]. State (structure of arrays) zr, zi (n_g, LANES):
    real and imaginary parts of the scaled modal coordinates
    zeta_i = c_i z_i, updated in place::

        zeta_i[k+1] = mu_i zeta_i[k] + sum_j w_ij u_j[k]
        y_o[k] = sum_j d_oj u_j[k] + sum_i Re(h_oi zeta_i[k])

    with ``fold`` = 1 meaning h_0i = 1 (output 0 folded into the states:
    y_0 = d_0 . u + sum_i Re zeta_i, no multiply). A row whose weights are
    all real (outputs that see the modes in phase with output 0, as every
    deflection and strain output of a cantilever does) costs one multiply
    a mode.

    Each block of :data:`BLOCK` samples runs in passes: the checks and the
    feedthrough; for each group, the recursion over the block with the
    group's states in registers, one SIMD lane per mode, its drive terms
    sum_j w_ij u_j[k] formed in the same loop (left to right over the
    inputs, the order of the plain loop; the weights of inputs the model
    lacks are zero, so four are always summed, exactly), recording the
    states; then each output, lane by lane (lane l sums the modes l, l + 8, ... in order), the lanes added as
    a fixed tree, y = fd + (((s0 + s1) + (s2 + s3)) + ((s4 + s5) + (s6 + s7))).
    The order is fixed in the source, so a record split into chunks gives
    the same bits as one run; it is not the left-to-right order of a plain
    loop (docs/theory.md section 10.5). Every index of a lane is a
    constant, which lets LLVM's SLP vectoriser form the SIMD instructions.

    Parameters
    ----------
    mr, mi : (n_g, LANES)
        mu_i.
    wr, wi : (max(n_in, 4), n_g, LANES)
        Input weights; rows n_in .. 3 are zero.
    hr, hi : (n_out, n_g, LANES)
        Output weights (row 0 unused when ``fold``).
    d : (n_out, n_in)
        Feedthrough; it gives n_in.
    fold : int
    zr, zi : (n_g, LANES)
    u0, u1, u2, u3 : (n,)
        Inputs 1-4 as separate arrays (no stacking); a slot past n_in is any
        finite array of length n (its weights are zero).
    ux : (n_in - 4, n)
        Inputs beyond the fourth (shape (0, 0) when there are none).
    t : (n,) or (0,)
        Sample instants of the chunk: each step t[k + 1] - t[k] must equal
        ``tol[0]`` within ``tol[1]``; empty when the caller checks time.
    tol : (2,)
        The step dt and its tolerance [s].
    y : (n_out, n_total)
        Outputs; this chunk's samples go to columns k_out .. k_out + n.

    Returns
    -------
    (int, int)
        The first sample with a non-finite input, and the first time step
        off the uniform grid (k: t[k + 1] - t[k]), each -1 when none. The
        loop stops before the block holding the first bad value.
    """
    n_g = mr.shape[0]
    n_in = d.shape[1]
    n_out = hr.shape[0]
    n = u0.shape[0]
    check_t = t.shape[0] > 0
    dt = tol[0]
    dtol = tol[1]
    extra = n_in > 4
    pr = np.zeros((n_g, BLOCK, LANES))
    pi = np.zeros((n_g, BLOCK, LANES))
    sr = np.empty((n_g, BLOCK, LANES))
    si = np.empty((n_g, BLOCK, LANES))
    fd = np.zeros((n_out, BLOCK))
    cplx = np.zeros(n_out, np.bool_)  # rows with complex weights (else real only)
    for o in range(n_out):
        for gi in range(n_g):
            for l in range(LANES):
                if hi[o, gi, l] != 0.0:
                    cplx[o] = True
    for k0 in range(0, n, BLOCK):
        m = min(BLOCK, n - k0)
        # -- checks: counts (which vectorise), then the position if any
        if check_t:
            mt = min(m, t.shape[0] - 1 - k0)
            tb = t[k0:k0 + mt + 1]
            nbad = 0
            for k in range(mt):
                nbad += not (abs((tb[k + 1] - tb[k]) - dt) <= dtol)
            if nbad:
                for k in range(mt):
                    if not (abs((tb[k + 1] - tb[k]) - dt) <= dtol):
                        return -1, k0 + k
        v0 = u0[k0:k0 + m]
        v1 = u1[k0:k0 + m]
        v2 = u2[k0:k0 + m]
        v3 = u3[k0:k0 + m]
        for j in range(n_in):
            if j == 0:
                uj = v0
            elif j == 1:
                uj = v1
            elif j == 2:
                uj = v2
            elif j == 3:
                uj = v3
            else:
                uj = ux[j - 4, k0:k0 + m]
            nbad = 0
            for k in range(m):
                nbad += not (abs(uj[k]) <= _BIG)
            if nbad:
                for k in range(m):
                    if not (abs(uj[k]) <= _BIG):
                        return k0 + k, -1
            # the feedthrough, left to right over the inputs
            for o in range(n_out):
                a = d[o, j]
                f = fd[o]
                if j == 0:
                    for k in range(m):
                        f[k] = a * uj[k]
                else:
                    for k in range(m):
                        f[k] += a * uj[k]
            if j >= 4:  # inputs beyond the fourth: their drive terms, summed here
                for gi in range(n_g):
                    w0, w1, w2, w3, w4, w5, w6, w7 = wr[j, gi, 0], wr[j, gi, 1], wr[j, gi, 2], wr[j, gi, 3], wr[j, gi, 4], wr[j, gi, 5], wr[j, gi, 6], wr[j, gi, 7]
                    p = pr[gi]
                    for k in range(m):
                        v = uj[k]
                        p[k, 0] += w0 * v
                        p[k, 1] += w1 * v
                        p[k, 2] += w2 * v
                        p[k, 3] += w3 * v
                        p[k, 4] += w4 * v
                        p[k, 5] += w5 * v
                        p[k, 6] += w6 * v
                        p[k, 7] += w7 * v
                    w0, w1, w2, w3, w4, w5, w6, w7 = wi[j, gi, 0], wi[j, gi, 1], wi[j, gi, 2], wi[j, gi, 3], wi[j, gi, 4], wi[j, gi, 5], wi[j, gi, 6], wi[j, gi, 7]
                    p = pi[gi]
                    for k in range(m):
                        v = uj[k]
                        p[k, 0] += w0 * v
                        p[k, 1] += w1 * v
                        p[k, 2] += w2 * v
                        p[k, 3] += w3 * v
                        p[k, 4] += w4 * v
                        p[k, 5] += w5 * v
                        p[k, 6] += w6 * v
                        p[k, 7] += w7 * v
        for gi in range(n_g):
            a0, a1, a2, a3, a4, a5, a6, a7 = zr[gi, 0], zr[gi, 1], zr[gi, 2], zr[gi, 3], zr[gi, 4], zr[gi, 5], zr[gi, 6], zr[gi, 7]
            b0, b1, b2, b3, b4, b5, b6, b7 = zi[gi, 0], zi[gi, 1], zi[gi, 2], zi[gi, 3], zi[gi, 4], zi[gi, 5], zi[gi, 6], zi[gi, 7]
            r0, r1, r2, r3, r4, r5, r6, r7 = mr[gi, 0], mr[gi, 1], mr[gi, 2], mr[gi, 3], mr[gi, 4], mr[gi, 5], mr[gi, 6], mr[gi, 7]
            q0, q1, q2, q3, q4, q5, q6, q7 = mi[gi, 0], mi[gi, 1], mi[gi, 2], mi[gi, 3], mi[gi, 4], mi[gi, 5], mi[gi, 6], mi[gi, 7]
            ext_r, ext_i, hsr, hsi = pr[gi], pi[gi], sr[gi], si[gi]
            for k in range(m):
                hsr[k, 0], hsr[k, 1], hsr[k, 2], hsr[k, 3], hsr[k, 4], hsr[k, 5], hsr[k, 6], hsr[k, 7] = a0, a1, a2, a3, a4, a5, a6, a7
                hsi[k, 0], hsi[k, 1], hsi[k, 2], hsi[k, 3], hsi[k, 4], hsi[k, 5], hsi[k, 6], hsi[k, 7] = b0, b1, b2, b3, b4, b5, b6, b7
                x0, x1, x2, x3 = v0[k], v1[k], v2[k], v3[k]
                pr0 = (((wr[0, gi, 0] * x0 + wr[1, gi, 0] * x1) + wr[2, gi, 0] * x2)
                        + wr[3, gi, 0] * x3)
                pr1 = (((wr[0, gi, 1] * x0 + wr[1, gi, 1] * x1) + wr[2, gi, 1] * x2)
                        + wr[3, gi, 1] * x3)
                pr2 = (((wr[0, gi, 2] * x0 + wr[1, gi, 2] * x1) + wr[2, gi, 2] * x2)
                        + wr[3, gi, 2] * x3)
                pr3 = (((wr[0, gi, 3] * x0 + wr[1, gi, 3] * x1) + wr[2, gi, 3] * x2)
                        + wr[3, gi, 3] * x3)
                pr4 = (((wr[0, gi, 4] * x0 + wr[1, gi, 4] * x1) + wr[2, gi, 4] * x2)
                        + wr[3, gi, 4] * x3)
                pr5 = (((wr[0, gi, 5] * x0 + wr[1, gi, 5] * x1) + wr[2, gi, 5] * x2)
                        + wr[3, gi, 5] * x3)
                pr6 = (((wr[0, gi, 6] * x0 + wr[1, gi, 6] * x1) + wr[2, gi, 6] * x2)
                        + wr[3, gi, 6] * x3)
                pr7 = (((wr[0, gi, 7] * x0 + wr[1, gi, 7] * x1) + wr[2, gi, 7] * x2)
                        + wr[3, gi, 7] * x3)
                pi0 = (((wi[0, gi, 0] * x0 + wi[1, gi, 0] * x1) + wi[2, gi, 0] * x2)
                        + wi[3, gi, 0] * x3)
                pi1 = (((wi[0, gi, 1] * x0 + wi[1, gi, 1] * x1) + wi[2, gi, 1] * x2)
                        + wi[3, gi, 1] * x3)
                pi2 = (((wi[0, gi, 2] * x0 + wi[1, gi, 2] * x1) + wi[2, gi, 2] * x2)
                        + wi[3, gi, 2] * x3)
                pi3 = (((wi[0, gi, 3] * x0 + wi[1, gi, 3] * x1) + wi[2, gi, 3] * x2)
                        + wi[3, gi, 3] * x3)
                pi4 = (((wi[0, gi, 4] * x0 + wi[1, gi, 4] * x1) + wi[2, gi, 4] * x2)
                        + wi[3, gi, 4] * x3)
                pi5 = (((wi[0, gi, 5] * x0 + wi[1, gi, 5] * x1) + wi[2, gi, 5] * x2)
                        + wi[3, gi, 5] * x3)
                pi6 = (((wi[0, gi, 6] * x0 + wi[1, gi, 6] * x1) + wi[2, gi, 6] * x2)
                        + wi[3, gi, 6] * x3)
                pi7 = (((wi[0, gi, 7] * x0 + wi[1, gi, 7] * x1) + wi[2, gi, 7] * x2)
                        + wi[3, gi, 7] * x3)
                if extra:
                    pr0 += ext_r[k, 0]
                    pr1 += ext_r[k, 1]
                    pr2 += ext_r[k, 2]
                    pr3 += ext_r[k, 3]
                    pr4 += ext_r[k, 4]
                    pr5 += ext_r[k, 5]
                    pr6 += ext_r[k, 6]
                    pr7 += ext_r[k, 7]
                    pi0 += ext_i[k, 0]
                    pi1 += ext_i[k, 1]
                    pi2 += ext_i[k, 2]
                    pi3 += ext_i[k, 3]
                    pi4 += ext_i[k, 4]
                    pi5 += ext_i[k, 5]
                    pi6 += ext_i[k, 6]
                    pi7 += ext_i[k, 7]
                c0 = (r0 * a0 - q0 * b0) + pr0
                c1 = (r1 * a1 - q1 * b1) + pr1
                c2 = (r2 * a2 - q2 * b2) + pr2
                c3 = (r3 * a3 - q3 * b3) + pr3
                c4 = (r4 * a4 - q4 * b4) + pr4
                c5 = (r5 * a5 - q5 * b5) + pr5
                c6 = (r6 * a6 - q6 * b6) + pr6
                c7 = (r7 * a7 - q7 * b7) + pr7
                b0 = (r0 * b0 + q0 * a0) + pi0
                b1 = (r1 * b1 + q1 * a1) + pi1
                b2 = (r2 * b2 + q2 * a2) + pi2
                b3 = (r3 * b3 + q3 * a3) + pi3
                b4 = (r4 * b4 + q4 * a4) + pi4
                b5 = (r5 * b5 + q5 * a5) + pi5
                b6 = (r6 * b6 + q6 * a6) + pi6
                b7 = (r7 * b7 + q7 * a7) + pi7
                a0, a1, a2, a3, a4, a5, a6, a7 = c0, c1, c2, c3, c4, c5, c6, c7
            zr[gi, 0], zr[gi, 1], zr[gi, 2], zr[gi, 3], zr[gi, 4], zr[gi, 5], zr[gi, 6], zr[gi, 7] = a0, a1, a2, a3, a4, a5, a6, a7
            zi[gi, 0], zi[gi, 1], zi[gi, 2], zi[gi, 3], zi[gi, 4], zi[gi, 5], zi[gi, 6], zi[gi, 7] = b0, b1, b2, b3, b4, b5, b6, b7
        for o in range(n_out):
            yo = y[o, k_out + k0:k_out + k0 + m]
            f = fd[o]
            if o == 0 and fold:
                for k in range(m):
                    s0, s1, s2, s3, s4, s5, s6, s7 = sr[0, k, 0], sr[0, k, 1], sr[0, k, 2], sr[0, k, 3], sr[0, k, 4], sr[0, k, 5], sr[0, k, 6], sr[0, k, 7]
                    for gi in range(1, n_g):
                        s0 += sr[gi, k, 0]
                        s1 += sr[gi, k, 1]
                        s2 += sr[gi, k, 2]
                        s3 += sr[gi, k, 3]
                        s4 += sr[gi, k, 4]
                        s5 += sr[gi, k, 5]
                        s6 += sr[gi, k, 6]
                        s7 += sr[gi, k, 7]
                    yo[k] = f[k] + (((s0 + s1) + (s2 + s3)) + ((s4 + s5) + (s6 + s7)))
            elif not cplx[o]:
                for k in range(m):
                    s0, s1, s2, s3, s4, s5, s6, s7 = hr[o, 0, 0] * sr[0, k, 0], hr[o, 0, 1] * sr[0, k, 1], hr[o, 0, 2] * sr[0, k, 2], hr[o, 0, 3] * sr[0, k, 3], hr[o, 0, 4] * sr[0, k, 4], hr[o, 0, 5] * sr[0, k, 5], hr[o, 0, 6] * sr[0, k, 6], hr[o, 0, 7] * sr[0, k, 7]
                    for gi in range(1, n_g):
                        s0 += hr[o, gi, 0] * sr[gi, k, 0]
                        s1 += hr[o, gi, 1] * sr[gi, k, 1]
                        s2 += hr[o, gi, 2] * sr[gi, k, 2]
                        s3 += hr[o, gi, 3] * sr[gi, k, 3]
                        s4 += hr[o, gi, 4] * sr[gi, k, 4]
                        s5 += hr[o, gi, 5] * sr[gi, k, 5]
                        s6 += hr[o, gi, 6] * sr[gi, k, 6]
                        s7 += hr[o, gi, 7] * sr[gi, k, 7]
                    yo[k] = f[k] + (((s0 + s1) + (s2 + s3)) + ((s4 + s5) + (s6 + s7)))
            else:
                for k in range(m):
                    s0, s1, s2, s3, s4, s5, s6, s7 = hr[o, 0, 0] * sr[0, k, 0] - hi[o, 0, 0] * si[0, k, 0], hr[o, 0, 1] * sr[0, k, 1] - hi[o, 0, 1] * si[0, k, 1], hr[o, 0, 2] * sr[0, k, 2] - hi[o, 0, 2] * si[0, k, 2], hr[o, 0, 3] * sr[0, k, 3] - hi[o, 0, 3] * si[0, k, 3], hr[o, 0, 4] * sr[0, k, 4] - hi[o, 0, 4] * si[0, k, 4], hr[o, 0, 5] * sr[0, k, 5] - hi[o, 0, 5] * si[0, k, 5], hr[o, 0, 6] * sr[0, k, 6] - hi[o, 0, 6] * si[0, k, 6], hr[o, 0, 7] * sr[0, k, 7] - hi[o, 0, 7] * si[0, k, 7]
                    for gi in range(1, n_g):
                        s0 += hr[o, gi, 0] * sr[gi, k, 0] - hi[o, gi, 0] * si[gi, k, 0]
                        s1 += hr[o, gi, 1] * sr[gi, k, 1] - hi[o, gi, 1] * si[gi, k, 1]
                        s2 += hr[o, gi, 2] * sr[gi, k, 2] - hi[o, gi, 2] * si[gi, k, 2]
                        s3 += hr[o, gi, 3] * sr[gi, k, 3] - hi[o, gi, 3] * si[gi, k, 3]
                        s4 += hr[o, gi, 4] * sr[gi, k, 4] - hi[o, gi, 4] * si[gi, k, 4]
                        s5 += hr[o, gi, 5] * sr[gi, k, 5] - hi[o, gi, 5] * si[gi, k, 5]
                        s6 += hr[o, gi, 6] * sr[gi, k, 6] - hi[o, gi, 6] * si[gi, k, 6]
                        s7 += hr[o, gi, 7] * sr[gi, k, 7] - hi[o, gi, 7] * si[gi, k, 7]
                    yo[k] = f[k] + (((s0 + s1) + (s2 + s3)) + ((s4 + s5) + (s6 + s7)))
    return -1, -1


_compiled = False


def modal(*args):  # pragma: no cover - thin wrapper
    """Run :func:`_modal`, compiling (or loading) it first on the first call.

    numba leaves LLVM's SLP vectoriser off by default; it is what turns the
    per-lane statements of :func:`_modal` into SIMD instructions, so the
    one compilation of this kernel runs with it on (under numba's compiler
    lock, restoring the setting after). The object code then goes to the
    disk cache like any other.
    """
    global _compiled
    if not _compiled:
        from numba.core import config
        from numba.core.compiler_lock import global_compiler_lock
        with global_compiler_lock:
            old = config.SLP_VECTORIZE
            config.SLP_VECTORIZE = 1
            try:
                _modal.compile(tuple(nb.typeof(a) for a in args))
            finally:
                config.SLP_VECTORIZE = old
        _compiled = True
    return _modal(*args)


@nb.njit(**_OPTS)
def dense(ad, bd, c, d, x, u, y, scratch):  # pragma: no cover
    """The plain recursion x[k+1] = Ad x[k] + Bd u[k], y[k] = C x[k] + D u[k].

    The fallback when the eigenvector matrix is ill-conditioned (nearly
    coincident modes). ``u`` (n_in, n); ``x`` (n_states,) is updated in
    place; ``scratch`` has the same shape.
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
