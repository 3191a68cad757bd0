"""Exact zero-order-hold simulation in modal coordinates, run by the SIMD
lanes (docs/theory.md section 10).

The discrete model x[k+1] = Ad x[k] + Bd u[k], y[k] = C x[k] + D u[k] runs
in the package's one realisation, the real block-diagonal modal form of
:func:`piezocantilever.kernels.filters.modal_realization`, written with one
complex coordinate per block (:func:`complex_notation`, the first output's
weights folded into the coordinates; docs/theory.md section 10.2) for the
lane loop :func:`piezocantilever.kernels.lanes.modal`. Where that form does
not apply (section 10.4) the dense recursion
:func:`piezocantilever.kernels.filters.dense_run` runs instead. Every sum
runs in an order fixed in the loop's source (section 10.5), so a record
split into chunks (:class:`Simulator` carries the state across them) gives
the same bits as one run, whatever the number of threads.
"""

from __future__ import annotations

import copy
from collections import namedtuple
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from .filters import (COND_LIMIT, RealModalForm, balanced_eigenvectors, dense_run,
                      modal_realization)
from .lanes import LANES, modal as lane_modal

__all__ = ["ModalForm", "complex_notation", "modal_form", "Simulator", "COND_LIMIT", "as_inputs",
           "first_nonuniform"]


@dataclass(frozen=True)
class ModalForm:
    """The real modal form (:class:`~piezocantilever.kernels.filters.RealModalForm`)
    in complex notation, one coordinate zeta per block: ``mu`` (n_m,) the
    discrete eigenvalue of each block (a - i b for a 2x2 block), ``W``
    (n_m, n_inputs) the input weights, ``G`` (n_outputs, n_m) the output
    weights (y = D u + Re(G zeta)), ``V`` (n_states, n_m) and ``Vinv``
    (n_m, n_states) with x = Re(V zeta), zeta = Vinv x (all complex); ``D``
    (n_outputs, n_inputs); ``condition`` the 2-norm condition number of the
    balanced eigenvector matrix.
    """

    mu: np.ndarray
    W: np.ndarray
    G: np.ndarray
    V: np.ndarray
    Vinv: np.ndarray
    D: np.ndarray
    condition: float


def complex_notation(real: RealModalForm) -> ModalForm:
    """``real`` with each block as one complex coordinate (module docstring)."""
    r = real.blocks
    pair = real.block_sizes() == 2
    s = np.minimum(r + 1, real.W.shape[0] - 1)  # the second state of a pair
    j = np.where(pair, 1j, 0.0)
    return ModalForm(mu=np.diag(real.W)[r] - j * np.where(pair, real.W[r, s], 0.0),
                     W=real.B[r] + j[:, None] * real.B[s], G=real.C[:, r] - j * real.C[:, s],
                     V=real.T[:, r] - j * real.T[:, s],
                     Vinv=real.Tinv[r] + j[:, None] * real.Tinv[s], D=real.D,
                     condition=real.condition)


def modal_form(Ad, Bd, C, D) -> ModalForm | None:
    """The discrete model in complex modal notation (module docstring), or None
    where the real modal form does not apply (the dense loop runs then)."""
    real = modal_realization(Ad, Bd, C, D)
    return None if real is None else complex_notation(real)


def as_inputs(u, n_inputs: int) -> tuple[np.ndarray, ...]:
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


def _first(n: int, bad_in, chunk: int = 1 << 16) -> int:
    """First k < n with ``bad_in(a, b)[k - a]`` true, or -1: in chunks [a, b),
    so that no temporary is larger than ``chunk`` samples."""
    for a in range(0, n, chunk):
        bad = bad_in(a, min(a + chunk, n))
        if bad.any():
            return a + int(np.argmax(bad))
    return -1


def first_nonuniform(t: np.ndarray, dt: float, tol: float) -> int:
    """First k with |t[k+1] - t[k] - dt| > tol, or -1 (chunked)."""
    return _first(max(len(t) - 1, 0), lambda a, b: ~(np.abs(np.diff(t[a:b + 1]) - dt) <= tol))


def _first_nonfinite(inputs) -> int:
    """First sample at which any input is not finite, or -1 (chunked)."""
    return _first(len(inputs[0]) if inputs else 0,
                  lambda a, b: ~np.logical_and.reduce([np.isfinite(r[a:b]) for r in inputs]))


# the lane arrays of one model (read-only, shared by Simulator.fresh copies),
# real and imaginary parts apart: mu (n_g, LANES), the input weights
# (max(4, n_in), n_g, LANES), the output weights and the feedthrough
# (max(1, n_rows), ...), the complex scale c (n_m,) of each coordinate, and the
# state (zr, zi) at the start
_Lanes = namedtuple("_Lanes", "mr mi wr wi hr hi d c z0")


def _lane_arrays(form: ModalForm, G: np.ndarray, d: np.ndarray, x0: np.ndarray) -> _Lanes:
    """Fold the first output row's weights into the coordinates (zeta_i <-
    g_0i zeta_i, whose weights in that row become exactly 1; a coordinate that
    row does not see keeps scale 1) and lay the modes out in lanes."""
    n_m = form.mu.shape[0]
    g0 = G[0] if G.shape[0] else np.zeros(n_m, complex)
    c = np.where(g0 != 0, g0, 1.0).astype(complex)
    H = G / c[None, :]
    if G.shape[0]:
        H[0, g0 != 0] = 1.0
    W = c[:, None] * form.W
    n_p = -(-n_m // LANES) * LANES  # padding modes: mu = 0, no weights

    def pad(a):  # (..., n_m) complex -> (..., n_g, LANES) real and imaginary
        out = np.zeros(a.shape[:-1] + (n_p,), complex)
        out[..., :n_m] = a
        out = out.reshape(a.shape[:-1] + (n_p // LANES, LANES))
        return np.ascontiguousarray(out.real), np.ascontiguousarray(out.imag)

    Wt = np.zeros((max(4, W.shape[1]), n_m), complex)  # four rows at least
    Wt[:W.shape[1]] = W.T
    # the loop sums its first output row in the recursion: a model with none
    # gets a row of zeros, written to a scratch row (advance)
    H = H if H.shape[0] else np.zeros((1, n_m), complex)
    return _Lanes(*pad(form.mu), *pad(Wt), *pad(H),
                  d=d if d.shape[0] else np.zeros((1, d.shape[1])), c=c,
                  z0=pad(c * (form.Vinv @ x0)))


def _checked(Ad, Bd, C, D) -> tuple:
    """The four matrices as C-ordered float64, their shapes consistent."""
    Ad, Bd, C, D = (np.ascontiguousarray(a, dtype=float) for a in (Ad, Bd, C, D))
    if any(a.ndim != 2 for a in (Ad, Bd, C, D)) or Ad.shape != (Bd.shape[0], C.shape[1]) \
            or Ad.shape[0] != Ad.shape[1] or D.shape != (C.shape[0], Bd.shape[1]):
        raise ParameterError(f"inconsistent discrete model shapes Ad{Ad.shape} Bd{Bd.shape} "
                             f"C{C.shape} D{D.shape}")
    return Ad, Bd, C, D


def _realization(Ad, Bd, C, D, method: str, given) -> RealModalForm | None:
    """The real modal form the simulator runs, or None for the dense loop."""
    if method not in ("auto", "modal", "dense"):
        raise ParameterError(f"method = {method!r} must be 'auto', 'modal' or 'dense'")
    if method == "dense" or Ad.shape[0] == 0:
        return None
    if given is not None:
        if given.C.shape != C.shape or given.B.shape != Bd.shape:
            raise ParameterError(f"the given realization (C{given.C.shape}, "
                                 f"B{given.B.shape}) does not fit the model (C{C.shape}, "
                                 f"Bd{Bd.shape})")
        return given
    real = modal_realization(Ad, Bd, C, D)
    if method == "modal" and real is None:
        cond = balanced_eigenvectors(Ad)[2]
        raise ParameterError(
            f"the model has no usable modal form (eigenvector condition {cond:.3g}, the "
            f"limit {COND_LIMIT:g}, or unpaired eigenvalues); use method='dense'")
    return real


class Simulator:
    """A discrete model run chunk by chunk, its state carried between chunks.

    Outputs of successive :meth:`run` calls, concatenated, equal the outputs
    of one call on the concatenated inputs, bit for bit.

    Parameters
    ----------
    Ad, Bd, C, D : ndarray
        The discrete model, shapes (n, n), (n, n_inputs), (n_outputs, n),
        (n_outputs, n_inputs).
    x0 : array_like, shape (n_states,), optional
        Initial state (zero when omitted).
    states : bool
        Also return the states x[k] from :meth:`run`.
    method : {"auto", "modal", "dense"}
        ``auto`` takes the modal loop where the real modal form applies
        (module docstring); ``modal`` refuses a model where it does not.
    realization : RealModalForm, optional
        The model's real modal form when the caller holds it already
        (:attr:`~piezocantilever.models.statespace.DiscreteModel.realization`),
        so that it is not computed again.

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
                 method: str = "auto", realization: RealModalForm | None = None) -> None:
        self.Ad, self.Bd, self.C, self.D = _checked(Ad, Bd, C, D)
        n = self.Ad.shape[0]
        x0 = np.zeros(n) if x0 is None else np.asarray(x0, dtype=float)
        if x0.shape != (n,):
            raise ParameterError(f"initial state has shape {x0.shape}, expected ({n},)")
        if not np.all(np.isfinite(x0)):
            raise ParameterError("initial state holds non-finite values")
        self.n_states, self.n_inputs, self.n_outputs = n, self.Bd.shape[1], self.C.shape[0]
        self.states = bool(states)
        self.rows = self.n_outputs + (n if self.states else 0)
        real = _realization(self.Ad, self.Bd, self.C, self.D, method, realization)
        self.method = "dense" if real is None else "modal"
        self.form = None if real is None else complex_notation(real)
        d = np.vstack([self.D, np.zeros((n, self.n_inputs))]) if self.states else self.D
        if real is None:
            Cx = np.vstack([self.C, np.eye(n)]) if self.states else self.C
            self._M = np.ascontiguousarray(np.block([[self.Ad, self.Bd], [Cx, d]]))
            self._x0 = x0.copy()
        else:
            G = np.vstack([self.form.G, self.form.V]) if self.states else self.form.G
            self._lanes = _lane_arrays(self.form, G, np.ascontiguousarray(d), x0)
        self._restart()

    def _restart(self) -> None:
        """The state set back to the initial one (new arrays)."""
        self.samples = 0
        if self.method == "modal":
            self._zr, self._zi = (z.copy() for z in self._lanes.z0)
        else:
            self._x, self._scratch = self._x0.copy(), np.empty(self.n_states)

    def fresh(self) -> "Simulator":
        """A copy that starts again from this simulator's initial state,
        sharing its (read-only) coefficients: many records of one model
        without factorising it again."""
        new = copy.copy(self)
        new._restart()
        return new

    @classmethod
    def from_discrete(cls, dm, rows=None, **options) -> "Simulator":
        """From a :class:`~piezocantilever.models.statespace.DiscreteModel`, its
        output rows ``rows`` (all when omitted), with the model's own
        realization."""
        real = dm.realization
        C, D = (dm.C, dm.D) if rows is None else (dm.C[rows], dm.D[rows])
        if real is None:
            options.setdefault("method", "dense")
        elif rows is not None:
            real = real.outputs(rows)
        return cls(Ad=dm.Ad, Bd=dm.Bd, C=C, D=D, realization=real, **options)

    @property
    def state(self) -> np.ndarray:
        """The state x[k] the next chunk starts from, shape (n_states,)."""
        if self.method == "dense":
            return self._x.copy()
        n_m = self._lanes.c.shape[0]
        z = (self._zr.ravel()[:n_m] + 1j * self._zi.ravel()[:n_m]) / self._lanes.c
        return np.real(self.form.V @ z)

    def run(self, u, *, out=None) -> tuple[np.ndarray, np.ndarray | None]:
        """Advance over the inputs ``u``.

        Parameters
        ----------
        u : array_like, shape (n_inputs, n_chunk), or a sequence of n_inputs
            arrays of shape (n_chunk,)
            Separate arrays are read where they are, never stacked.
        out : ndarray, shape (n_outputs [+ n_states], n_chunk), optional
            float64, C-ordered: the outputs (then the states) are written
            there instead of into a new array.

        Returns
        -------
        y : ndarray, shape (n_outputs, n_chunk)
        x : ndarray, shape (n_states, n_chunk), or None unless ``states``
            x[:, k] is the state at the chunk's sample k (before its input).
        """
        inputs = as_inputs(u, self.n_inputs)
        m = inputs[0].shape[0] if inputs else 0
        y = self.output_buffer(m, out)
        bad, _ = self.advance(inputs, y)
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
                tol: float = 0.0) -> tuple[int, int]:
        """The loop itself: advance over ``inputs`` (from :func:`as_inputs`)
        writing ``y`` (from :meth:`output_buffer`); with ``t`` also check
        that every step of ``t`` is ``dt`` within ``tol``.

        Returns the first sample with a non-finite input and the first step
        off the grid, each -1 when none; the state is then undefined.
        """
        m = y.shape[1]
        if self.method == "modal":
            bad_u, bad_t = self._advance_lanes(inputs, y, t, dt, tol)
        else:
            bad_t = -1 if t is None else first_nonuniform(t, dt, tol)
            bad_u = _first_nonfinite(inputs)
            if bad_u < 0 and bad_t < 0:
                u = np.vstack(inputs) if inputs else np.zeros((0, m))
                dense_run(self._M, self._x, u, y, self._scratch)
        if bad_u < 0 and bad_t < 0:
            self.samples += m
        return int(bad_u), int(bad_t)

    def _advance_lanes(self, inputs, y, t, dt, tol):
        m = y.shape[1]
        first = inputs[0] if inputs else np.zeros(m)  # finite: weighted by 0
        ux = np.ascontiguousarray(np.vstack(inputs[4:])) if len(inputs) > 4 else _EMPTY2
        return lane_modal(*self._lanes[:7], self._zr, self._zi, *(inputs + (first,) * 4)[:4],
                          ux, _EMPTY1 if t is None else t, np.array([dt, tol]),
                          y if y.shape[0] else np.empty((1, m)), 0)


_EMPTY1 = np.empty(0)
_EMPTY2 = np.empty((0, 0))
