"""The common interface of the force estimators, the factory that builds them
by name, and the batch call.

Every estimator is a streaming object: it holds its state between calls and
takes one sample (``update``) or a chunk (``update_many``) of the measured
bridge voltage V_o [V] and base signal, returning the tip force [N] along +w
(docs/theory.md sections 1-2). The base signal is the base displacement S [m] of
docs/theory.md section 2 (``base_input="position"``) or its acceleration S''
[m/s^2] (``base_input="acceleration"``), positive along +w.

The linear estimators (``inverse``, ``kalman`` at steady state, ``lpm``)
are one discrete LTI filter with inputs [voltage, base] and outputs
[force, ...], returned by :meth:`ForceEstimator.discrete_filter` so that a
closed loop can compile it into its own kernel.
"""

from __future__ import annotations

import abc
import importlib
import math
import warnings
from dataclasses import dataclass, field

import numpy as np

from ..models.statespace import DiscreteModel
from ..errors import EstimationError
from ..parameters import Sensor
from ..kernels import filters

__all__ = ["ForceEstimator", "LinearFilterEstimator", "EstimationResult", "EstimationError",
           "NyquistWarning", "METHODS", "BASE_INPUTS", "make_estimator", "estimate_force",
           "nyquist_warning"]

# name -> module holding a ``build(sensor, *, dt, n_modes, base_input, **options)``
METHODS = {
    "paper": "piezocantilever.estimation.paper",
    "inverse": "piezocantilever.estimation.inverse",
    "kalman": "piezocantilever.estimation.kalman",
    "lpm": "piezocantilever.estimation.lpm",
    "offline": "piezocantilever.estimation.offline",
}
BASE_INPUTS = ("position", "acceleration")


class NyquistWarning(UserWarning):
    """The sampling rate is too low for some modes of the model."""


def nyquist_warning(omega: np.ndarray, dt: float, *, model: str) -> list[int]:
    """Warn (:class:`NyquistWarning`) when model modes lie above the Nyquist frequency.

    The sampled model stays exact at the sample instants (ZOH), but a mode
    above fs/2 is aliased in the measured V_o: its motion cannot be told apart
    from a slower one, and the estimate is only as good as the model there.
    ``model`` names the model in the message (e.g. ``"DPM-4"``). Returns the
    1-based numbers of the modes above Nyquist.
    """
    fn = 0.5 / dt
    f = np.asarray(omega, dtype=float) / (2 * math.pi)
    above = [i + 1 for i, fi in enumerate(f) if fi >= fn]
    if above:
        lst = ", ".join(f"mode {i} at {f[i - 1] / 1e3:.4g} kHz" for i in above)
        if above[0] == 1:
            advice = ", including the first mode: the record cannot resolve the sensor's " \
                "dynamics; sample faster than " f"{2 * f[0] / 1e3:.4g} kHz"
        else:
            advice = f"; the estimate relies on the model for those modes (sample faster " \
                f"than {2 * f[above[0] - 1] / 1e3:.4g} kHz, or use n_modes = {above[0] - 1})"
        warnings.warn(f"sample rate {1 / dt / 1e3:.4g} kHz: Nyquist frequency {fn / 1e3:.4g} "
                      f"kHz is below {lst} of the {model} model{advice}", NyquistWarning,
                      stacklevel=3)
    return above


def default_band(value, preferred: float, dt: float, fraction: float = 0.2):
    """``value``, or when None the ``preferred`` band [Hz] capped at ``fraction`` x fs."""
    return min(preferred, fraction / dt) if value is None else value


def check_dt(dt) -> float:
    """A positive finite sample time [s]."""
    if isinstance(dt, bool) or not isinstance(dt, (int, float, np.floating, np.integer)) \
            or not math.isfinite(dt) or dt <= 0:
        raise EstimationError(f"sample time dt = {dt!r} s must be a positive finite number")
    return float(dt)


def check_base_input(base_input: str) -> str:
    if base_input not in BASE_INPUTS:
        raise EstimationError(f"base_input = {base_input!r} must be one of {list(BASE_INPUTS)}")
    return base_input


class ForceEstimator(abc.ABC):
    """A streaming tip-force estimator.

    Attributes
    ----------
    name : str
        ``"paper"``, ``"inverse"``, ``"kalman"``, ``"lpm"`` (or ``"offline"``,
        which has no streaming form and raises on ``update``).
    dt : float
        Sample time [s].
    base_input : str
        ``"position"`` (S [m]) or ``"acceleration"`` (S'' [m/s^2]).
    notes : tuple of str
        How the estimator was made stable, its band limit, its model: what a
        user must know to trust the number.
    held : bool
        True when the last output was held (a NaN input) instead of computed.
    """

    name: str = ""
    dt: float = 0.0
    base_input: str = "position"
    notes: tuple[str, ...] = ()
    held: bool = False

    @abc.abstractmethod
    def reset(self) -> None:
        """Return to the initial (zero) state."""

    @abc.abstractmethod
    def update(self, voltage: float, base: float) -> float:
        """One sample: voltage [V] and base signal -> force estimate [N]."""

    @abc.abstractmethod
    def update_many(self, voltage: np.ndarray, base: np.ndarray) -> np.ndarray:
        """A chunk: voltage, base of shape (n_time,) -> force of shape (n_time,) [N]."""

    def discrete_filter(self) -> DiscreteModel | None:
        """The estimator as one discrete LTI filter, or None if it is nonlinear.

        Inputs [voltage, base], outputs [force, ...]; sample time :attr:`dt`.
        """
        return None

    def discrete_predictor(self) -> DiscreteModel | None:
        """What the filter does when the voltage sample is missing, or None.

        Same state space, inputs and outputs as :meth:`discrete_filter`; the
        voltage input is unused (a Kalman filter's prediction step, without a
        measurement update). None for estimators that simply hold.
        """
        return None

    def force_std(self) -> float | None:
        """Standard deviation of the force estimate [N], when the method has one."""
        return None

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.name!r} dt={self.dt!r} s>"


def _chunk(voltage, base) -> tuple[np.ndarray, np.ndarray]:
    v = np.ascontiguousarray(np.asarray(voltage, dtype=float).reshape(-1))
    b = np.ascontiguousarray(np.asarray(base, dtype=float).reshape(-1))
    if b.shape != v.shape:
        raise EstimationError(f"voltage has {v.shape[0]} samples but base has {b.shape[0]}")
    return v, b


class LinearFilterEstimator(ForceEstimator):
    """An estimator that is one discrete LTI filter (inputs [voltage, base]).

    Streaming, batch and the closed loop step the same compiled recursion
    (:attr:`recursion`, :mod:`piezocantilever.kernels.filters`), in the
    filter's real modal coordinates (tridiagonal: 2x2 rotation blocks) when
    they are well-conditioned, else the dense form. A NaN base holds the last
    output (:attr:`held`) and leaves the state untouched; so does a NaN
    voltage, unless the estimator has a prediction step (``predictor``, the
    Kalman filter), which then runs.
    """

    def __init__(self, *, name: str, filt: DiscreteModel, base_input: str,
                 output_names: tuple[str, ...], notes=(), info=None,
                 predictor: DiscreteModel | None = None) -> None:
        self.name = name
        self.dt = float(filt.dt)
        self.base_input = base_input
        self._f = DiscreteModel(Ad=np.ascontiguousarray(filt.Ad, dtype=float),
                                Bd=np.ascontiguousarray(filt.Bd, dtype=float),
                                C=np.ascontiguousarray(filt.C, dtype=float),
                                D=np.ascontiguousarray(filt.D, dtype=float), dt=self.dt)
        if not np.all(np.abs(np.linalg.eigvals(self._f.Ad)) < 1.0):
            rho = float(np.max(np.abs(np.linalg.eigvals(self._f.Ad))))
            raise EstimationError(f"{name}: the estimator filter is not stable (spectral "
                                  f"radius {rho!r} >= 1)")
        self.output_names = tuple(output_names)
        self.notes = tuple(notes)
        self.info = dict(info or {})
        f = self._f
        pred = None if predictor is None else (predictor.Ad, predictor.Bd, predictor.C,
                                               predictor.D)
        self._rec, self._T = filters.build(f.Ad, f.Bd, f.C, f.D, predictor=pred)
        self._last = 0.0
        self.held = False
        self.predicted = False

    @property
    def recursion(self) -> filters.Recursion:
        """The compiled recursion this estimator steps (its packed matrices
        and its state), :class:`piezocantilever.kernels.filters.Recursion`."""
        return self._rec

    @property
    def state_transform(self) -> np.ndarray | None:
        """T (n, n) with filter state = T @ recursion state (modal form), or None."""
        return self._T

    def in_state_coordinates(self, dm: DiscreteModel) -> DiscreteModel:
        """``dm`` (same state space as the filter) in the coordinates the state is held in."""
        if self._T is None:
            return dm
        T = self._T
        Ti = np.linalg.inv(T)
        return DiscreteModel(Ad=np.ascontiguousarray(Ti @ dm.Ad @ T),
                             Bd=np.ascontiguousarray(Ti @ dm.Bd),
                             C=np.ascontiguousarray(dm.C @ T), D=np.ascontiguousarray(dm.D),
                             dt=dm.dt)

    def reset(self) -> None:
        self._rec.x[:] = 0.0
        self._rec.y[:] = 0.0
        self._last = 0.0
        self.held = False
        self.predicted = False

    def _status(self, status: int) -> None:
        self.held = status == filters.HELD
        self.predicted = status == filters.PREDICTED
        self._last = float(self._rec.y[0])

    def update(self, voltage: float, base: float) -> float:
        self._status(filters.step_parts(*self._rec, float(voltage), float(base)))
        return self._last

    def update_many(self, voltage, base) -> np.ndarray:
        return self.update_many_all(voltage, base)[:, 0]

    def update_many_all(self, voltage, base) -> np.ndarray:
        """All outputs for a chunk, shape (n_time, n_outputs) (names in ``output_names``)."""
        v, b = _chunk(voltage, base)
        y = np.empty((v.shape[0], self._f.C.shape[0]))
        status = filters.run(*self._rec, v, b, y)
        if v.shape[0]:
            self._status(status)
        return y

    def discrete_filter(self) -> DiscreteModel:
        return self._f


@dataclass(frozen=True)
class EstimationResult:
    """A force estimate over a whole record.

    Attributes
    ----------
    t : ndarray, shape (n_time,)
        Sample instants [s].
    force : ndarray, shape (n_time,)
        Estimated tip force [N] along +w.
    force_std : ndarray, shape (n_time,), or None
        Standard deviation of the estimate [N] (``kalman`` only).
    method : str
    notes : tuple of str
        The estimator's notes (stabilisation, band limit, model).
    metadata : dict
        JSON-ready facts: model, modes, sample time, base input, poles, ...
    """

    t: np.ndarray
    force: np.ndarray
    force_std: np.ndarray | None
    method: str
    notes: tuple[str, ...] = ()
    metadata: dict = field(default_factory=dict)

    def columns(self) -> dict[str, np.ndarray]:
        """``time``, ``force`` and (when present) ``force_std`` columns."""
        cols = {"time": self.t, "force": self.force}
        if self.force_std is not None:
            cols["force_std"] = self.force_std
        return cols


def make_estimator(name: str, sensor: Sensor, *, dt: float, n_modes: int = 4,
                   base_input: str = "position", **options) -> ForceEstimator:
    """Build a streaming force estimator by name.

    Parameters
    ----------
    name : {"paper", "inverse", "kalman", "lpm", "offline"}
    sensor : Sensor
    dt : float
        Sample time [s].
    n_modes : int
        Modes of the DPM the estimator inverts (ignored by ``lpm``).
    base_input : {"position", "acceleration"}
        What the ``base`` signal is: S [m] or S'' [m/s^2].
    **options
        Method options (see each method's ``build``); an unknown option is an
        error.

    Examples
    --------
    >>> from piezocantilever import presets
    >>> est = make_estimator("kalman", presets.prc400(), dt=1e-6, warn_nyquist=False)
    >>> est.name
    'kalman'
    """
    if name not in METHODS:
        raise EstimationError(f"estimator {name!r} is unknown; choose one of {list(METHODS)}")
    if not isinstance(sensor, Sensor):
        raise EstimationError(f"sensor must be a Sensor, got {type(sensor).__name__}")
    dt = check_dt(dt)
    check_base_input(base_input)
    if isinstance(n_modes, bool) or not isinstance(n_modes, (int, np.integer)) or n_modes < 1:
        raise EstimationError(f"n_modes = {n_modes!r} must be an integer >= 1")
    module = importlib.import_module(METHODS[name])
    return module.build(sensor, dt=dt, n_modes=int(n_modes), base_input=base_input, **options)


def uniform_time(t) -> tuple[np.ndarray, float]:
    """Check ``t`` (n_time,) is finite, increasing and uniform; return it and dt [s]."""
    t = np.asarray(t, dtype=float).reshape(-1)
    if t.shape[0] < 2:
        raise EstimationError(f"need at least 2 samples, got {t.shape[0]}")
    if not np.all(np.isfinite(t)):
        k = int(np.argmax(~np.isfinite(t)))
        raise EstimationError(f"time holds a non-finite value at row {k}")
    d = np.diff(t)
    if np.any(d <= 0):
        k = int(np.argmax(d <= 0))
        raise EstimationError(f"time must increase: t[{k + 1}] = {t[k + 1]!r} s follows "
                              f"t[{k}] = {t[k]!r} s")
    dt = (t[-1] - t[0]) / (t.shape[0] - 1)
    k = int(np.argmax(np.abs(d - dt)))
    if abs(d[k] - dt) > 1e-3 * dt:
        raise EstimationError(f"time is not uniformly sampled: step {k} (t[{k}] -> t[{k + 1}]) "
                              f"is {d[k]!r} s, the mean step is {dt!r} s (tolerance 0.1 %)")
    return t, float(dt)


def estimate_force(name: str, sensor: Sensor, *, t, voltage, base=None,
                   base_input: str = "position", n_modes: int = 4,
                   **options) -> EstimationResult:
    """Estimate the tip force over a whole record (batch call).

    Parameters
    ----------
    name : str
        Estimator name, as for :func:`make_estimator`.
    sensor : Sensor
    t : array_like, shape (n_time,)
        Uniform sample instants [s].
    voltage : array_like, shape (n_time,)
        Bridge output V_o [V].
    base : array_like, shape (n_time,), optional
        Base position S [m] or acceleration S'' [m/s^2]; a fixed base if omitted.
    base_input : {"position", "acceleration"}

    Returns
    -------
    EstimationResult

    Examples
    --------
    A constant 100 nN read back from the static voltage it produces:

    >>> import numpy as np
    >>> from piezocantilever import presets
    >>> from piezocantilever.models import dpm
    >>> sensor = presets.prc400()
    >>> v = dpm(sensor, 2, form="static-correction").sensitivity() * 100e-9
    >>> res = estimate_force("kalman", sensor, t=np.arange(3000) * 1e-6,
    ...                      voltage=np.full(3000, v), warn_nyquist=False)
    >>> round(float(res.force[-1]) * 1e9, 3)
    100.0
    """
    t, dt = uniform_time(t)
    v = np.asarray(voltage, dtype=float).reshape(-1)
    b = np.zeros_like(v) if base is None else np.asarray(base, dtype=float).reshape(-1)
    if v.shape != t.shape or b.shape != t.shape:
        raise EstimationError(f"t, voltage and base must have the same length; got "
                              f"{t.shape[0]}, {v.shape[0]}, {b.shape[0]}")
    est = make_estimator(name, sensor, dt=dt, n_modes=n_modes, base_input=base_input, **options)
    if name == "offline":
        return est.estimate(t, v, b)
    if name != "kalman":
        bad = np.flatnonzero(~(np.isfinite(v) & np.isfinite(b)))
        if bad.size:
            raise EstimationError(
                f"method {name!r} cannot use non-finite samples; rows {_rows(bad)} hold NaN "
                f"(the kalman method skips them)")
    std = None
    if hasattr(est, "run_with_std"):
        force, std = est.run_with_std(v, b)
    else:
        force = est.update_many(v, b)
    meta = {"method": name, "dt": dt, "n_modes": n_modes, "base_input": base_input}
    meta.update(getattr(est, "info", {}))
    return EstimationResult(t=t, force=force, force_std=std, method=name, notes=est.notes,
                            metadata=meta)


def _rows(idx: np.ndarray, limit: int = 10) -> str:
    s = ", ".join(str(int(i)) for i in idx[:limit])
    return s + (f" ... ({idx.size} in all)" if idx.size > limit else "")
