"""A continuous-time linear state-space model x' = A x + B u, y = C x + D u
with named signals, exports to python-control and scipy, frequency
responses and exact discretisation (docs/theory.md section 10).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import scipy.linalg

from ..errors import ParameterError
from ..validation import choice
from ..kernels.filters import RealModalForm, modal_realization

__all__ = ["LinearModel", "DiscreteModel", "HOLDS", "hold_integrals", "zoh"]


@dataclass(frozen=True)
class DiscreteModel:
    """x[k+1] = Ad x[k] + Bd u[k], y[k] = C x[k] + D u[k] (ZOH of a LinearModel)."""

    Ad: np.ndarray  # (n_states, n_states)
    Bd: np.ndarray  # (n_states, n_inputs)
    C: np.ndarray  # (n_outputs, n_states)
    D: np.ndarray  # (n_outputs, n_inputs)
    dt: float  # sample time [s]

    @cached_property
    def realization(self) -> RealModalForm | None:
        """The real block-diagonal modal form the recursions run
        (:func:`piezocantilever.kernels.filters.modal_realization`), or None
        where the dense form runs; computed once per model."""
        return modal_realization(self.Ad, self.Bd, self.C, self.D)


HOLDS = ("zoh", "triangle")
_KEPT = 8  # derived models a LinearModel keeps (discretize, select)


def _holds(hold, n_inputs: int) -> tuple[str, ...]:
    """One hold name per input from a name or a sequence of names."""
    holds = (hold,) * n_inputs if isinstance(hold, str) else tuple(hold)
    if len(holds) != n_inputs:
        raise ParameterError(f"hold = {hold!r} names {len(holds)} holds for {n_inputs} inputs")
    return tuple(choice(h, HOLDS, where="hold") for h in holds)


def _index(names, name: str, what: str) -> int:
    try:
        return names.index(name)
    except ValueError:
        raise ParameterError(f"unknown {what} {name!r}; {what}s are {list(names)}") from None


def hold_integrals(A: np.ndarray, B: np.ndarray, dt: float):
    """Phi = e^{A dt}, Gamma1 = int_0^dt e^{A s} ds B and
    Gamma2 = (1/dt) int_0^dt e^{A s} (dt - s) ds B, from one matrix exponential
    of [[A dt, B dt, 0], [0, 0, I], [0, 0, 0]] (docs/theory.md section 10)."""
    if not np.isfinite(dt) or dt <= 0:
        raise ParameterError(f"sample time dt = {dt!r} s must be positive and finite")
    n, m = B.shape
    big = np.zeros((n + 2 * m, n + 2 * m))
    big[:n, :n] = A * dt
    big[:n, n:n + m] = B * dt
    big[n:n + m, n + m:] = np.eye(m)
    e = scipy.linalg.expm(big)
    return e[:n, :n], e[:n, n:n + m], e[:n, n + m:]


def zoh(A: np.ndarray, B: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation (Phi, Gamma1)."""
    return hold_integrals(A, B, dt)[:2]


@dataclass(frozen=True)
class LinearModel:
    """A named continuous-time state-space model.

    Shapes: A (n_states, n_states), B (n_states, n_inputs),
    C (n_outputs, n_states), D (n_outputs, n_inputs). Units of each signal are
    SI and given in ``input_units`` / ``output_units``. The matrices are
    read-only copies: a changed model is a new one (``dataclasses.replace``).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    input_names: tuple[str, ...]
    output_names: tuple[str, ...]
    state_names: tuple[str, ...]
    input_units: tuple[str, ...] = field(default=())
    output_units: tuple[str, ...] = field(default=())
    name: str = "model"
    # the derived models made so far (discretize, select), see _keep
    _kept: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        for name in ("A", "B", "C", "D"):  # immutable: its sampled models stay true
            a = np.array(getattr(self, name), dtype=float)
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        n, m, p = self.A.shape[0], self.B.shape[1], self.C.shape[0]
        if (self.A.shape, self.B.shape, self.C.shape, self.D.shape) != ((n, n), (n, m), (p, n),
                                                                        (p, m)):
            raise ParameterError(
                f"inconsistent state-space shapes A{self.A.shape} B{self.B.shape} "
                f"C{self.C.shape} D{self.D.shape}")
        if len(self.input_names) != m or len(self.output_names) != p \
                or len(self.state_names) != n:
            raise ParameterError("signal names do not match the matrix shapes")

    def __repr__(self) -> str:
        """One line: the name, the shapes and the signal names (not the matrices)."""
        return (f"LinearModel({self.name!r}, {self.n_states} states, inputs "
                f"{list(self.input_names)}, outputs {list(self.output_names)})")

    @property
    def n_states(self) -> int:
        return self.A.shape[0]

    @property
    def n_inputs(self) -> int:
        return self.B.shape[1]

    @property
    def n_outputs(self) -> int:
        return self.C.shape[0]

    def input_index(self, name: str) -> int:
        """Position of the input called ``name``."""
        return _index(self.input_names, name, "input")

    def output_index(self, name: str) -> int:
        """Position of the output called ``name``."""
        return _index(self.output_names, name, "output")

    def poles(self) -> np.ndarray:
        """Eigenvalues of A [rad/s], shape (n_states,)."""
        return np.linalg.eigvals(self.A)

    def frequency_response(self, freq_hz) -> np.ndarray:
        """G(i 2 pi f) = C (sI - A)^{-1} B + D, shape (n_outputs, n_inputs, n_freq).

        Frequencies must be > 0 [Hz] unless A is invertible.
        """
        f = np.atleast_1d(np.asarray(freq_hz, dtype=float))
        if np.any(~np.isfinite(f)) or np.any(f < 0):
            raise ParameterError(f"frequencies must be finite and >= 0 Hz, got {f!r}")
        eye = np.eye(self.n_states)
        out = np.empty((self.n_outputs, self.n_inputs, len(f)), complex)
        for k, sk in enumerate(2j * np.pi * f):
            out[:, :, k] = self.C @ np.linalg.solve(sk * eye - self.A, self.B) + self.D
        return out

    def dc_gain(self) -> np.ndarray:
        """Static gain D - C A^{-1} B, shape (n_outputs, n_inputs)."""
        return self.D - self.C @ np.linalg.solve(self.A, self.B)

    def discretize(self, dt: float, hold="zoh") -> DiscreteModel:
        """Exact discretisation with sample time ``dt`` [s] (docs/theory.md
        section 10.1): ``hold`` per input (one name for all, or one each),
        ``"zoh"`` held over the interval or ``"triangle"`` linear between
        samples (the first-order hold, returned in the causal state
        xi = x - Gamma2 u with the same outputs). The model keeps the last few
        sampled models it made (read-only), so the same dt factorises nothing again.
        """
        holds = _holds(hold, self.n_inputs)
        key = ("discretize", float(dt), holds)
        dm = self._kept.get(key)
        if dm is None:
            Phi, G1, G2 = hold_integrals(self.A, self.B, dt)
            tri = np.array([h == "triangle" for h in holds])
            Bd, D = G1.copy(), self.D.copy()
            if tri.any():
                Bd[:, tri] += (Phi - np.eye(self.n_states)) @ G2[:, tri]
                D[:, tri] += self.C @ G2[:, tri]
            dm = DiscreteModel(Ad=Phi, Bd=Bd, C=self.C.copy(), D=D, dt=float(dt))
            for a in (dm.Ad, dm.Bd, dm.C, dm.D):  # shared by every caller from now on
                a.setflags(write=False)
            self._keep(key, dm)
        return dm

    def _keep(self, key: tuple, derived) -> None:
        """Keep a model derived from this one (the model is immutable, so it
        stays true), the oldest of :data:`_KEPT` making room."""
        if len(self._kept) >= _KEPT:
            self._kept.pop(next(iter(self._kept)))
        self._kept[key] = derived

    def to_control(self):
        """The model as a ``control.StateSpace`` with named signals.

        python-control reserves ``.`` in signal names for subsystems, so a
        decimal point in a name is written ``p`` there: the field output
        ``"w@0.0002"`` is the signal ``"w@0p0002"``.
        """
        import control
        names = {k: [n.replace(".", "p") for n in getattr(self, f"{k[:-1]}_names")]
                 for k in ("inputs", "outputs", "states")}
        return control.ss(self.A, self.B, self.C, self.D, name=self.name.replace(".", "p"),
                          **names)

    def to_scipy(self):
        """The model as a ``scipy.signal.StateSpace``."""
        import scipy.signal
        return scipy.signal.StateSpace(self.A, self.B, self.C, self.D)

    def select(self, *, inputs=None, outputs=None) -> "LinearModel":
        """A copy keeping only the named inputs and outputs (same states); the
        model keeps it, with the sampled models it makes in turn."""
        ii = [self.input_index(n) for n in (inputs or self.input_names)]
        oo = [self.output_index(n) for n in (outputs or self.output_names)]
        key = ("select", tuple(ii), tuple(oo))
        if key not in self._kept:
            iu = self.input_units or ("",) * self.n_inputs
            ou = self.output_units or ("",) * self.n_outputs
            self._keep(key, LinearModel(
                A=self.A, B=self.B[:, ii], C=self.C[oo], D=self.D[np.ix_(oo, ii)],
                input_names=tuple(self.input_names[i] for i in ii),
                output_names=tuple(self.output_names[o] for o in oo),
                state_names=self.state_names, input_units=tuple(iu[i] for i in ii),
                output_units=tuple(ou[o] for o in oo), name=self.name))
        return self._kept[key]
