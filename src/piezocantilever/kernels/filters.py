"""The one recursion x[k+1] = Ad x[k] + Bd u[k], y[k] = C x[k] + D u[k]:
its realisation and its compiled step/run family (numba, cached on disk;
docs/theory.md sections 10.2-10.5, 14.2-14.3).

One realisation (:func:`modal_realization`): the real block-diagonal modal
form Ad = T W T^{-1} (``scipy.linalg.cdf2rdf`` of the eigendecomposition of
the balanced Ad) where the balanced eigenvector matrix has a condition number
below :data:`COND_LIMIT`, else the dense form: one limit for every filter and
simulation (section 10.4). The simulator runs it through its SIMD lanes
(:mod:`piezocantilever.kernels.lanes`), the estimators and the closed loop
through :func:`step` and :func:`run`, on one :class:`Recursion` record per
filter with inputs u = [voltage, base], so that a streaming estimator, its
batch call and the closed loop agree sample for sample. The closed loop's
plant is one more such record, inputs [drive, force], stepped by
:func:`modal_advance` (or :func:`dense_advance`) in
:mod:`piezocantilever.kernels.loop`. The packed layout has
shape (n + p, w), the output rows ``[C_j, D_j0, D_j1]`` below the state rows:

``DENSE``
    state rows ``[Ad_r, Bd_r0, Bd_r1]``, w = n + 2 (:func:`dense_step`);
``MODAL``
    the real modal form, each state touching only its neighbours in its
    block: state rows ``[left, diagonal, right, B_r0, B_r1]``,
    w = max(5, n + 2) (:func:`modal_step`).

Missing samples, defined once (docs/theory.md section 14.3): a non-finite
base sample holds the last outputs and leaves the state untouched
(``HELD``); a non-finite voltage runs the prediction step where the filter
has one (a Kalman filter without its measurement update: ``PREDICTED``),
else holds as for the base (:func:`classify`). The simulator, which has no
hold, refuses a non-finite input instead; the rule does not apply to the
closed loop's plant either, whose inputs (the held drive and the solved
contact force) are always finite.
"""

from __future__ import annotations

import math
import dataclasses
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import scipy.linalg

from .jit import kernel

__all__ = ["COND_LIMIT", "DENSE", "MODAL", "STEPPED", "PREDICTED", "HELD", "RealModalForm",
           "Recursion", "balanced_eigenvectors", "modal_realization", "build", "unpack",
           "dense_step", "dense_run", "modal_step", "modal_advance", "dense_advance",
           "classify", "step_parts", "step", "run", "run_outputs"]

COND_LIMIT = 1e6  # balanced eigenvector condition above which the dense form runs
DENSE, MODAL = 0, 1  # Recursion.form
STEPPED, PREDICTED, HELD = 0, 1, 2  # what step() did with a sample


def balanced_eigenvectors(Ad: np.ndarray):
    """Eigenvalues and eigenvectors of Ad after a diagonal balancing.

    Returns (lam (n,), V (n, n) the eigenvectors of Ad itself, cond): ``cond``
    is the 2-norm condition number of the balanced eigenvector matrix, the
    number :data:`COND_LIMIT` is compared with (docs/theory.md sections
    10.3-10.4). Balancing removes the factor omega_i between a mode's
    position and velocity that otherwise inflates the condition.
    """
    Ab, (scale, _) = scipy.linalg.matrix_balance(np.asarray(Ad, float), permute=False,
                                                 separate=True)
    lam, Vb = np.linalg.eig(Ab)
    cond = float(np.linalg.cond(Vb)) if np.all(np.isfinite(Vb)) else math.inf
    return lam, scale[:, None] * Vb, cond


@dataclass(frozen=True)
class RealModalForm:
    """A discrete model in real block-diagonal modal coordinates z, x = T z."""

    W: np.ndarray  # (n, n) T^{-1} Ad T: 1x1 blocks (real poles), [[a, b], [-b, a]] (a +- i b)
    B: np.ndarray  # (n, n_inputs) T^{-1} Bd
    C: np.ndarray  # (n_outputs, n) C T
    D: np.ndarray  # (n_outputs, n_inputs)
    T: np.ndarray  # (n, n) modal basis (real and imaginary parts of the eigenvectors)
    Tinv: np.ndarray  # (n, n)
    blocks: np.ndarray  # int (n_blocks,): each block's first state (2x2 if the next is 2 on)
    condition: float  # 2-norm condition number of the balanced eigenvector matrix

    def block_sizes(self) -> np.ndarray:
        """1 or 2 for each block."""
        return np.diff(np.append(self.blocks, self.W.shape[0]))

    def outputs(self, rows) -> "RealModalForm":
        """The same form computing only the output rows ``rows``."""
        return dataclasses.replace(self, C=self.C[rows], D=self.D[rows])


def modal_realization(Ad, Bd, C, D) -> RealModalForm | None:
    """The real block-diagonal modal form of a discrete model (module
    docstring), or None when it does not apply: eigenvector condition at or
    above :data:`COND_LIMIT`, eigenvalues not in exact conjugate pairs, or a
    basis that does not give a block-diagonal W.

    Complex pairs come first (largest imaginary part first), then the real
    poles, each pair as one 2x2 block.
    """
    Ad = np.asarray(Ad, dtype=float)
    n = Ad.shape[0]
    lam, V, cond = balanced_eigenvectors(Ad)
    if not cond < COND_LIMIT:
        return None
    order = np.argsort(-np.abs(lam.imag), kind="stable")  # keep conjugate pairs adjacent
    lam, V = lam[order], V[:, order]
    try:
        W, T = scipy.linalg.cdf2rdf(lam, V)
    except ValueError:  # eigenvalues not in exact conjugate pairs
        return None
    blocks, r = [], 0
    while r < n:
        blocks.append(r)
        r += 2 if lam[r].imag != 0.0 else 1
    band = np.zeros((n, n), dtype=bool)
    for r0, size in zip(blocks, np.diff(blocks + [n])):
        band[r0:r0 + size, r0:r0 + size] = True
    if np.any(W[~band] != 0):
        return None
    Tinv = np.linalg.inv(T)
    return RealModalForm(W=W, B=Tinv @ np.asarray(Bd, dtype=float),
                         C=np.asarray(C, dtype=float) @ T, D=np.asarray(D, dtype=float),
                         T=T, Tinv=Tinv, blocks=np.array(blocks, dtype=np.int64),
                         condition=cond)


class Recursion(NamedTuple):
    """One discrete LTI filter as the compiled loops run it (module docstring)."""

    form: int  # DENSE or MODAL
    M: np.ndarray  # (n + p, w) the packed filter
    predict: np.ndarray  # (n + p, n + 2) the packed dense prediction step, or (0, 0)
    x: np.ndarray  # (n,) the state, updated in place
    y: np.ndarray  # (p,) the outputs of the last sample that was not held
    xn: np.ndarray  # (n,) scratch for the dense update


def _modal_pack(m: RealModalForm) -> np.ndarray:
    """The packed MODAL matrix of a real modal form."""
    n, p = m.W.shape[0], m.C.shape[0]
    P = np.zeros((n + p, max(5, n + 2)))
    P[1:n, 0] = np.diag(m.W, -1)
    P[:n, 1] = np.diag(m.W)
    P[:n - 1, 2] = np.diag(m.W, 1)
    P[:n, 3:5] = m.B
    P[n:, :n] = m.C
    P[n:, n:n + 2] = m.D
    return np.ascontiguousarray(P)


def _dense_pack(Ad, Bd, C, D) -> np.ndarray:
    return np.ascontiguousarray(np.block([[Ad, Bd], [C, D]]), dtype=float)


def build(Ad, Bd, C, D, *, predictor=None, form: str = "auto"):
    """(the :class:`Recursion` of a filter with inputs [voltage, base], T).

    ``Ad, Bd, C, D`` of shapes (n, n), (n, 2), (p, n), (p, 2); ``predictor``
    the (Ad, Bd, C, D) of its prediction step, if any; ``form="auto"`` the real
    modal form when it is well-conditioned, else (or ``"dense"``) the dense
    one. T (n, n) maps the modal state to the filter's (x = T z), None when dense.
    """
    Ad, Bd, C, D = (np.ascontiguousarray(a, dtype=float) for a in (Ad, Bd, C, D))
    n, p = Ad.shape[0], C.shape[0]
    real = modal_realization(Ad, Bd, C, D) if form == "auto" else None
    if real is None:
        M, T, kind = _dense_pack(Ad, Bd, C, D), None, DENSE
    else:
        M, T, kind = _modal_pack(real), real.T, MODAL
    if predictor is None:
        pred = np.zeros((0, 0))
    else:
        PA, PB, PC, PD = (np.asarray(a, dtype=float) for a in predictor)
        if T is not None:
            Ti = real.Tinv
            PA, PB, PC = Ti @ PA @ T, Ti @ PB, PC @ T
        pred = _dense_pack(PA, PB, PC, PD)
    rec = Recursion(form=kind, M=M, predict=pred, x=np.zeros(n), y=np.zeros(p),
                    xn=np.zeros(n))
    return rec, T


def unpack(M: np.ndarray, n: int):
    """(Ad, Bd, C, D) of a packed DENSE matrix with n states."""
    return M[:n, :n], M[:n, n:n + 2], M[n:, :n], M[n:, n:n + 2]


@kernel(inline=True)
def dense_step(M, x, u0, u1, y, xn):  # pragma: no cover - compiled
    """One sample of the dense form: y = C x + D u of the state before the
    update (written to y, returned y[0]), then x <- Ad x + Bd u. Sums run
    left to right: D u first, then the states in order."""
    n = x.shape[0]
    p = y.shape[0]
    for j in range(p):
        acc = M[n + j, n] * u0 + M[n + j, n + 1] * u1
        for i in range(n):
            acc += M[n + j, i] * x[i]
        y[j] = acc
    for r in range(n):
        acc = M[r, n] * u0 + M[r, n + 1] * u1
        for i in range(n):
            acc += M[r, i] * x[i]
        xn[r] = acc
    for r in range(n):
        x[r] = xn[r]
    return y[0]


@kernel(entry=True, boundscheck=False)
def dense_run(M, x, u, y, xn):  # pragma: no cover - compiled
    """The dense form with any number m of inputs over a chunk: u (m, n_time),
    y (p, n_time), M packed as for :func:`dense_step` with w = n + m. The same
    products in the same order as :func:`dense_step`: for each sample the
    outputs D u + C x of the state before the update, then x <- Bd u + Ad x."""
    n = x.shape[0]
    p = y.shape[0]
    m = u.shape[0]
    for k in range(u.shape[1]):
        for j in range(p):
            acc = 0.0
            for i in range(m):
                acc += M[n + j, n + i] * u[i, k]
            for i in range(n):
                acc += M[n + j, i] * x[i]
            y[j, k] = acc
        for r in range(n):
            acc = 0.0
            for i in range(m):
                acc += M[r, n + i] * u[i, k]
            for i in range(n):
                acc += M[r, i] * x[i]
            xn[r] = acc
        for r in range(n):
            x[r] = xn[r]


@kernel(inline=True)
def modal_step(M, x, u0, u1, y):  # pragma: no cover - compiled
    """One sample of the real modal form: the outputs of the state before the
    update, then each state r from its own old value, the inputs, its left
    neighbour's old value and its right neighbour's (not yet updated)."""
    n = x.shape[0]
    p = y.shape[0]
    for j in range(p):
        acc = M[n + j, n] * u0 + M[n + j, n + 1] * u1
        for i in range(n):
            acc += M[n + j, i] * x[i]
        y[j] = acc
    prev = 0.0
    for r in range(n):
        cur = x[r]
        acc = M[r, 1] * cur + M[r, 3] * u0 + M[r, 4] * u1
        if r > 0:
            acc += M[r, 0] * prev
        if r < n - 1:
            acc += M[r, 2] * x[r + 1]
        prev = cur
        x[r] = acc
    return y[0]


@kernel(inline=True)
def classify(has_predictor, u0, u1):  # pragma: no cover - compiled
    """What a sample of voltage u0 and base u1 makes the filter do: the
    missing-sample rules of the module docstring, in one place."""
    if not math.isfinite(u1):
        return HELD
    if not math.isfinite(u0):
        return PREDICTED if has_predictor else HELD
    return STEPPED


@kernel(entry=True, inline=True)
def step_parts(form, M, P, x, y, xn, u0, u1):  # pragma: no cover - compiled
    """:func:`step` on the fields of a :class:`Recursion` (``step_parts(*rec,
    u0, u1)``): the form a call from Python takes, since arrays pass to a
    compiled function faster than a tuple of them."""
    status = classify(P.shape[0] != 0, u0, u1)
    if status == STEPPED:
        if form == MODAL:
            modal_step(M, x, u0, u1, y)
        else:
            dense_step(M, x, u0, u1, y, xn)
    elif status == PREDICTED:
        dense_step(P, x, 0.0, u1, y, xn)
    return status


@kernel(entry=True, inline=True)
def step(rec, u0, u1):  # pragma: no cover - compiled
    """One sample of voltage u0 and base u1: returns STEPPED, PREDICTED or
    HELD (module docstring); the outputs are then in ``rec.y``."""
    return step_parts(rec.form, rec.M, rec.predict, rec.x, rec.y, rec.xn, u0, u1)


@kernel(inline=True)
def modal_advance(M, x, u0, u1):  # pragma: no cover - compiled
    """:func:`modal_step` for the closed loop's plant: two outputs, the
    second input's term added last, y_j = (D_j0 u0 + C_j x) + D_j1 u1 (the
    states in order), returned as (y_0, y_1); then the same update. The
    plant packs C Ad and C Bd + D as its output rows, so these are the
    outputs of the state after the update
    (:meth:`piezocantilever.models.plant.LoopPlant.predicted`), and the
    force, solved from them, reaches the next outputs through one product.
    No missing-sample rule: the plant's inputs are always finite."""
    n = x.shape[0]
    y0 = M[n, n] * u0
    y1 = M[n + 1, n] * u0
    for i in range(n):
        y0 += M[n, i] * x[i]
        y1 += M[n + 1, i] * x[i]
    y0 += M[n, n + 1] * u1
    y1 += M[n + 1, n + 1] * u1
    prev = 0.0
    for r in range(n):
        cur = x[r]
        acc = M[r, 1] * cur + M[r, 3] * u0 + M[r, 4] * u1
        if r > 0:
            acc += M[r, 0] * prev
        if r < n - 1:
            acc += M[r, 2] * x[r + 1]
        prev = cur
        x[r] = acc
    return y0, y1


@kernel
def dense_advance(M, x, u0, u1, y, xn):  # pragma: no cover - compiled
    """:func:`modal_advance` in the dense form: :func:`dense_step`, its
    outputs summed as there (D u first)."""
    dense_step(M, x, u0, u1, y, xn)
    return y[0], y[1]


@kernel
def _modal_stretch(co, c, d, a, x, voltage, base, out, k0, k1):  # pragma: no cover - compiled
    """:func:`modal_step` over samples k0, k0 + 1, ... while the sample after
    the current one is finite, at most up to k1 - 1 (k1 < n_time), writing the
    first ``out.shape[1]`` outputs of each; returns the first sample not run
    (so the step that runs it leaves every output of a stepped sample in y).
    The same products and sums in the same order as :func:`modal_step` (every
    term, zeros included), on the packed columns laid out once as contiguous
    rows of ``co`` (left, diagonal, right, B_0, B_1), the output rows ``c`` and
    feedthrough columns ``d`` (q, 2), the state in the buffer ``a`` and the
    edge states taken apart, so no branch is left inside a sample."""
    if k0 >= k1 or not (math.isfinite(voltage[k0]) and math.isfinite(base[k0])
                        and math.isfinite(voltage[k0 + 1]) and math.isfinite(base[k0 + 1])):
        return k0
    n = x.shape[0]
    q = out.shape[1]
    left = co[0]
    diag = co[1]
    right = co[2]
    b0 = co[3]
    b1 = co[4]
    for i in range(n):
        a[i] = x[i]
    last = n - 1
    k = k0
    u0 = voltage[k]
    u1 = base[k]
    while k < k1:
        v0 = voltage[k + 1]
        v1 = base[k + 1]
        if not (math.isfinite(v0) and math.isfinite(v1)):
            break
        for j in range(q):
            acc = d[j, 0] * u0 + d[j, 1] * u1
            for i in range(n):
                acc += c[j, i] * a[i]
            out[k, j] = acc
        if n == 1:
            a[0] = diag[0] * a[0] + b0[0] * u0 + b1[0] * u1
        elif n > 1:
            prev = a[0]
            a[0] = diag[0] * prev + b0[0] * u0 + b1[0] * u1 + right[0] * a[1]
            for r in range(1, last):
                cur = a[r]
                a[r] = diag[r] * cur + b0[r] * u0 + b1[r] * u1 + left[r] * prev + \
                    right[r] * a[r + 1]
                prev = cur
            a[last] = diag[last] * a[last] + b0[last] * u0 + b1[last] * u1 + left[last] * prev
        u0 = v0
        u1 = v1
        k += 1
    for i in range(n):
        x[i] = a[i]
    return k


@kernel(entry=True)
def run_outputs(form, M, P, x, y, xn, voltage, base, out):  # pragma: no cover - compiled
    """:func:`run` writing only the first q = ``out.shape[1]`` outputs of each
    sample to out (n_time, q), q <= p: the same state sequence and outputs,
    bit for bit, with the other outputs left uncomputed, except those of every
    sample that a missing one follows and of the last, which ``y`` holds as
    :func:`step` leaves it (a hold repeats all of them). In the modal form,
    stretches of finite samples run the batch loop :func:`_modal_stretch`;
    each sample that ends a stretch, each missing one and every sample of the
    dense form run :func:`step_parts`. Returns the status of the last sample
    (STEPPED for an empty chunk)."""
    q = out.shape[1]
    n = voltage.shape[0]
    ns = x.shape[0]
    status = STEPPED
    if form == MODAL:
        co = np.empty((5, ns))
        for r in range(ns):
            co[0, r] = M[r, 0]
            co[1, r] = M[r, 1]
            co[2, r] = M[r, 2]
            co[3, r] = M[r, 3]
            co[4, r] = M[r, 4]
        c = M[ns:ns + q, :ns].copy()
        d = M[ns:ns + q, ns:ns + 2].copy()
        a = np.empty(ns)
    k = n - n  # (not the literal 0, which numba would first type the callee with)
    while k < n:
        if form == MODAL:
            k = _modal_stretch(co, c, d, a, x, voltage, base, out, k, n - 1)
        status = step_parts(form, M, P, x, y, xn, voltage[k], base[k])
        for j in range(q):
            out[k, j] = y[j]
        k += 1
    return status


# :func:`step` over a chunk, on the fields of a :class:`Recursion`
# (``run(*rec, voltage, base, out)``): out (n_time, p) gets the outputs of
# every sample (the held ones repeated); :func:`run_outputs` with every output
run = run_outputs
