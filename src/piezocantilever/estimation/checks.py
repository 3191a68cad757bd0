"""The checks every force estimator shares: the sample time, the base input,
the design arguments, band limits, the Nyquist rule, the time axis of a record
and the sample arrays the recursions take.

Every band limit and observer bandwidth [Hz] is checked by :func:`band_limit`;
the defaults and their reasons: docs/theory.md section 6.13.
"""

from __future__ import annotations

import math
import os
import sys
import warnings

import numpy as np

from .. import validation
from ..errors import EstimationError
from ..limits import MAX_MODES
from ..kernels.modal import first_nonuniform
from ..models.simulate import raise_time
from ..parameters import Sensor

__all__ = ["BASE_INPUTS", "DEFAULT_BAND_FRACTION", "OBSERVER_BAND_FRACTION", "NyquistWarning",
           "nyquist_warning", "band_limit", "check_dt", "check_base_input", "check_design",
           "uniform_time", "paired_samples", "output_buffer", "listed_rows"]

BASE_INPUTS = ("position", "acceleration")
DEFAULT_BAND_FRACTION = 0.2  # a default band limit is at most this fraction of fs
OBSERVER_BAND_FRACTION = 0.1  # a default observer bandwidth: omega dt < 1 (theory 7.3)


class NyquistWarning(UserWarning):
    """The sampling rate is too low for some modes of the model."""


def _caller_stacklevel() -> int:
    """The stacklevel of the first frame outside this package: a warning is
    then attributed to the user's call, however deep inside it was raised."""
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    level, frame = 1, sys._getframe(1)
    while frame is not None and os.path.abspath(frame.f_code.co_filename).startswith(root):
        frame = frame.f_back
        level += 1
    return level


def nyquist_warning(omega: np.ndarray, dt: float, *, model: str) -> list[int]:
    """The one rule for a model mode above the Nyquist frequency (every
    estimator, hence the loop and the export); returns the 1-based numbers of
    the modes above Nyquist.

    The sampled model stays exact at the sample instants (ZOH), so a higher
    mode above fs/2 is only listed. When the *first* mode lies above fs/2 the
    record cannot resolve the sensor's dynamics: a :class:`NyquistWarning`,
    attributed to the user's call. ``model`` names the model (``"DPM-4"``).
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
    ``default_hz`` capped at ``fraction`` x fs (1/5 for band limits, 1/10 for
    observer bandwidths, where the Euler step stays free of oscillation,
    docs/theory.md section 7.3). Raises
    :class:`~piezocantilever.errors.EstimationError` naming ``where``."""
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
    """The arguments every estimator takes, returned checked: the Sensor, the
    sample time dt [s], the modes of the DPM it is designed on (static-correction
    realisation, 1..:data:`~piezocantilever.limits.MAX_MODES`, default 4) and
    the base input, "position" (default) or "acceleration". Each estimator also
    takes ``warn_nyquist`` (default True): warn when model modes lie above the
    Nyquist frequency (:func:`nyquist_warning`)."""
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


def uniform_time(t) -> tuple[np.ndarray, float]:
    """Check ``t`` (n_time,) is finite, increasing and uniform (every step within
    0.1 % of the mean, the rule of :func:`~piezocantilever.models.simulate.raise_time`);
    return it and dt [s]."""
    t = np.asarray(t, dtype=float).reshape(-1)
    if t.shape[0] < 2:
        raise EstimationError(f"need at least 2 samples, got {t.shape[0]}")
    dt = float((t[-1] - t[0]) / (t.shape[0] - 1))
    if not (math.isfinite(dt) and dt > 0) or first_nonuniform(t, dt, 1e-3 * dt) >= 0:
        raise_time(t, dt, 1e-3 * dt, error=EstimationError)
    return t, dt


def paired_samples(voltage, base) -> tuple[np.ndarray, np.ndarray]:
    """A voltage [V] and a base record (n_samples,) as the recursions take them:
    1-D contiguous float64 (copied only when they are not)."""
    v = np.ascontiguousarray(voltage, dtype=float).reshape(-1)
    b = np.ascontiguousarray(base, dtype=float).reshape(-1)
    if b.shape != v.shape:
        raise EstimationError(f"voltage has {v.shape[0]} samples but base has {b.shape[0]}")
    return v, b


def output_buffer(out, n: int) -> np.ndarray:
    """``out`` checked as a float64 C-contiguous (n,) array, or a fresh one."""
    if out is None:
        return np.empty(n)
    if not (isinstance(out, np.ndarray) and out.dtype == np.float64 and out.shape == (n,)
            and out.flags.c_contiguous and out.flags.writeable):
        raise EstimationError(f"out must be a writable C-contiguous float64 array of shape "
                              f"({n},), got {getattr(out, 'dtype', type(out).__name__)} of "
                              f"shape {getattr(out, 'shape', '?')}")
    return out


def listed_rows(idx: np.ndarray, limit: int = 10) -> str:
    """The first ``limit`` of the row numbers ``idx`` for a message."""
    s = ", ".join(str(int(i)) for i in idx[:limit])
    return s + (f" ... ({idx.size} in all)" if idx.size > limit else "")
