"""Derivative observers as reusable blocks: the paper's variable-structure
observer (VSO, eqs. 21-25; docs/theory.md sections 7.1-7.3: its error dynamics,
why the gain condition k1 > sup |q''| is necessary and not sufficient, the
explicit Euler step and its chattering) and Levant's robust exact
differentiator (Levant, Automatica 34, 379-384, 1998; section 7.4). Both have
a streaming ``update(q)`` and a chunk ``update_many(q)`` and run in compiled
loops (:mod:`piezocantilever.kernels.observers`).
"""

from __future__ import annotations

import math

import numpy as np

from ..kernels import observers
from ..validation import nonnegative, positive
from ..errors import EstimationError
from .checks import check_dt

__all__ = ["VariableStructureObserver", "LevantDifferentiator", "vso_gains"]


def vso_gains(*, bandwidth_hz: float, bound: float, margin: float = 1.5) -> dict:
    """Gains for a VSO: a critically damped linear part at ``bandwidth_hz``
    (k0 = 2 w, k2 = w^2) and k1 = margin x bound [units of q/s^2]."""
    w = 2 * math.pi * positive(bandwidth_hz, where="bandwidth_hz", error=EstimationError)
    k1 = margin * nonnegative(bound, where="bound", error=EstimationError)
    return {"k0": 2 * w, "k1": k1, "k2": w ** 2}


def _check_bound(gain: float, bound, message: str) -> None:
    """Refuse ``gain`` <= ``bound`` (when a bound is given) with ``message``,
    formatted with both."""
    if bound is not None:
        b = nonnegative(bound, where="bound", error=EstimationError)
        if not gain > b:
            raise EstimationError(message.format(gain=gain, bound=b))


class _Differentiator:
    """Streaming plumbing shared by the two observers: a two-element state
    [estimate of q, estimate of q'], one sample or a chunk per call, run by
    the subclass's compiled ``_run(q, out)``."""

    def __init__(self, dt) -> None:
        self.dt = check_dt(dt)
        self._state = np.zeros(2)
        self._out = np.empty((1, 2))
        self._q1 = np.empty(1)

    def reset(self, value: float = 0.0) -> None:
        """Restart with q^ = ``value`` and zero derivative."""
        self._state[:] = (float(value), 0.0)

    @property
    def value(self) -> float:
        """The current estimate q^ (after the last update)."""
        return float(self._state[0])

    def update(self, q: float) -> float:
        """One sample of q -> estimate of q' at that sample."""
        self._q1[0] = q
        self._run(self._q1, self._out)
        return float(self._out[0, 1])

    def update_many(self, q) -> np.ndarray:
        """A chunk q (n_time,) -> [q^, estimate of q'] of shape (n_time, 2)."""
        q = np.ascontiguousarray(np.asarray(q, dtype=float).reshape(-1))
        out = np.empty((q.shape[0], 2))
        self._run(q, out)
        return out


class VariableStructureObserver(_Differentiator):
    """The paper's variable-structure observer of one signal (docs/theory.md
    section 7.1): q^' = p + k0 q~, p' = k1 sgn(q~) + k2 q~, q' estimated as
    p + k0 q~ (q~ = q - q^).

    ``dt`` is the sample time [s]; the gains are k0 [1/s] (output injection),
    k1 [units of q / s^2] (switching: must exceed ``bound``, a bound on |q''|,
    when given; necessary, not sufficient, for an exact derivative) and k2
    [1/s^2] (linear integral). The explicit Euler step must be stable: the
    linear error matrix [[1 - k0 dt, dt], [-k2 dt, 1]] has spectral radius < 1.

    Examples
    --------
    >>> import numpy as np
    >>> obs = VariableStructureObserver(dt=1e-6, k0=2e5, k1=2e6, k2=1e10, bound=1e6)
    >>> t = np.arange(20000) * 1e-6
    >>> out = obs.update_many(np.sin(1e3 * t))
    >>> bool(abs(out[-1, 1] - 1e3 * np.cos(1e3 * t[-1])) < 10.0)  # of 1e3: chattering k1 dt = 2
    True
    """

    def __init__(self, *, dt: float, k0: float, k1: float, k2: float,
                 bound: float | None = None) -> None:
        super().__init__(dt)
        self.k0 = positive(k0, where="k0", error=EstimationError)
        self.k1 = nonnegative(k1, where="k1", error=EstimationError)
        self.k2 = positive(k2, where="k2", error=EstimationError)
        _check_bound(self.k1, bound, "observer gain k1 = {gain!r} does not exceed the bound on "
                     "|q''| = {bound!r}: the zero error is then not an equilibrium (k1 > sup "
                     "|q''| is necessary, docs/theory.md section 7.2)")
        E = np.array([[1 - self.k0 * self.dt, self.dt], [-self.k2 * self.dt, 1.0]])
        rho = float(np.max(np.abs(np.linalg.eigvals(E))))
        if rho >= 1.0:
            raise EstimationError(
                f"observer gains k0 = {self.k0!r}, k2 = {self.k2!r} are too large for the "
                f"sample time dt = {self.dt!r} s: the Euler step diverges (spectral radius "
                f"{rho:.4g} >= 1); lower them below about 1/dt")

    def _run(self, q: np.ndarray, out: np.ndarray) -> None:
        observers.vso_run(q, self._state, self.dt, self.k0, self.k1, self.k2, out)


class LevantDifferentiator(_Differentiator):
    """Levant's first-order robust exact differentiator (docs/theory.md section 7.4).

    ``dt`` is the sample time [s], ``lipschitz`` Lq, a bound on |q''| with
    margin [units of q / s^2], which must exceed ``bound`` when given.
    """

    def __init__(self, *, dt: float, lipschitz: float, bound: float | None = None) -> None:
        super().__init__(dt)
        self.lipschitz = positive(lipschitz, where="lipschitz", error=EstimationError)
        _check_bound(self.lipschitz, bound, "Levant gain Lq = {gain!r} does not exceed the "
                     "bound on |q''| = {bound!r}: the differentiator cannot converge")

    def _run(self, q: np.ndarray, out: np.ndarray) -> None:
        observers.levant_run(q, self._state, self.dt, self.lipschitz, out)
