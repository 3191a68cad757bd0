"""The SIMD lane specialisation of the modal run: the one loop written lane
by lane (docs/theory.md section 10.2).

:func:`modal` runs the real block-diagonal modal form of
:mod:`piezocantilever.kernels.filters` (a 2x2 rotation block is one complex
lane, a real pole a lane whose second coordinate stays zero), eight modes
at a time, with any number of inputs and outputs, for the simulator
(:class:`piezocantilever.kernels.modal.Simulator`). It is compiled for one
signature only (float64 arrays, the inputs always passed the same way),
with LLVM's SLP vectoriser on (:func:`piezocantilever.kernels.jit.kernel`).
Its arithmetic is the MODAL step of :mod:`piezocantilever.kernels.filters`
with the sums grouped by lane; the order of every sum is fixed in the
source (docs/theory.md section 10.5).
"""

from __future__ import annotations

import numpy as np

from .jit import kernel

__all__ = ["LANES", "BLOCK", "modal"]

LANES = 8  # modes per group: one AVX-512 or two AVX2 vectors of float64; n_p is a multiple
BLOCK = 128  # samples per block: a block's drive terms stay in L1 cache
_BIG = 1.7976931348623157e308  # the largest float64: |v| <= _BIG is false for inf and NaN


@kernel(entry=True, slp=True, boundscheck=False)
def modal(mr, mi, wr, wi, hr, hi, d, zr, zi, u0, u1, u2, u3, ux, t, tol,
           y, k_out):  # pragma: no cover - compiled
    """Advance the modal states over one chunk and write the outputs.

    The modes come in groups of :data:`LANES` (padding modes have mu = 0
    and zero weights, so their states stay zero); arrays are indexed
    [..., group, lane]. The state (structure of arrays) zr, zi
    (n_g, LANES) holds the real and imaginary parts of the scaled modal
    coordinates zeta_i = c_i z_i, updated in place::

        zeta_i[k+1] = mu_i zeta_i[k] + sum_j w_ij u_j[k]
        y_o[k] = sum_j d_oj u_j[k] + sum_i Re(h_oi zeta_i[k])

    Each block of :data:`BLOCK` samples runs in passes: the drive terms of
    inputs 3-4 (one pass writing them, lane by lane); the checks, the
    feedthrough and the drive terms of inputs 5 and up, added to them; for
    each group, the recursion over the block with the group's states in
    registers, one SIMD lane per mode, the drive terms of inputs 1-2 formed
    in the same loop, and, for a model of one group (eight modes or fewer),
    the first output too, the states recorded when an output is left; then
    each output left, lane by lane (lane l sums the modes l, l + 8, ... in
    order). The order of every sum is fixed in the source (docs/theory.md
    section 10.5): the drive term is
    (w_1 u_1 + w_2 u_2) + (((w_3 u_3 + w_4 u_4) + w_5 u_5) + ...); the first
    output of one group d . u + (((p0 + p4) + (p2 + p6)) + ((p1 + p5) +
    (p3 + p7))) of the lanes' products p (the halving order of a vector
    reduction); any other output
    d . u + (((s0 + s1) + (s2 + s3)) + ((s4 + s5) + (s6 + s7))) of the lane
    sums s; the feedthrough left to right. So a record split into chunks
    gives the same bits as one run. Every index of a lane is a constant,
    which lets LLVM's SLP vectoriser form the SIMD instructions.

    Parameters
    ----------
    mr, mi : (n_g, LANES)
        mu_i.
    wr, wi : (max(n_in, 4), n_g, LANES)
        Input weights (a row for an input the model lacks is zero).
    hr, hi : (n_out, n_g, LANES)
        Output weights; n_out >= 1.
    d : (n_out, n_in)
        Feedthrough; it gives n_in.
    zr, zi : (n_g, LANES)
    u0, u1, u2, u3 : (n,)
        Inputs 1-4 as separate arrays (no stacking); a slot past n_in is
        any finite array of length n (its weights are zero).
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
    nl = wr.shape[2]  # = LANES
    check_t = t.shape[0] > 0
    fold = n_g == 1  # one group: the first output is summed in the recursion
    keep = n_out > 1 or not fold  # the states are kept for the output pass
    dt = tol[0]
    dtol = tol[1]
    er = np.zeros((n_g, BLOCK, LANES))  # drive terms of inputs 3 and up (zero for n_in <= 2)
    ei = np.zeros((n_g, BLOCK, LANES))
    sr = np.empty((n_g, BLOCK, LANES))  # the states of the block
    si = np.empty((n_g, BLOCK, LANES))
    fd = np.zeros((n_out, BLOCK))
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
        if n_in > 2:  # inputs 3-4 (stores only), lane by lane
            for gi in range(n_g):
                pr = er[gi]
                pq = ei[gi]
                g0 = wr[2, gi, 0]
                g0b = wr[3, gi, 0]
                g1 = wr[2, gi, 1]
                g1b = wr[3, gi, 1]
                g2 = wr[2, gi, 2]
                g2b = wr[3, gi, 2]
                g3 = wr[2, gi, 3]
                g3b = wr[3, gi, 3]
                g4 = wr[2, gi, 4]
                g4b = wr[3, gi, 4]
                g5 = wr[2, gi, 5]
                g5b = wr[3, gi, 5]
                g6 = wr[2, gi, 6]
                g6b = wr[3, gi, 6]
                g7 = wr[2, gi, 7]
                g7b = wr[3, gi, 7]
                e0 = wi[2, gi, 0]
                e0b = wi[3, gi, 0]
                e1 = wi[2, gi, 1]
                e1b = wi[3, gi, 1]
                e2 = wi[2, gi, 2]
                e2b = wi[3, gi, 2]
                e3 = wi[2, gi, 3]
                e3b = wi[3, gi, 3]
                e4 = wi[2, gi, 4]
                e4b = wi[3, gi, 4]
                e5 = wi[2, gi, 5]
                e5b = wi[3, gi, 5]
                e6 = wi[2, gi, 6]
                e6b = wi[3, gi, 6]
                e7 = wi[2, gi, 7]
                e7b = wi[3, gi, 7]
                for k in range(m):
                    x2 = v2[k]
                    x3 = v3[k]
                    # the exit (taken only by a non-finite input, whose block
                    # is refused below) keeps LLVM from vectorising across
                    # samples with scatters: the lanes form the SIMD vectors
                    if not (abs(x2) <= _BIG and abs(x3) <= _BIG):
                        break
                    pr[k, 0] = g0 * x2 + g0b * x3
                    pr[k, 1] = g1 * x2 + g1b * x3
                    pr[k, 2] = g2 * x2 + g2b * x3
                    pr[k, 3] = g3 * x2 + g3b * x3
                    pr[k, 4] = g4 * x2 + g4b * x3
                    pr[k, 5] = g5 * x2 + g5b * x3
                    pr[k, 6] = g6 * x2 + g6b * x3
                    pr[k, 7] = g7 * x2 + g7b * x3
                    pq[k, 0] = e0 * x2 + e0b * x3
                    pq[k, 1] = e1 * x2 + e1b * x3
                    pq[k, 2] = e2 * x2 + e2b * x3
                    pq[k, 3] = e3 * x2 + e3b * x3
                    pq[k, 4] = e4 * x2 + e4b * x3
                    pq[k, 5] = e5 * x2 + e5b * x3
                    pq[k, 6] = e6 * x2 + e6b * x3
                    pq[k, 7] = e7 * x2 + e7b * x3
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
            for o in range(n_out):
                a = d[o, j]
                f = fd[o]
                if j == 0:
                    for k in range(m):
                        f[k] = a * uj[k]
                else:
                    for k in range(m):
                        f[k] += a * uj[k]
            if j >= 4:  # inputs 5 and up, added to inputs 3-4 (below)
                for gi in range(n_g):
                    pr = er[gi]
                    pq = ei[gi]
                    for k in range(m):
                        v = uj[k]
                        for l in range(nl):
                            pr[k, l] += wr[j, gi, l] * v
                            pq[k, l] += wi[j, gi, l] * v
        y0 = y[0, k_out + k0:k_out + k0 + m]  # output 1, when summed in the recursion
        if fold:
            f0 = fd[0]
            for k in range(m):
                y0[k] = f0[k]
        for gi in range(n_g):
            a0 = zr[gi, 0]
            a1 = zr[gi, 1]
            a2 = zr[gi, 2]
            a3 = zr[gi, 3]
            a4 = zr[gi, 4]
            a5 = zr[gi, 5]
            a6 = zr[gi, 6]
            a7 = zr[gi, 7]
            b0 = zi[gi, 0]
            b1 = zi[gi, 1]
            b2 = zi[gi, 2]
            b3 = zi[gi, 3]
            b4 = zi[gi, 4]
            b5 = zi[gi, 5]
            b6 = zi[gi, 6]
            b7 = zi[gi, 7]
            r0 = mr[gi, 0]
            r1 = mr[gi, 1]
            r2 = mr[gi, 2]
            r3 = mr[gi, 3]
            r4 = mr[gi, 4]
            r5 = mr[gi, 5]
            r6 = mr[gi, 6]
            r7 = mr[gi, 7]
            q0 = mi[gi, 0]
            q1 = mi[gi, 1]
            q2 = mi[gi, 2]
            q3 = mi[gi, 3]
            q4 = mi[gi, 4]
            q5 = mi[gi, 5]
            q6 = mi[gi, 6]
            q7 = mi[gi, 7]
            h0 = hr[0, gi, 0]
            h1 = hr[0, gi, 1]
            h2 = hr[0, gi, 2]
            h3 = hr[0, gi, 3]
            h4 = hr[0, gi, 4]
            h5 = hr[0, gi, 5]
            h6 = hr[0, gi, 6]
            h7 = hr[0, gi, 7]
            j0 = hi[0, gi, 0]
            j1 = hi[0, gi, 1]
            j2 = hi[0, gi, 2]
            j3 = hi[0, gi, 3]
            j4 = hi[0, gi, 4]
            j5 = hi[0, gi, 5]
            j6 = hi[0, gi, 6]
            j7 = hi[0, gi, 7]
            hsr = sr[gi]
            hsi = si[gi]
            pr = er[gi]
            pq = ei[gi]
            for k in range(m):
                if keep:  # the states, for the other outputs
                    hsr[k, 0] = a0
                    hsr[k, 1] = a1
                    hsr[k, 2] = a2
                    hsr[k, 3] = a3
                    hsr[k, 4] = a4
                    hsr[k, 5] = a5
                    hsr[k, 6] = a6
                    hsr[k, 7] = a7
                    hsi[k, 0] = b0
                    hsi[k, 1] = b1
                    hsi[k, 2] = b2
                    hsi[k, 3] = b3
                    hsi[k, 4] = b4
                    hsi[k, 5] = b5
                    hsi[k, 6] = b6
                    hsi[k, 7] = b7
                if fold:
                    y0[k] += (((h0 * a0 - j0 * b0) + (h4 * a4 - j4 * b4))
                              + ((h2 * a2 - j2 * b2) + (h6 * a6 - j6 * b6))) \
                        + (((h1 * a1 - j1 * b1) + (h5 * a5 - j5 * b5))
                           + ((h3 * a3 - j3 * b3) + (h7 * a7 - j7 * b7)))
                x0 = v0[k]
                x1 = v1[k]
                c0 = (r0 * a0 - q0 * b0) + ((wr[0, gi, 0] * x0 + wr[1, gi, 0] * x1) + pr[k, 0])
                b0 = (r0 * b0 + q0 * a0) + ((wi[0, gi, 0] * x0 + wi[1, gi, 0] * x1) + pq[k, 0])
                a0 = c0
                c1 = (r1 * a1 - q1 * b1) + ((wr[0, gi, 1] * x0 + wr[1, gi, 1] * x1) + pr[k, 1])
                b1 = (r1 * b1 + q1 * a1) + ((wi[0, gi, 1] * x0 + wi[1, gi, 1] * x1) + pq[k, 1])
                a1 = c1
                c2 = (r2 * a2 - q2 * b2) + ((wr[0, gi, 2] * x0 + wr[1, gi, 2] * x1) + pr[k, 2])
                b2 = (r2 * b2 + q2 * a2) + ((wi[0, gi, 2] * x0 + wi[1, gi, 2] * x1) + pq[k, 2])
                a2 = c2
                c3 = (r3 * a3 - q3 * b3) + ((wr[0, gi, 3] * x0 + wr[1, gi, 3] * x1) + pr[k, 3])
                b3 = (r3 * b3 + q3 * a3) + ((wi[0, gi, 3] * x0 + wi[1, gi, 3] * x1) + pq[k, 3])
                a3 = c3
                c4 = (r4 * a4 - q4 * b4) + ((wr[0, gi, 4] * x0 + wr[1, gi, 4] * x1) + pr[k, 4])
                b4 = (r4 * b4 + q4 * a4) + ((wi[0, gi, 4] * x0 + wi[1, gi, 4] * x1) + pq[k, 4])
                a4 = c4
                c5 = (r5 * a5 - q5 * b5) + ((wr[0, gi, 5] * x0 + wr[1, gi, 5] * x1) + pr[k, 5])
                b5 = (r5 * b5 + q5 * a5) + ((wi[0, gi, 5] * x0 + wi[1, gi, 5] * x1) + pq[k, 5])
                a5 = c5
                c6 = (r6 * a6 - q6 * b6) + ((wr[0, gi, 6] * x0 + wr[1, gi, 6] * x1) + pr[k, 6])
                b6 = (r6 * b6 + q6 * a6) + ((wi[0, gi, 6] * x0 + wi[1, gi, 6] * x1) + pq[k, 6])
                a6 = c6
                c7 = (r7 * a7 - q7 * b7) + ((wr[0, gi, 7] * x0 + wr[1, gi, 7] * x1) + pr[k, 7])
                b7 = (r7 * b7 + q7 * a7) + ((wi[0, gi, 7] * x0 + wi[1, gi, 7] * x1) + pq[k, 7])
                a7 = c7
            zr[gi, 0] = a0
            zr[gi, 1] = a1
            zr[gi, 2] = a2
            zr[gi, 3] = a3
            zr[gi, 4] = a4
            zr[gi, 5] = a5
            zr[gi, 6] = a6
            zr[gi, 7] = a7
            zi[gi, 0] = b0
            zi[gi, 1] = b1
            zi[gi, 2] = b2
            zi[gi, 3] = b3
            zi[gi, 4] = b4
            zi[gi, 5] = b5
            zi[gi, 6] = b6
            zi[gi, 7] = b7
        for o in range(1 if fold else 0, n_out):  # the other outputs, from the states
            yo = y[o, k_out + k0:k_out + k0 + m]
            f = fd[o]
            for k in range(m):
                s0 = 0.0
                s1 = 0.0
                s2 = 0.0
                s3 = 0.0
                s4 = 0.0
                s5 = 0.0
                s6 = 0.0
                s7 = 0.0
                for gi in range(n_g):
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
