"""Exact zero-order-hold simulation in modal coordinates, run by compiled
loops (docs/theory.md section 10).

Approach
--------
The discrete model x[k+1] = Ad x[k] + Bd u[k], y[k] = C x[k] + D u[k]
(Ad = e^{A dt}, Bd from the same matrix exponential: exact for inputs held
over each sample) is diagonalised once, Ad = V diag(mu) V^{-1}. A real
model's complex eigenvalues come in conjugate pairs with conjugate
eigenvectors, so only the member with Im mu > 0 is kept and its output
weight doubled: y[k] = D u[k] + Re sum_i g_i z_i[k] with g_i = 2 (C V)_i
(1 for a real eigenvalue), z_i[k+1] = mu_i z_i[k] + w_i . u[k],
w_i = (V^{-1} Bd)_i. The first output's weights are folded into the
states (zeta_i = g_0i z_i), the other outputs weighted by g_oi / g_0i, so
each sample costs, per mode, one complex multiply and one complex input
dot product, plus one complex product per output: about
2 n_modes (2 + n_inputs + n_outputs) flops a sample, against
(2 n_modes)^2 + ... for the dense recursion. The compiled loop runs the
modes in SIMD lanes, eight at a time, with their states in registers
(:func:`piezocantilever.kernels._jit._modal`, docs/theory.md section 10.2).

Before the eigendecomposition Ad is balanced (a diagonal similarity,
``scipy.linalg.matrix_balance``): a mode's position and velocity differ by
a factor omega_i (up to 1e7 rad/s here), which otherwise leaves V
ill-conditioned by the same factor. If the balanced eigenvector matrix is
still ill-conditioned (cond > 1e6, nearly coincident modes, where the
modal form would lose digits), the dense recursion runs instead, compiled
the same way.

Every sum runs in an order fixed in the loop's source (no ``fastmath``;
docs/theory.md section 10.5), so a record split into chunks gives
bit-identical outputs to one run (:class:`Simulator` carries the modal
state across chunks), whatever the number of threads.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from ..errors import ParameterError

__all__ = ["ModalForm", "modal_form", "Simulator", "COND_LIMIT", "balanced_eigenvectors"]

COND_LIMIT = 1e6  # balanced eigenvector condition above which a dense loop runs (all filters)
_COND_FORCED = 1e12  # above this even method="modal" is refused


def _balanced_eig(Ad: np.ndarray):
    """(lam, Vb, scale, cond): the eigenvectors Vb of the balanced Ad, whose
    eigenvectors are scale[:, None] * Vb, and the condition number of Vb."""
    Ab, (scale, _) = scipy.linalg.matrix_balance(np.asarray(Ad, float), permute=False,
                                                 separate=True)
    lam, Vb = np.linalg.eig(Ab)
    cond = float(np.linalg.cond(Vb)) if np.all(np.isfinite(Vb)) else math.inf
    return lam, Vb, scale, cond


def balanced_eigenvectors(Ad: np.ndarray):
    """Eigenvalues and eigenvectors of Ad after a diagonal balancing.

    Returns (lam (n,), V (n, n) the eigenvectors of Ad itself, cond): ``cond``
    is the 2-norm condition number of the balanced eigenvector matrix, the
    number :data:`COND_LIMIT` is compared with (docs/theory.md sections
    10.3-10.4). Balancing removes the factor omega_i between a mode's
    position and velocity that otherwise inflates the condition.
    """
    lam, Vb, scale, cond = _balanced_eig(Ad)
    return lam, scale[:, None] * Vb, cond


@dataclass(frozen=True)
class ModalForm:
    """A discrete model in modal coordinates (one of each conjugate pair).

    Attributes
    ----------
    mu : ndarray, complex, shape (n_m,)
        Discrete eigenvalues e^{lambda_i dt} kept (Im >= 0).
    W : ndarray, complex, shape (n_m, n_inputs)
        Input weights, rows of V^{-1} Bd.
    G : ndarray, complex, shape (n_outputs, n_m)
        Output weights (C V)_i, doubled for a conjugate pair.
    V : ndarray, complex, shape (n_states, n_m)
        Eigenvectors, doubled for a pair: x = Re(V z).
    Vinv : ndarray, complex, shape (n_m, n_states)
        Rows of V^{-1}: z = Vinv x.
    D : ndarray, shape (n_outputs, n_inputs)
    condition : float
        2-norm condition number of the balanced eigenvector matrix.
    """

    mu: np.ndarray
    W: np.ndarray
    G: np.ndarray
    V: np.ndarray
    Vinv: np.ndarray
    D: np.ndarray
    condition: float


def modal_form(Ad: np.ndarray, Bd: np.ndarray, C: np.ndarray, D: np.ndarray) -> ModalForm:
    """Diagonalise the discrete model (see the module docstring).

    Parameters
    ----------
    Ad : ndarray, shape (n_states, n_states)
    Bd : ndarray, shape (n_states, n_inputs)
    C : ndarray, shape (n_outputs, n_states)
    D : ndarray, shape (n_outputs, n_inputs)

    Returns
    -------
    ModalForm
        ``condition`` is ``inf`` when the eigenvalues do not come out as
        exact conjugate pairs (then only the dense loop may be used).
    """
    Ad = np.asarray(Ad, dtype=float)
    n = Ad.shape[0]
    lam, Vb, scale, cond = _balanced_eig(Ad)
    keep, weight = [], []
    i = 0
    while i < n:
        if lam[i].imag == 0.0:
            keep.append(i)
            weight.append(1.0)
            i += 1
        elif lam[i].imag > 0 and i + 1 < n and lam[i + 1] == np.conj(lam[i]):
            keep.append(i)
            weight.append(2.0)
            i += 2
        else:
            cond = float("inf")
            keep.append(i)
            weight.append(1.0)
            i += 1
    if not np.isfinite(cond):
        keep, weight = list(range(n)), [1.0] * n
    keep = np.array(keep, dtype=int)
    weight = np.array(weight)
    Vfull = scale[:, None] * Vb  # eigenvectors of Ad itself
    try:
        Vinv_full = np.linalg.solve(Vb, np.diag(1.0 / scale).astype(complex)) \
            if np.isfinite(cond) else np.full((n, n), np.nan + 0j)
    except np.linalg.LinAlgError:  # exactly defective: no eigenbasis
        cond = float("inf")
        Vinv_full = np.full((n, n), np.nan + 0j)
    V = Vfull[:, keep] * weight[None, :]
    Vinv = Vinv_full[keep]
    W = Vinv @ np.asarray(Bd, dtype=float)
    G = np.asarray(C, dtype=float) @ V
    return ModalForm(mu=lam[keep], W=W, G=G, V=V, Vinv=Vinv,
                     D=np.asarray(D, dtype=float), condition=cond)


def _parts(a) -> tuple[np.ndarray, np.ndarray]:
    """Real and imaginary parts of a complex array, each C-ordered."""
    a = np.asarray(a, dtype=complex)
    return np.ascontiguousarray(a.real), np.ascontiguousarray(a.imag)


def _as_inputs(u, n_inputs: int) -> tuple[np.ndarray, ...]:
    """The inputs as a tuple of 1-D float64 arrays of equal length, without
    copying any that already are (the rows of a C-ordered 2-D array are)."""
    if isinstance(u, (list, tuple)):
        rows = tuple(np.ascontiguousarray(r, dtype=float) for r in u)
        if len(rows) != n_inputs or any(r.ndim != 1 for r in rows) \
                or len({r.shape[0] for r in rows}) > 1:
            raise ParameterError(
                f"inputs are {len(rows)} arrays of shapes {[r.shape for r in rows]}, "
                f"expected {n_inputs} 1-D arrays of one length")
        return rows
    u = np.asarray(u, dtype=float)
    if u.ndim != 2 or u.shape[0] != n_inputs:
        raise ParameterError(f"inputs have shape {u.shape}, expected "
                             f"({n_inputs}, n_samples) or a sequence of {n_inputs} arrays")
    return tuple(np.ascontiguousarray(r) for r in u)


def _first_nonuniform(t: np.ndarray, dt: float, tol: float, chunk: int = 1 << 16) -> int:
    """First k with |t[k+1] - t[k] - dt| > tol, or -1: in chunks, so that
    no temporary is larger than ``chunk`` samples."""
    for a in range(0, max(len(t) - 1, 0), chunk):
        d = np.diff(t[a:a + chunk + 1])
        bad = ~(np.abs(d - dt) <= tol)
        if bad.any():
            return a + int(np.argmax(bad))
    return -1


def _first_nonfinite(inputs, chunk: int = 1 << 16) -> int:
    """First sample at which any input is not finite, or -1 (chunked)."""
    n = len(inputs[0]) if inputs else 0
    for a in range(0, n, chunk):
        bad = np.zeros(min(chunk, n - a), dtype=bool)
        for r in inputs:
            bad |= ~np.isfinite(r[a:a + chunk])
        if bad.any():
            return a + int(np.argmax(bad))
    return -1


class Simulator:
    """A discrete model run chunk by chunk, its state carried between chunks.

    Outputs of successive :meth:`run` calls, concatenated, equal the outputs
    of one call on the concatenated inputs, bit for bit.

    The modal loop keeps the states as structure of arrays and folds the
    output weights into the states: each mode's coordinate is scaled by
    its weight in the first output row (zeta_i = g_0i z_i), so that output
    costs one addition per mode and every other output one complex
    product (docs/theory.md section 10.2).

    Parameters
    ----------
    Ad, Bd, C, D : ndarray
        The discrete model, shapes as in :func:`modal_form`.
    x0 : array_like, shape (n_states,), optional
        Initial state (zero when omitted).
    states : bool
        Also return the states x[k] from :meth:`run`.
    method : {"auto", "modal", "dense"}
        ``auto`` takes the modal loop unless the eigenvector matrix is
        ill-conditioned (module docstring).

    Examples
    --------
    >>> import numpy as np
    >>> sim = Simulator(Ad=np.array([[0.5]]), Bd=np.array([[1.0]]),
    ...                 C=np.array([[1.0]]), D=np.array([[0.0]]))
    >>> sim.run(np.ones((1, 3)))[0].tolist()
    [[0.0, 1.0, 1.5]]
    >>> sim.run(np.ones((1, 2)))[0].tolist()
    [[1.75, 1.875]]
    """

    def __init__(self, *, Ad, Bd, C, D, x0=None, states: bool = False,
                 method: str = "auto") -> None:
        if method not in ("auto", "modal", "dense"):
            raise ParameterError(f"method = {method!r} must be 'auto', 'modal' or 'dense'")
        self.Ad = np.ascontiguousarray(Ad, dtype=float)
        self.Bd = np.ascontiguousarray(Bd, dtype=float)
        self.C = np.ascontiguousarray(C, dtype=float)
        self.D = np.ascontiguousarray(D, dtype=float)
        n = self.Ad.shape[0]
        if self.Ad.ndim != 2 or self.Bd.ndim != 2 or self.C.ndim != 2 or self.D.ndim != 2 \
                or self.Ad.shape != (n, n) or self.Bd.shape[0] != n or self.C.shape[1] != n \
                or self.D.shape != (self.C.shape[0], self.Bd.shape[1]):
            raise ParameterError(
                f"inconsistent discrete model shapes Ad{self.Ad.shape} Bd{self.Bd.shape} "
                f"C{self.C.shape} D{self.D.shape}")
        x0 = np.zeros(n) if x0 is None else np.asarray(x0, dtype=float)
        if x0.shape != (n,):
            raise ParameterError(f"initial state has shape {x0.shape}, expected ({n},)")
        if not np.all(np.isfinite(x0)):
            raise ParameterError("initial state holds non-finite values")
        self.n_states, self.n_inputs, self.n_outputs = n, self.Bd.shape[1], self.C.shape[0]
        self.states = bool(states)
        self.rows = self.n_outputs + (n if self.states else 0)
        self.samples = 0
        form = None if method == "dense" or n == 0 else modal_form(self.Ad, self.Bd,
                                                                  self.C, self.D)
        if method == "modal" and form is not None and not form.condition < _COND_FORCED:
            raise ParameterError(
                f"the model has no usable modal form (eigenvector condition "
                f"{form.condition:.3g} >= {_COND_FORCED:g}: defective or unpaired "
                "eigenvalues); use method='dense'")
        use_modal = form is not None and (method == "modal" or form.condition < COND_LIMIT)
        self.method = "modal" if use_modal else "dense"
        self.form = form
        Dx = np.vstack([self.D, np.zeros((n, self.n_inputs))]) if self.states else self.D
        self._d = np.ascontiguousarray(Dx)
        if use_modal:
            self._setup_modal(form, x0)
        else:
            self._x0 = x0.copy()
            self._x = x0.copy()
            self._scratch = np.empty(n)
            self._Cx = np.ascontiguousarray(np.vstack([self.C, np.eye(n)])) if self.states \
                else self.C

    def _setup_modal(self, form: ModalForm, x0: np.ndarray) -> None:
        G = np.vstack([form.G, form.V]) if self.states else form.G
        n_m = form.mu.shape[0]
        g0 = G[0] if G.shape[0] else np.zeros(n_m, complex)
        # scale each mode by its weight in the first output row, whose weights
        # become exactly 1 (a mode that row does not see keeps scale 1)
        c = np.where(g0 != 0, g0, 1.0).astype(complex)
        H = G / c[None, :]
        if G.shape[0]:
            H[0, g0 != 0] = 1.0
        W = c[:, None] * form.W

        from ._jit import LANES
        n_p = -(-n_m // LANES) * LANES  # padding modes: mu = 0, no weights

        def pad(a):  # (..., n_m) complex -> (..., n_g, LANES) real and imaginary
            out = np.zeros(a.shape[:-1] + (n_p,), complex)
            out[..., :n_m] = a
            return _parts(out.reshape(a.shape[:-1] + (n_p // LANES, LANES)))

        self._c = c
        self._mr, self._mi = pad(form.mu)
        Wt = np.zeros((max(4, W.shape[1]), n_m), complex)  # four rows at least
        Wt[:W.shape[1]] = W.T
        self._wr, self._wi = pad(Wt)
        # the loop sums its first output row in the recursion: a model with
        # none gets a row of zeros, written to a scratch row (advance)
        self._hr, self._hi = pad(H if H.shape[0] else np.zeros((1, n_m), complex))
        self._dk = self._d if self._d.shape[0] else np.zeros((1, self.n_inputs))
        self._zr0, self._zi0 = pad(c * (form.Vinv @ x0))
        self._zr, self._zi = self._zr0.copy(), self._zi0.copy()

    def fresh(self) -> "Simulator":
        """A copy that starts again from this simulator's initial state,
        sharing its (read-only) coefficients: many records of one model
        without diagonalising it again."""
        import copy
        new = copy.copy(self)
        new.samples = 0
        if self.method == "modal":
            new._zr, new._zi = self._zr0.copy(), self._zi0.copy()
        else:
            new._x, new._scratch = self._x0.copy(), np.empty(self.n_states)
        return new

    @classmethod
    def from_discrete(cls, dm, **options) -> "Simulator":
        """From a :class:`~piezocantilever.models.statespace.DiscreteModel`."""
        return cls(Ad=dm.Ad, Bd=dm.Bd, C=dm.C, D=dm.D, **options)

    @property
    def groups(self) -> int:
        """Groups of modes the modal loop runs (1 for the dense loop)."""
        return self._mr.shape[0] if self.method == "modal" else 1 + self.n_states ** 2 // 64

    @property
    def state(self) -> np.ndarray:
        """The state x[k] the next chunk starts from, shape (n_states,)."""
        if self.method == "dense":
            return self._x.copy()
        n_m = self._c.shape[0]
        z = (self._zr.ravel()[:n_m] + 1j * self._zi.ravel()[:n_m]) / self._c
        return np.real(self.form.V @ z)

    def run(self, u, *, out=None, work: float | None = None
            ) -> tuple[np.ndarray, np.ndarray | None]:
        """Advance over the inputs ``u``.

        Parameters
        ----------
        u : array_like, shape (n_inputs, n_chunk), or a sequence of n_inputs
            arrays of shape (n_chunk,)
            Separate arrays are read where they are, never stacked.
        out : ndarray, shape (n_outputs [+ n_states], n_chunk), optional
            float64, C-ordered: the outputs (then the states) are written
            there instead of into a new array.
        work : float, optional
            Samples of the whole run when this chunk is one of many (see
            :meth:`advance`).

        Returns
        -------
        y : ndarray, shape (n_outputs, n_chunk)
        x : ndarray, shape (n_states, n_chunk), or None unless ``states``
            x[:, k] is the state at the chunk's sample k (before its input).
        """
        inputs = _as_inputs(u, self.n_inputs)
        m = inputs[0].shape[0] if inputs else 0
        y = self.output_buffer(m, out)
        bad, _ = self.advance(inputs, y, work=None if work is None
                              else work * self.groups)
        if bad >= 0:
            raise ParameterError(f"inputs hold a non-finite value at sample "
                                 f"{self.samples + bad} of the run")
        if self.states:
            return y[: self.n_outputs], y[self.n_outputs:]
        return y, None

    def output_buffer(self, m: int, out=None) -> np.ndarray:
        """``out`` checked (float64, C order, shape (rows, m)), or a new array."""
        if out is None:
            return np.empty((self.rows, m))
        if not isinstance(out, np.ndarray) or out.dtype != np.float64 \
                or not out.flags.c_contiguous or not out.flags.writeable \
                or out.shape != (self.rows, m):
            desc = (f"{out.dtype} array of shape {out.shape}" if isinstance(out, np.ndarray)
                    else type(out).__name__)
            raise ParameterError(f"out is a {desc}, expected a writeable C-ordered float64 "
                                 f"array of shape ({self.rows}, {m})")
        return out

    def advance(self, inputs: tuple, y: np.ndarray, *, t=None, dt: float = 0.0,
                tol: float = 0.0, work: float | None = None) -> tuple[int, int]:
        """The loop itself: advance over ``inputs`` (from :func:`_as_inputs`)
        writing ``y`` (from :meth:`output_buffer`); with ``t`` also check
        that every step of ``t`` is ``dt`` within ``tol``.

        ``work`` is the size of the whole job (samples x :attr:`groups`,
        this chunk's by default): a small job in a process where the loop is
        not compiled yet runs it interpreted (:mod:`piezocantilever.kernels._jit`).

        Returns the first sample with a non-finite input and the first step
        off the grid, each -1 when none; the state is then undefined.
        """
        from . import _jit
        m = y.shape[1]
        if self.method == "modal":
            first = inputs[0] if inputs else np.zeros(m)  # finite: weighted by 0
            slots = (inputs + (first,) * 4)[:4]
            ux = np.ascontiguousarray(np.vstack(inputs[4:])) if len(inputs) > 4 else _EMPTY2
            tt = _EMPTY1 if t is None else t
            yk = y if y.shape[0] else np.empty((1, m))
            bad_u, bad_t = _jit.modal(self._mr, self._mi, self._wr, self._wi, self._hr,
                                      self._hi, self._dk, self._zr, self._zi,
                                      *slots, ux, tt, np.array([dt, tol]), yk, 0,
                                      work=m * self.groups if work is None else work)
        else:
            bad_t = -1 if t is None else _first_nonuniform(t, dt, tol)
            bad_u = _first_nonfinite(inputs)
            if bad_u < 0 and bad_t < 0:
                u = np.vstack(inputs) if inputs else np.zeros((0, m))
                _jit.dense(self.Ad, self.Bd, self._Cx, self._d, self._x, u, y, self._scratch,
                           work=m * self.groups if work is None else work)
        if bad_u < 0 and bad_t < 0:
            self.samples += m
        return int(bad_u), int(bad_t)


_EMPTY1 = np.empty(0)
_EMPTY2 = np.empty((0, 0))
