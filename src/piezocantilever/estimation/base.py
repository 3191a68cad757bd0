"""The common interface of the force estimators, the factory that builds them
by name, and the batch call.

Every estimator is a class constructed directly from the sensor and its
documented options (:class:`~.kalman.KalmanEstimator`,
:class:`~.inverse.InverseEstimator`, :class:`~.lpm.LPMEstimator`,
:class:`~.observer_inverse.ObserverEstimator`,
:class:`~.offline.OfflineInverter`); :func:`make_estimator` only looks the
class up by its name. Each returns the tip force [N] along +w (docs/theory.md
sections 1-2) from the measured bridge voltage V_o [V] and a base signal:
the base displacement S [m] of docs/theory.md section 2
(``base_input="position"``) or its acceleration S'' [m/s^2]
(``base_input="acceleration"``), positive along +w.

Two kinds. A :class:`ForceEstimator` is causal and streaming: it holds its
state between calls and takes one sample (``update``) or a chunk
(``update_many``). The :class:`~.offline.OfflineInverter` is non-causal: it
inverts a whole record (``invert``) and has no streaming form. Both give an
:class:`EstimationResult` over a record through :meth:`Estimator.estimate`.

The linear estimators (``inverse``, ``kalman`` at steady state, ``lpm``)
are one discrete LTI filter with inputs [voltage, base] and outputs
[force, ...], their :attr:`LinearFilterEstimator.filter`, so that a closed
loop or an export can run it in its own kernel.

Band limits. Every band limit and observer bandwidth [Hz] is checked by one
function, :func:`band_limit`: it must lie in (0, fs/2). Left as None, it is
the estimator's ``default_bandwidth_hz`` capped at ``DEFAULT_BAND_FRACTION``
= 1/5 of the sampling rate fs (observer bandwidths at 1/10, where the
explicit Euler step stays free of oscillation, docs/theory.md section 7.3).
The causal DPM estimators (``kalman``, ``inverse``, ``observer``) default to
50 kHz; the ``lpm`` baseline to 20 kHz, below its one mode near 30 kHz for the
preset, which its two derivatives would otherwise amplify; the zero-phase
``offline`` inversion to 100 kHz, since it adds no lag.
"""

from __future__ import annotations

import abc
import importlib
import inspect
import math
import warnings
from dataclasses import dataclass, field

import numpy as np

from ..errors import EstimationError
from ..limits import MAX_MODES
from ..models.statespace import DiscreteModel
from ..parameters import Sensor
from ..results import Result
from .. import validation
from ..kernels import filters
from .edges import Edges, decay_samples, radius

__all__ = ["Estimator", "ForceEstimator", "LinearFilterEstimator", "EstimationResult",
           "EstimationError", "NyquistWarning", "METHODS", "BASE_INPUTS", "make_estimator",
           "estimator_class", "estimate_force", "nyquist_warning", "band_limit",
           "DEFAULT_BAND_FRACTION", "OBSERVER_BAND_FRACTION", "paired_samples"]

# name -> "module:class" (imported on first use: the classes import this module)
METHODS = {
    "observer": "piezocantilever.estimation.observer_inverse:ObserverEstimator",
    "inverse": "piezocantilever.estimation.inverse:InverseEstimator",
    "kalman": "piezocantilever.estimation.kalman:KalmanEstimator",
    "lpm": "piezocantilever.estimation.lpm:LPMEstimator",
    "offline": "piezocantilever.estimation.offline:OfflineInverter",
}
BASE_INPUTS = ("position", "acceleration")
DEFAULT_BAND_FRACTION = 0.2  # a default band limit is at most this fraction of fs
OBSERVER_BAND_FRACTION = 0.1  # a default observer bandwidth: omega dt < 1 (theory 7.3)


class NyquistWarning(UserWarning):
    """The sampling rate is too low for some modes of the model."""


def _caller_stacklevel() -> int:
    """The stacklevel of the first frame outside this package: a warning is
    then attributed to the user's call, however deep inside it was raised."""
    import os
    import sys
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    level, frame = 1, sys._getframe(1)
    while frame is not None and os.path.abspath(frame.f_code.co_filename).startswith(root):
        frame = frame.f_back
        level += 1
    return level


def nyquist_warning(omega: np.ndarray, dt: float, *, model: str) -> list[int]:
    """The one rule for a model mode above the Nyquist frequency (used by
    every estimator, hence by the loop and the export alike); returns the
    1-based numbers of the modes above Nyquist.

    The sampled model stays exact at the sample instants (ZOH): a higher
    mode above fs/2 is aliased in the measured V_o, and the model accounts
    for it there, so it is only listed (the returned numbers). When the
    *first* mode lies above fs/2, the record cannot resolve the sensor's
    dynamics at all: a :class:`NyquistWarning`, attributed to the user's call
    (the first frame outside the package). ``model`` names the model in the
    message (e.g. ``"DPM-4"``).
    """
    fn = 0.5 / dt
    f = np.asarray(omega, dtype=float) / (2 * math.pi)
    above = [i + 1 for i, fi in enumerate(f) if fi >= fn]
    if above and above[0] == 1:
        shown = above[:5]
        lst = ", ".join(f"mode {i} at {f[i - 1] / 1e3:.4g} kHz" for i in shown)
        if len(above) > len(shown):
            lst += f" ... ({len(above)} modes in all)"
        warnings.warn(f"sample rate {1 / dt / 1e3:.4g} kHz: Nyquist frequency {fn / 1e3:.4g} "
                      f"kHz is below {lst} of the {model} model, including the first mode: "
                      "the record cannot resolve the sensor's dynamics; sample faster than "
                      f"{2 * f[0] / 1e3:.4g} kHz", NyquistWarning,
                      stacklevel=_caller_stacklevel())
    return above


def band_limit(value, *, where: str, dt: float, default_hz: float,
               fraction: float = DEFAULT_BAND_FRACTION) -> float:
    """A band limit or bandwidth [Hz] in (0, fs/2): ``value``, or when None
    ``default_hz`` capped at ``fraction`` x fs (module docstring).

    Raises :class:`~piezocantilever.errors.EstimationError` naming ``where``,
    the value and the Nyquist frequency.
    """
    if value is None:
        return float(min(default_hz, fraction / dt))
    return validation.below_nyquist(value, dt, where=where, error=EstimationError)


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


def check_design(sensor, dt, n_modes, base_input) -> tuple[float, int, str]:
    """The arguments every estimator takes: a Sensor, the sample time [s], the
    DPM's mode count (1..MAX_MODES) and the base input; returns them checked."""
    if not isinstance(sensor, Sensor):
        raise EstimationError(f"sensor must be a Sensor, got {type(sensor).__name__}")
    dt = check_dt(dt)
    check_base_input(base_input)
    if isinstance(n_modes, bool) or not isinstance(n_modes, (int, np.integer)) or n_modes < 1:
        raise EstimationError(f"n_modes = {n_modes!r} must be an integer >= 1")
    if n_modes > MAX_MODES:
        raise EstimationError(f"n_modes = {n_modes} is more than {MAX_MODES}, the most modes "
                              "a DPM is built with (piezocantilever.limits.MAX_MODES)")
    return dt, int(n_modes), base_input


class Estimator(abc.ABC):
    """A tip-force estimator, designed for one sensor and sample time.

    Attributes
    ----------
    name : str
        The name :func:`make_estimator` knows it by.
    dt : float
        Sample time [s].
    base_input : str
        ``"position"`` (S [m]) or ``"acceleration"`` (S'' [m/s^2]).
    notes : tuple of str
        How the estimator was made stable, its band limit, its model: what a
        user must know to trust the number.
    info : dict
        JSON-ready facts of the design (model, poles, bandwidths, ...).
    """

    name: str = ""
    dt: float = 0.0
    base_input: str = "position"
    notes: tuple[str, ...] = ()
    info: dict = {}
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
        """Estimate the force over a whole record, from the initial (zero) state.

        Parameters
        ----------
        t : array_like, shape (n_time,)
            Sample instants [s], uniform with step :attr:`dt`.
        voltage : array_like, shape (n_time,)
            Bridge output V_o [V].
        base : array_like, shape (n_time,), optional
            Base position [m] or acceleration [m/s^2]; a fixed base if omitted.

        Returns
        -------
        EstimationResult
        """
        t = np.asarray(t, dtype=float).reshape(-1)
        v = np.asarray(voltage, dtype=float).reshape(-1)
        b = np.zeros_like(v) if base is None else np.asarray(base, dtype=float).reshape(-1)
        if v.shape != t.shape or b.shape != t.shape:
            raise EstimationError(f"t, voltage and base must have the same length; got "
                                  f"{t.shape[0]}, {v.shape[0]}, {b.shape[0]}")
        bad = ~(np.isfinite(b) if self.skips_missing_voltage else
                np.isfinite(v) & np.isfinite(b))
        if bad.any():
            what = "a non-finite base" if self.skips_missing_voltage else "NaN"
            hint = "" if self.skips_missing_voltage else " (the kalman method skips them)"
            raise EstimationError(f"method {self.name!r} cannot use non-finite samples; rows "
                                  f"{_rows(np.flatnonzero(bad))} hold {what}{hint}")
        force, std = self._whole_record(v, b)
        meta = {"method": self.name, "dt": self.dt, "n_modes": getattr(self, "n_modes", None),
                "base_input": self.base_input}
        meta.update(self.info)
        return EstimationResult(t=t, force=force, force_std=std, method=self.name,
                                notes=self.notes, metadata=meta, edges=self.edges())

    def discrete_filter(self) -> DiscreteModel | None:
        """The estimator as one discrete LTI filter, or None if it is not one.

        Inputs [voltage, base], outputs [force, ...]; sample time :attr:`dt`.
        """
        return None

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.name!r} dt={self.dt!r} s>"


class ForceEstimator(Estimator):
    """A causal, streaming tip-force estimator.

    Besides :class:`Estimator`'s attributes:

    Attributes
    ----------
    held : bool
        True when the last output was held (a NaN input) instead of computed.
    """

    held: bool = False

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
        """A chunk: voltage, base of shape (n_time,) -> force of shape (n_time,) [N].

        ``out``, a float64 array of shape (n_time,), receives the force when given.
        """
        v, b = paired_samples(voltage, base)
        force = _out(out, v.shape[0])
        force[:] = self.update_many_all(v, b)[:, 0]
        return force

    def _whole_record(self, voltage, base):
        self.reset()
        return self.update_many(voltage, base), None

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


def paired_samples(voltage, base) -> tuple[np.ndarray, np.ndarray]:
    """A voltage record and its base record as the estimators' recursions take them.

    Parameters
    ----------
    voltage, base : array_like, shape (n_samples,)
        Bridge voltage [V] and base signal (its unit is the estimator's base input).

    Returns
    -------
    (ndarray, ndarray), each shape (n_samples,)
        1-D contiguous float64 copies (no copy when they already are).
    """
    v = np.ascontiguousarray(voltage, dtype=float).reshape(-1)
    b = np.ascontiguousarray(base, dtype=float).reshape(-1)
    if b.shape != v.shape:
        raise EstimationError(f"voltage has {v.shape[0]} samples but base has {b.shape[0]}")
    return v, b


_FINITE_BLOCK = 1 << 16  # chunks up to this size are checked with a small temporary


def all_finite(*arrays: np.ndarray) -> bool:
    """True when every value is finite, without a full-size temporary.

    A chunk of up to 65536 samples is checked directly (a temporary of at most
    64 KiB). A longer one through its sum, which is finite only if all its
    terms are (a NaN or inf propagates; an overflow of large finite values
    only sends the caller to its careful path).
    """
    for a in arrays:
        if a.shape[0] <= _FINITE_BLOCK:
            if not np.isfinite(a).all():
                return False
            continue
        with np.errstate(over="ignore", invalid="ignore"):
            if not math.isfinite(float(np.add.reduce(a))):
                return False
    return True


def _out(out, n: int) -> np.ndarray:
    """``out`` checked as a float64 C-contiguous (n,) array, or a fresh one."""
    if out is None:
        return np.empty(n)
    if not (isinstance(out, np.ndarray) and out.dtype == np.float64 and out.shape == (n,)
            and out.flags.c_contiguous and out.flags.writeable):
        raise EstimationError(f"out must be a writable C-contiguous float64 array of shape "
                              f"({n},), got {getattr(out, 'dtype', type(out).__name__)} of "
                              f"shape {getattr(out, 'shape', '?')}")
    return out


class LinearFilterEstimator(ForceEstimator):
    """An estimator that is one discrete LTI filter (inputs [voltage, base]).

    Parameters
    ----------
    name : str
        What the estimator is called (:attr:`name`).
    filt : DiscreteModel
        The filter: inputs [voltage [V], base [m or m/s^2]], outputs
        ``output_names`` (the first is the force [N]); must be stable.
    base_input : {"position", "acceleration"}
    output_names : tuple of str
    notes : tuple of str
    info : dict
    predictor : DiscreteModel, optional
        The prediction step run on a missing voltage sample (the Kalman
        filter's time update without its measurement update), in the
        filter's state coordinates.

    Attributes
    ----------
    poles : ndarray, complex
        The filter's discrete poles (eigenvalues of ``filt.Ad``).

    Notes
    -----
    Streaming, batch and the closed loop step the same compiled recursion
    (:attr:`recursion`, :mod:`piezocantilever.kernels.filters`), in the
    filter's real modal coordinates (tridiagonal: 2x2 rotation blocks) when
    they are well-conditioned, else the dense form. A NaN base holds the last
    output (:attr:`held`) and leaves the state untouched; so does a NaN
    voltage, unless the estimator has a prediction step (``predictor``, the
    Kalman filter), which then runs (:attr:`predicted`).
    """

    def __init__(self, *, name: str, filt: DiscreteModel, base_input: str,
                 output_names: tuple[str, ...] = ("force",), notes=(), info=None,
                 predictor: DiscreteModel | None = None) -> None:
        self.name = name
        self.dt = float(filt.dt)
        self.base_input = check_base_input(base_input)
        self._f = DiscreteModel(Ad=np.ascontiguousarray(filt.Ad, dtype=float),
                                Bd=np.ascontiguousarray(filt.Bd, dtype=float),
                                C=np.ascontiguousarray(filt.C, dtype=float),
                                D=np.ascontiguousarray(filt.D, dtype=float), dt=self.dt)
        if not np.all(np.isfinite(self._f.Ad)) or not np.all(np.isfinite(self._f.Bd)):
            raise EstimationError(f"{name}: the estimator filter holds non-finite values (its "
                                  "design failed numerically)")
        self.poles = np.linalg.eigvals(self._f.Ad)  # of the filter, discrete
        rho = float(np.max(np.abs(self.poles))) if self.poles.size else 0.0
        if not rho < 1.0:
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

    def update_many(self, voltage, base, *, out=None) -> np.ndarray:
        """:meth:`ForceEstimator.update_many` computing the force row alone (the
        recursion still keeps every output of the last sample, which a hold repeats)."""
        v, b = paired_samples(voltage, base)
        force = _out(out, v.shape[0])
        status = filters.run_outputs(*self._rec, v, b, force.reshape(-1, 1))
        if v.shape[0]:
            self._status(status)
        return force

    def edges(self) -> Edges:
        """Start edge: the filter's slowest pole from the zero state; causal, so no
        end edge; delay ``info["delay_s"]`` (:mod:`.edges`)."""
        return Edges(start_samples=decay_samples(radius(self.poles)), end_samples=0,
                     delay_s=self.info.get("delay_s"),
                     how="start: the filter's slowest pole from the zero state; causal: "
                         "no end edge")

    def update_many_all(self, voltage, base) -> np.ndarray:
        """All outputs for a chunk, shape (n_time, n_outputs) (names in ``output_names``)."""
        v, b = paired_samples(voltage, base)
        y = np.empty((v.shape[0], self._f.C.shape[0]))
        status = filters.run_outputs(*self._rec, v, b, y)
        if v.shape[0]:
            self._status(status)
        return y

    def discrete_filter(self) -> DiscreteModel:
        return self._f


@dataclass(frozen=True)
class EstimationResult(Result):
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
    edges : Edges or None
        The samples each end leaves unreliable and the delay
        (:meth:`Estimator.edges`); None: every sample counts.
    """

    t: np.ndarray
    force: np.ndarray
    force_std: np.ndarray | None
    method: str
    notes: tuple[str, ...] = ()
    metadata: dict = field(default_factory=dict)
    edges: Edges | None = None

    def valid(self) -> slice:
        """The samples between the edges (:attr:`edges`), possibly empty."""
        n = self.t.shape[0]
        return slice(0, n) if self.edges is None else self.edges.valid(n)

    def summary(self) -> dict:
        """The record's summary numbers, from the samples between the edges only:
        ``final_force_n`` (the last of them) at ``final_time_s``,
        ``mean_force_n``, the span ``valid_from_s`` .. ``valid_to_s`` [s], the
        ``edges`` and ``warnings`` (a record shorter than its edges has no
        summary numbers, and says so)."""
        k = self.valid()
        f, t = self.force[k], self.t[k]
        out = {"edges": None if self.edges is None else self.edges.to_dict(), "warnings": []}
        if f.size == 0 or not np.all(np.isfinite(f)):
            e = self.edges
            out.update(final_force_n=None, final_time_s=None, mean_force_n=None,
                       valid_from_s=None, valid_to_s=None)
            out["warnings"].append(
                f"{self.method}: no sample of the {self.t.shape[0]}-sample record lies "
                f"between the edges ({e.start_samples} at the start, {e.end_samples} at "
                "the end, where a transient from an unknown state exceeds "
                f"{e.tolerance:g}): no final or mean force is reported; use a longer record"
                if e is not None else f"{self.method}: the estimate is not finite")
            return out
        if k.stop < self.t.shape[0]:
            out["warnings"].append(
                f"{self.method}: the last {self.t.shape[0] - k.stop} samples carry the end "
                f"transient; the final force is the one at t = {t[-1]:.6g} s")
        out.update(final_force_n=float(f[-1]), final_time_s=float(t[-1]),
                   mean_force_n=float(np.mean(f)), valid_from_s=float(t[0]),
                   valid_to_s=float(t[-1]))
        return out

    def columns(self) -> dict[str, np.ndarray]:
        """``time``, ``force`` and (when present) ``force_std`` columns."""
        cols = {"time": self.t, "force": self.force}
        if self.force_std is not None:
            cols["force_std"] = self.force_std
        return cols

    def column_units(self) -> dict:
        return {"time": "s", "force": "N", "force_std": "N"}

    def to_dict(self) -> dict:
        """The method, its notes and metadata, the estimate's range [N] and
        :meth:`summary`, all over the samples between the edges."""
        f = self.force[self.valid()]
        f = f[np.isfinite(f)]
        return {"method": self.method, "n_samples": int(self.t.shape[0]),
                "force_min_n": float(f.min()) if f.size else None,
                "force_max_n": float(f.max()) if f.size else None,
                "force_std_n": (float(np.nanmedian(self.force_std))
                                if self.force_std is not None else None),
                "notes": list(self.notes), "metadata": self.metadata, **self.summary()}

    def plot(self, *, voltage=None, true_force=None, title: str | None = None):
        """The estimate against time (:func:`piezocantilever.plotting.plot_force_estimate`)."""
        from ..plotting import plot_force_estimate
        return plot_force_estimate(self, voltage=voltage, true_force=true_force, title=title)


def estimator_class(name: str) -> type:
    """The estimator class registered under ``name`` (:data:`METHODS`)."""
    if name not in METHODS:
        raise EstimationError(f"estimator {name!r} is unknown; choose one of {list(METHODS)}")
    module, cls = METHODS[name].split(":")
    return getattr(importlib.import_module(module), cls)


def make_estimator(name: str, sensor: Sensor, **options) -> Estimator:
    """Build a force estimator by name: ``estimator_class(name)(sensor, **options)``.

    Parameters
    ----------
    name : {"kalman", "inverse", "observer", "lpm", "offline"}
        :class:`~.kalman.KalmanEstimator`, :class:`~.inverse.InverseEstimator`,
        :class:`~.observer_inverse.ObserverEstimator`,
        :class:`~.lpm.LPMEstimator` or :class:`~.offline.OfflineInverter`.
    sensor : Sensor
    **options
        The class's parameters (``dt`` [s], ``n_modes``, ``base_input``, and its
        own); an option the class does not take is an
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
                   **options) -> EstimationResult:
    """Estimate the tip force over a whole record (batch call).

    ``make_estimator(name, sensor, dt=dt, **options).estimate(t, voltage, base)``
    with dt the sample time of ``t``.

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
    **options
        The estimator's parameters (``base_input``, ``n_modes``, ...).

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
    if "dt" in options:
        raise EstimationError("estimate_force takes the sample time from t; do not pass dt")
    est = make_estimator(name, sensor, dt=dt, **options)
    return est.estimate(t, voltage, base)


def _rows(idx: np.ndarray, limit: int = 10) -> str:
    s = ", ".join(str(int(i)) for i in idx[:limit])
    return s + (f" ... ({idx.size} in all)" if idx.size > limit else "")
