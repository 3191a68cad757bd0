"""The common interface of the force estimators (listed in
:mod:`piezocantilever.estimation`), the factory that builds them by name, and
the batch call.

Each returns the tip force [N] along +w from the bridge voltage V_o [V] and the
base displacement S [m] (``base_input="position"``) or acceleration S'' [m/s^2]
(``"acceleration"``), positive along +w (docs/theory.md sections 1-2). A
:class:`ForceEstimator` is causal and streaming; the offline inverter is not;
both give an :class:`EstimationResult` through :meth:`Estimator.estimate`. The
shared checks are in :mod:`piezocantilever.estimation.checks`.
"""

from __future__ import annotations

import abc
import importlib
import inspect

import numpy as np

from ..errors import EstimationError
from ..kernels import filters
from ..models.statespace import DiscreteModel
from ..parameters import Sensor
from .checks import (BASE_INPUTS, NyquistWarning, check_base_input, listed_rows,  # noqa: F401
                     output_buffer, paired_samples, uniform_time)
from .edges import Edges, decay_samples, radius
from .result import EstimationResult

__all__ = ["Estimator", "ForceEstimator", "LinearFilterEstimator", "EstimationResult",
           "EstimationError", "NyquistWarning", "METHODS", "BASE_INPUTS", "make_estimator",
           "estimator_class", "estimate_force", "paired_samples", "uniform_time"]

# name -> "module:class" (imported on first use: the classes import this module)
METHODS = {
    "observer": "piezocantilever.estimation.observer_inverse:ObserverEstimator",
    "inverse": "piezocantilever.estimation.inverse:InverseEstimator",
    "kalman": "piezocantilever.estimation.kalman:KalmanEstimator",
    "lpm": "piezocantilever.estimation.lpm:LPMEstimator",
    "offline": "piezocantilever.estimation.offline:OfflineInverter",
}


class Estimator(abc.ABC):
    """A tip-force estimator, designed for one sensor and sample time."""

    name: str = ""  # the name make_estimator knows it by
    dt: float = 0.0  # sample time [s]
    base_input: str = "position"  # "position" (S [m]) or "acceleration" (S'' [m/s^2])
    # how it was made stable, its band limit, its model: what a user must know to trust it
    notes: tuple[str, ...] = ()
    info: dict = {}  # JSON-ready facts of the design (model, poles, bandwidths, ...)
    #: whether :meth:`estimate` accepts NaN voltages (it skips their update)
    skips_missing_voltage: bool = False

    @abc.abstractmethod
    def edges(self) -> Edges:
        """The samples at each end of an estimate over a record that a transient
        from an unknown state still marks, and the estimate's delay
        (:mod:`piezocantilever.estimation.edges`, docs/theory.md section 21.3)."""

    @abc.abstractmethod
    def _whole_record(self, voltage: np.ndarray, base: np.ndarray):
        """(force, force_std or None) over a whole record, from the initial state."""

    def estimate(self, t, voltage, base=None) -> "EstimationResult":
        """Estimate the force over a whole record, from the initial (zero) state:
        sample instants ``t`` [s] (uniform, step :attr:`dt`), bridge output
        ``voltage`` V_o [V] and ``base`` position [m] or acceleration [m/s^2] (a
        fixed base if omitted), each of shape (n_time,)."""
        t, v = (np.asarray(a, dtype=float).reshape(-1) for a in (t, voltage))
        b = np.zeros_like(v) if base is None else np.asarray(base, dtype=float).reshape(-1)
        if v.shape != t.shape or b.shape != t.shape:
            raise EstimationError(f"t, voltage and base must have the same length; got "
                                  f"{t.shape[0]}, {v.shape[0]}, {b.shape[0]}")
        skip = self.skips_missing_voltage
        bad = ~np.isfinite(b) if skip else ~(np.isfinite(v) & np.isfinite(b))
        if bad.any():
            raise EstimationError(f"method {self.name!r} cannot use non-finite samples; rows "
                                  f"{listed_rows(np.flatnonzero(bad))} hold " + (
                                      "a non-finite base" if skip else
                                      "NaN (the kalman method skips them)"))
        force, std = self._whole_record(v, b)
        meta = {"method": self.name, "dt": self.dt, "n_modes": getattr(self, "n_modes", None),
                "base_input": self.base_input, **self.info}
        return EstimationResult(t=t, force=force, force_std=std, method=self.name,
                                notes=self.notes, metadata=meta, edges=self.edges())

    def discrete_filter(self) -> DiscreteModel | None:
        """The estimator as one discrete LTI filter (inputs [voltage, base], outputs
        [force, ...], sample time :attr:`dt`), or None if it is not one."""
        return None

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.name!r} dt={self.dt!r} s>"


class ForceEstimator(Estimator):
    """A causal, streaming tip-force estimator."""

    held: bool = False  # the last output was held (a NaN input), not computed

    @abc.abstractmethod
    def reset(self) -> None:
        """Return to the initial (zero) state."""

    @abc.abstractmethod
    def update(self, voltage: float, base: float) -> float:
        """One sample: voltage [V] and base signal -> force estimate [N]."""

    @abc.abstractmethod
    def update_many_all(self, voltage, base) -> np.ndarray:
        """A chunk: every output, shape (n_time, n_outputs), the force first."""

    def update_many(self, voltage, base, *, out=None) -> np.ndarray:
        """A chunk: voltage, base of shape (n_time,) -> force of shape (n_time,) [N],
        into ``out`` (float64, (n_time,)) when given."""
        v, b = paired_samples(voltage, base)
        force = output_buffer(out, v.shape[0])
        force[:] = self.update_many_all(v, b)[:, 0]
        return force

    def _whole_record(self, voltage, base):
        self.reset()
        return self.update_many(voltage, base), None

    def discrete_predictor(self) -> DiscreteModel | None:
        """What the filter does on a missing voltage sample (a Kalman filter's
        prediction step, in :meth:`discrete_filter`'s form, the voltage input
        unused), or None for estimators that simply hold."""
        return None

    def force_std(self) -> float | None:
        """Standard deviation of the force estimate [N], when the method has one."""
        return None


class LinearFilterEstimator(ForceEstimator):
    """An estimator that is one discrete LTI filter (``inverse``, ``kalman``,
    ``lpm``), which a closed loop or an export may run in its own kernel.

    ``filt`` has inputs [voltage [V], base [m or m/s^2]] and outputs
    ``output_names`` (the force [N] first), and must be stable; ``predictor``
    is the prediction step run on a missing voltage sample (the Kalman filter's
    time update alone), in the filter's state coordinates. :attr:`poles` are the
    filter's discrete poles.

    Streaming, batch and the closed loop step the same compiled recursion
    (:attr:`recursion`, :mod:`piezocantilever.kernels.filters`, which owns the
    modal or dense form and the missing-sample rule): a NaN base holds the last
    output (:attr:`held`); so does a NaN voltage, unless there is a prediction
    step, which then runs (:attr:`predicted`).
    """

    def __init__(self, *, name: str, filt: DiscreteModel, base_input: str,
                 output_names: tuple[str, ...] = ("force",), notes=(), info=None,
                 predictor: DiscreteModel | None = None) -> None:
        self.name, self.dt, self.base_input = name, float(filt.dt), check_base_input(base_input)
        f = self._f = DiscreteModel(*(np.ascontiguousarray(m, dtype=float)
                                      for m in (filt.Ad, filt.Bd, filt.C, filt.D)), dt=self.dt)
        if not np.all(np.isfinite(f.Ad)) or not np.all(np.isfinite(f.Bd)):
            raise EstimationError(f"{name}: the estimator filter holds non-finite values (its "
                                  "design failed numerically)")
        self.poles = np.linalg.eigvals(f.Ad)  # of the filter, discrete
        rho = radius(self.poles)
        if not rho < 1.0:
            raise EstimationError(f"{name}: the estimator filter is not stable (spectral "
                                  f"radius {rho!r} >= 1)")
        self.output_names, self.notes = tuple(output_names), tuple(notes)
        self.info = dict(info or {})
        p = predictor
        self._rec, self._T = filters.build(f.Ad, f.Bd, f.C, f.D, predictor=None if p is None
                                           else (p.Ad, p.Bd, p.C, p.D))
        self.reset()

    @property
    def filter(self) -> DiscreteModel:
        """The filter as designed: inputs [voltage, base], outputs
        :attr:`output_names`, sample time :attr:`dt`."""
        return self._f

    @property
    def recursion(self) -> filters.Recursion:
        """The compiled recursion this estimator steps (its packed matrices
        and its state), :class:`piezocantilever.kernels.filters.Recursion`."""
        return self._rec

    @property
    def state_transform(self) -> np.ndarray | None:
        """T (n, n) with filter state = T @ recursion state (modal form), or None."""
        return self._T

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

    def update_many(self, voltage, base, *, out=None) -> np.ndarray:
        """:meth:`ForceEstimator.update_many` computing the force row alone (the
        recursion still keeps every output of the last sample, which a hold repeats)."""
        v, b = paired_samples(voltage, base)
        return self._run(v, b, output_buffer(out, v.shape[0]))

    def update_many_all(self, voltage, base) -> np.ndarray:
        """All outputs for a chunk, shape (n_time, n_outputs) (names in ``output_names``)."""
        v, b = paired_samples(voltage, base)
        return self._run(v, b, np.empty((v.shape[0], self._f.C.shape[0])))

    def _run(self, v, b, y):
        status = filters.run_outputs(*self._rec, v, b, y if y.ndim == 2 else y.reshape(-1, 1))
        if v.shape[0]:
            self._status(status)
        return y

    def edges(self) -> Edges:
        """Start edge: the filter's slowest pole from the zero state; causal, so no
        end edge; delay ``info["delay_s"]`` (:mod:`.edges`)."""
        return Edges(start_samples=decay_samples(radius(self.poles)), end_samples=0,
                     delay_s=self.info.get("delay_s"),
                     how="start: the filter's slowest pole from the zero state; causal: "
                         "no end edge")

    def discrete_filter(self) -> DiscreteModel:
        return self._f


def estimator_class(name: str) -> type:
    """The estimator class registered under ``name`` (:data:`METHODS`)."""
    if name not in METHODS:
        raise EstimationError(f"estimator {name!r} is unknown; choose one of {list(METHODS)}")
    module, cls = METHODS[name].split(":")
    return getattr(importlib.import_module(module), cls)


def make_estimator(name: str, sensor: Sensor, **options) -> Estimator:
    """Build a force estimator by name (a key of :data:`METHODS`):
    ``estimator_class(name)(sensor, **options)``, ``options`` the class's
    parameters; one the class does not take is an
    :class:`~piezocantilever.errors.EstimationError` that lists them.

    Examples
    --------
    >>> from piezocantilever import presets
    >>> est = make_estimator("kalman", presets.prc400(), dt=1e-6, warn_nyquist=False)
    >>> type(est).__name__, est.name
    ('KalmanEstimator', 'kalman')
    """
    cls = estimator_class(name)
    params = inspect.signature(cls).parameters
    unknown = [k for k in options if k not in params or k == "sensor"]
    if unknown:
        known = [k for k, p in params.items() if p.kind is p.KEYWORD_ONLY]
        raise EstimationError(f"estimator {name!r} has no option {', '.join(map(repr, unknown))}"
                              f"; its options are {', '.join(known)}")
    return cls(sensor, **options)


def estimate_force(name: str, sensor: Sensor, *, t, voltage, base=None,
                   **options) -> EstimationResult:
    """Estimate the tip force over a whole record (batch call):
    ``make_estimator(name, sensor, dt=dt, **options).estimate(t, voltage, base)``
    with dt the sample time of the uniform ``t`` (:meth:`Estimator.estimate`).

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
    if "dt" in options:
        raise EstimationError("estimate_force takes the sample time from t; do not pass dt")
    est = make_estimator(name, sensor, dt=dt, **options)
    return est.estimate(t, voltage, base)


