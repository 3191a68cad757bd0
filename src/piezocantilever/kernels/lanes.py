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

The loop is written once, below, as a template: a line holding ``@`` stands
for its statements in every lane (``@`` the lane's index, 0 to LANES - 1),
so that every index of a lane is a constant, and ``{fold}`` and ``{total}``
stand for the lane sums in their fixed order (:func:`_expand`). The source
it gives is compiled under this file's name and line numbers, so numba's
cache and the tracebacks of a plain Python run (``NUMBA_DISABLE_JIT=1``)
point here.
"""

from __future__ import annotations

import inspect

import numpy as np  # noqa: F401 - the generated loop uses it

from .jit import kernel

__all__ = ["LANES", "BLOCK", "modal"]

LANES = 8  # modes per group: one AVX-512 or two AVX2 vectors of float64; n_p is a multiple
BLOCK = 128  # samples per block: a block's drive terms stay in L1 cache
_BIG = 1.7976931348623157e308  # the largest float64: |v| <= _BIG is false for inf and NaN


def _halving(terms: list[str]) -> str:
    """The sum of ``terms`` in the order of a vector reduction: the upper
    half added to the lower half, until one term is left."""
    while len(terms) > 1:
        h = len(terms) // 2
        terms = [f"({terms[i]} + {terms[i + h]})" for i in range(h)]
    return terms[0]


def _pairwise(terms: list[str]) -> str:
    """The sum of ``terms`` as a tree of neighbours: ((t0 + t1) + (t2 + t3)) + ..."""
    while len(terms) > 1:
        terms = [f"({terms[i]} + {terms[i + 1]})" for i in range(0, len(terms), 2)]
    return terms[0]


def _expand(template: str) -> str:
    """The source of the template (module docstring): each line holding ``@``
    becomes its statements for lanes 0, 1, ... on that same line (a line
    ending in ``;`` joins the next one, the lanes then taking the group in
    turn), so the source keeps the template's line numbers."""
    lanes = range(LANES)
    text = template.format(
        fold=_halving([f"(h{i} * a{i} - j{i} * b{i})" for i in lanes]),
        total=_pairwise([f"s{i}" for i in lanes]))
    out, group = [], []
    for line in text.split("\n"):
        if "@" not in line:
            out.append(line)
            continue
        group.append(line.strip().rstrip(";"))
        if line.endswith(";"):
            out.append("")
            continue
        indent = line[:len(line) - len(line.lstrip())]
        out.append(indent + "; ".join(s.replace("@", str(i)) for i in lanes for s in group))
        group = []
    return "\n".join(out)


_LINE = inspect.currentframe().f_lineno  # the template starts two lines below
_TEMPLATE = '''\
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
    each output left, lane by lane. The order of every sum, fixed here, is
    that of docs/theory.md section 10.5, so a record split into chunks gives
    the same bits as one run.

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
                g@ = wr[2, gi, @]; g@b = wr[3, gi, @]
                e@ = wi[2, gi, @]; e@b = wi[3, gi, @]
                for k in range(m):
                    x2 = v2[k]
                    x3 = v3[k]
                    # the exit (taken only by a non-finite input, whose block
                    # is refused below) keeps LLVM from vectorising across
                    # samples with scatters: the lanes form the SIMD vectors
                    if not (abs(x2) <= _BIG and abs(x3) <= _BIG):
                        break
                    pr[k, @] = g@ * x2 + g@b * x3
                    pq[k, @] = e@ * x2 + e@b * x3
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
            a@ = zr[gi, @]
            b@ = zi[gi, @]
            r@ = mr[gi, @]
            q@ = mi[gi, @]
            h@ = hr[0, gi, @]
            j@ = hi[0, gi, @]
            hsr = sr[gi]
            hsi = si[gi]
            pr = er[gi]
            pq = ei[gi]
            for k in range(m):
                if keep:  # the states, for the other outputs
                    hsr[k, @] = a@
                    hsi[k, @] = b@
                if fold:
                    y0[k] += {fold}
                x0 = v0[k]
                x1 = v1[k]
                c@ = (r@ * a@ - q@ * b@) + ((wr[0, gi, @] * x0 + wr[1, gi, @] * x1) + pr[k, @]);
                b@ = (r@ * b@ + q@ * a@) + ((wi[0, gi, @] * x0 + wi[1, gi, @] * x1) + pq[k, @]);
                a@ = c@
            zr[gi, @] = a@
            zi[gi, @] = b@
        for o in range(1 if fold else 0, n_out):  # the other outputs, from the states
            yo = y[o, k_out + k0:k_out + k0 + m]
            f = fd[o]
            for k in range(m):
                s@ = 0.0
                for gi in range(n_g):
                    s@ += hr[o, gi, @] * sr[gi, k, @] - hi[o, gi, @] * si[gi, k, @]
                yo[k] = f[k] + {total}
    return -1, -1
'''
_namespace: dict = {}
exec(compile("\n" * (_LINE + 1) + _expand(_TEMPLATE), __file__, "exec"), globals(), _namespace)
modal = kernel(entry=True, slp=True, boundscheck=False)(_namespace["modal"])
