"""Derivative observers as reusable blocks: the paper's variable-structure
observer (eqs. 21-25) and Levant's robust exact differentiator (docs/theory.md
section 7). Both have a streaming ``update(q)`` and a chunk ``update_many(q)``
and run in compiled loops (:mod:`piezocantilever.kernels.observers`).

Variable-structure observer (VSO), for a measured q(t), q~ = q - q^::

    q^' = p + k0 q~,     p' = k1 sgn(q~) + k2 q~,     estimate of q' = p + k0 q~

The error dynamics are q~'' + k0 q~' + k2 q~ + k1 sgn(q~) = q''; k0, k2 > 0
make the linear part Hurwitz. The gain condition checked here, k1 >
sup |q''| (the paper's), is necessary and not sufficient (docs/theory.md
section 7.2, and section 15, item 11): it makes the zero error an
equilibrium for every admissible signal (Filippov: the switching term can
balance any q'' in [-k1, k1] there), where the derivative estimate is exact.
It does not give finite-time sliding: the switching acts on q~, whose
derivative is continuous, so the error crosses q~ = 0 wherever q~' != 0 and
no sliding motion exists on that line. For a constant q'' the error decays
to zero asymptotically; for a time-varying q'' it is bounded like the linear
observer's, whose derivative error follows q'' through s / (s^2 + k0 s + k2)
(peak gain 1 / k0). Finite-time exactness needs switching on a
relative-degree-one variable, as in Levant's differentiator below.
Discrete implementation: explicit Euler at the
sample time dt. Trade-off: the switching term makes p jump by k1 dt every
sample (chattering of the derivative estimate of that size, at up to half
the sample rate), and the linear gains pass measurement noise of rms sigma
into the derivative roughly as sigma k0; a larger k1 converges for faster
signals but chatters more. The Euler step is stable only when the
linear error matrix [[1 - k0 dt, dt], [-k2 dt, 1]] has spectral radius < 1
(checked).

Levant's differentiator (Levant, Automatica 34, 379-384, 1998), with
Lipschitz constant Lq of q' (Lq > sup |q''|)::

    z0' = -1.5 sqrt(Lq) |z0 - q|^(1/2) sgn(z0 - q) + z1,  z1' = -1.1 Lq sgn(z0 - q)

estimate of q' = z1. Sampled with step dt its derivative error is of order
Lq dt without noise and sqrt(Lq eps) with noise of magnitude eps
(Levant 1998, theorem 2), which is its chattering/noise trade-off.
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


class _Differentiator:
    """Streaming plumbing shared by the two observers: a two-element state
    [estimate of q, estimate of q'], one sample or a chunk per call, run by
    the subclass's compiled ``_run(q, state, out)``."""

    def _init_state(self) -> None:
        self._state = np.zeros(2)
        self._out = np.empty((1, 2))
        self._q1 = np.empty(1)

    def _run(self, q: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover
        raise NotImplementedError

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
    """The paper's variable-structure observer of one signal (module docstring).

    ``dt`` is the sample time [s]; the gains are k0 [1/s] (output injection),
    k1 [units of q / s^2] (switching: must exceed ``bound``, a bound on |q''|,
    when given; necessary, not sufficient, for an exact derivative) and k2
    [1/s^2] (linear integral).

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
        self.dt = check_dt(dt)
        self.k0 = positive(k0, where="k0", error=EstimationError)
        self.k1 = nonnegative(k1, where="k1", error=EstimationError)
        self.k2 = positive(k2, where="k2", error=EstimationError)
        if bound is not None:
            b = nonnegative(bound, where="bound", error=EstimationError)
            if not self.k1 > b:
                raise EstimationError(
                    f"observer gain k1 = {self.k1!r} does not exceed the bound on |q''| = {b!r}:"
                    f" the zero error is then not an equilibrium (k1 > sup |q''| is necessary, "
                    "docs/theory.md section 7.2)")
        E = np.array([[1 - self.k0 * self.dt, self.dt], [-self.k2 * self.dt, 1.0]])
        rho = float(np.max(np.abs(np.linalg.eigvals(E))))
        if rho >= 1.0:
            raise EstimationError(
                f"observer gains k0 = {self.k0!r}, k2 = {self.k2!r} are too large for the "
                f"sample time dt = {self.dt!r} s: the Euler step diverges (spectral radius "
                f"{rho:.4g} >= 1); lower them below about 1/dt")
        self._init_state()

    def _run(self, q: np.ndarray, out: np.ndarray) -> None:
        observers.vso_run(q, self._state, self.dt, self.k0, self.k1, self.k2, out)


class LevantDifferentiator(_Differentiator):
    """Levant's first-order robust exact differentiator (module docstring).

    ``dt`` is the sample time [s], ``lipschitz`` Lq, a bound on |q''| with
    margin [units of q / s^2], which must exceed ``bound`` when given.
    """

    def __init__(self, *, dt: float, lipschitz: float, bound: float | None = None) -> None:
        self.dt = check_dt(dt)
        self.lipschitz = positive(lipschitz, where="lipschitz", error=EstimationError)
        if bound is not None:
            b = nonnegative(bound, where="bound", error=EstimationError)
            if not self.lipschitz > b:
                raise EstimationError(f"Levant gain Lq = {self.lipschitz!r} does not exceed the "
                                      f"bound on |q''| = {b!r}: the differentiator cannot "
                                      f"converge")
        self._init_state()

    def _run(self, q: np.ndarray, out: np.ndarray) -> None:
        observers.levant_run(q, self._state, self.dt, self.lipschitz, out)
