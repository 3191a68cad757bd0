"""Exact non-causal stable inversion of a whole record (docs/theory.md section 6.6,
choice (a)): for analysis after an experiment.

The partial fractions of the exact inverse of the sampled DPM-n
(:func:`piezocantilever.estimation.inverse.inverse_partial_fractions`, no
reflection) run forward or backward in time by the rule of section 6.6, then
the record is low-passed with zero phase (``scipy.signal.sosfiltfilt``) at
``bandwidth_hz``; :func:`noise_floor` gives the error a perfect model still makes.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.signal

from ..parameters import Sensor
from ..models.plant import sensor_plant
from .edges import Edges, decay_samples, radius
from ..errors import EstimationError
from .base import Estimator
from .checks import band_limit, check_design, nyquist_warning, paired_samples
from .inverse import (check_lowpass_order, conjugate_pairs, frequency_response,
                      inverse_partial_fractions)

__all__ = ["OfflineInverter", "stable_inversion", "noise_floor"]


def stable_inversion(pf, voltage: np.ndarray, base: np.ndarray) -> np.ndarray:
    """Apply the partial-fraction inverse ``pf`` to a record, stable poles
    forward and anti-stable poles backward (docs/theory.md section 6.6), shape (n_time,)."""
    v, b = np.asarray(voltage, float), np.asarray(base, float)
    out = pf.d_v * v + pf.d_b * b
    for j, k in conjugate_pairs(pf.poles, range(len(pf.poles)), 1e-12):
        lam = pf.poles[j]  # a pair's conjugate contributes the complex conjugate
        u = pf.r_v[j] * v + pf.r_b[j] * b
        if abs(lam) < 1.0:
            x = scipy.signal.lfilter([0.0, 1.0], [1.0, -lam], u)
        else:
            # end state: the steady value for the last input held (docs/theory.md section 6.6)
            x_end = u[-1] / (1.0 - lam) if u.size else 0.0
            x = scipy.signal.lfilter([-1.0 / lam], [1.0, -1.0 / lam], u[::-1],
                                     zi=np.array([x_end / lam]))[0][::-1]
        out = out + (x.real if k is None else 2.0 * x.real)
    return out


class OfflineInverter(Estimator):
    """Whole-record exact inversion (docs/theory.md section 6.6).

    It is non-causal, so it has no streaming form (no ``update``, no ``reset``):
    :meth:`invert` takes a whole record and :meth:`estimate` wraps it in an
    :class:`~piezocantilever.estimation.EstimationResult`.

    Parameters
    ----------
    sensor, dt, n_modes, base_input, warn_nyquist
        The arguments every estimator takes (:func:`~.checks.check_design`).
    bandwidth_hz : float, "auto" or None, default "auto"
        Cut-off of the zero-phase Butterworth band limit [Hz], in (0, fs/2);
        "auto" for 100 kHz, at most fs/5 (:func:`~.checks.band_limit`); None
        for no band limit (the raw exact inverse, noise gain 1 / D_res).
    lowpass_order : int, default 8
        Order of the Butterworth filter (1-12, applied forward and backward).
    force_hold : {"zoh", "foh"}, default "zoh"
        The force model between samples
        (:func:`piezocantilever.models.plant.sensor_plant`):
        ``"zoh"`` estimates the force held over each interval, ``"foh"`` the
        force at the sample instants of a smoothly varying force, free of the
        staircase's excitation of the modes near fs/2.

    Examples
    --------
    >>> import numpy as np
    >>> from piezocantilever import presets
    >>> inv = OfflineInverter(presets.prc400(), dt=1e-6, warn_nyquist=False)
    >>> inv.invert(np.zeros(100), np.zeros(100)).shape
    (100,)
    """

    name = "offline"
    default_bandwidth_hz = 100e3

    def __init__(self, sensor: Sensor, *, dt: float, n_modes: int = 4,
                 base_input: str = "position", bandwidth_hz: float | None | str = "auto",
                 lowpass_order: int = 8, force_hold: str = "zoh",
                 warn_nyquist: bool = True) -> None:
        dt, n_modes, base_input = check_design(sensor, dt, n_modes, base_input)
        if bandwidth_hz is not None:
            auto = isinstance(bandwidth_hz, str) and bandwidth_hz == "auto"
            bandwidth_hz = band_limit(None if auto else bandwidth_hz, where="bandwidth_hz",
                                      dt=dt, default_hz=self.default_bandwidth_hz)
        lowpass_order = check_lowpass_order(lowpass_order, hi=12)
        if force_hold not in ("zoh", "foh"):
            raise EstimationError(f"force_hold = {force_hold!r} must be 'zoh' or 'foh'")
        plant = sensor_plant(sensor, n_modes=n_modes, base_input=base_input, dt=dt,
                             force_hold=force_hold)
        if warn_nyquist:
            nyquist_warning(plant.omega, dt, model=f"DPM-{n_modes}")
        pf = inverse_partial_fractions(plant.discrete, reflect=False)
        sos = None if bandwidth_hz is None else scipy.signal.butter(
            lowpass_order, bandwidth_hz, fs=1.0 / dt, output="sos")
        n_anti = int(np.sum(np.abs(pf.poles) > 1))
        self.dt, self.n_modes, self.base_input = dt, n_modes, base_input
        self._pf, self._sos = pf, sos
        self.notes = (
            f"exact inverse of DPM-{n_modes} (static-correction realisation) at the samples; "
            f"{len(pf.poles) - n_anti} stable poles run forward, {n_anti} anti-stable poles "
            f"run backward in time (non-causal: needs the whole record)",
            "band limit: " + ("none" if sos is None else
                              f"zero-phase Butterworth order {lowpass_order} (forward and "
                              f"backward) at {bandwidth_hz:.6g} Hz"))
        self.info = {"model": f"DPM-{n_modes} static-correction", "bandwidth_hz": bandwidth_hz,
                     "force_hold": force_hold, "anti_stable_poles": n_anti,
                     "lowpass_order": lowpass_order}

    def invert(self, voltage, base) -> np.ndarray:
        """Invert one whole record: voltage [V], base of shape (n_time,) -> force (n_time,) [N].

        Every sample must be finite (the backward recursion has no way to
        skip one).
        """
        v, b = paired_samples(voltage, base)
        bad = np.flatnonzero(~(np.isfinite(v) & np.isfinite(b)))
        if bad.size:
            raise EstimationError(f"offline inversion cannot use non-finite samples (rows "
                                  f"{', '.join(map(str, bad[:10]))})")
        f = stable_inversion(self._pf, v, b)
        if self._sos is not None:
            pad = min(3 * 2 * self._sos.shape[0], max(len(f) - 1, 0))
            f = scipy.signal.sosfiltfilt(self._sos, f, padlen=pad)
        return f

    def edges(self) -> Edges:
        """Both ends (docs/theory.md section 21.3): the stable poles run forward
        from zero, the anti-stable ones backward from the assumed end state, each
        plus the zero-phase band limit's settling; no delay."""
        p = np.asarray(self._pf.poles)
        fwd = decay_samples(radius(p[np.abs(p) < 1.0]))
        anti = p[np.abs(p) > 1.0]
        bwd = decay_samples(1.0 / float(np.min(np.abs(anti)))) if anti.size else 0
        lp = 0 if self._sos is None else decay_samples(radius(scipy.signal.sos2zpk(self._sos)[1]))
        return Edges(start_samples=fwd + lp, end_samples=bwd + lp, delay_s=0.0,
                     how="start: the stable poles from the zero state; end: the "
                         "anti-stable poles from the assumed end state; both: the "
                         "zero-phase band limit; zero phase: no delay")

    def _whole_record(self, voltage, base):
        return self.invert(voltage, base), None


def noise_floor(truth_plant, *, voltage_noise_density: float, base_noise_std: float,
                dt: float, bandwidth_hz: float | None, lowpass_order: int = 8,
                n_freq: int = 20000) -> float:
    """RMS force error [N] of a perfect-model inversion with the same band limit.

    With the truth's own sampled model G (force), G_b (base) and a perfect
    inverse, the estimate is f + B B* G^{-1} (e - G_b n_b): the noise alone.
    Its variance is the integral over 0 .. fs/2 of

        |B|^4 (e_n^2 |1/G|^2 + (2 dt sigma_b^2) |G_b/G|^2) df

    with e_n the one-sided V_o density [V/sqrt(Hz)] and sigma_b^2 the base
    noise variance per sample (white, so its one-sided density is
    2 dt sigma_b^2). ``truth_plant`` is a :class:`~piezocantilever.models.plant.SensorPlant`.
    """
    fn = 0.5 / dt
    f = np.linspace(0.0, fn, n_freq)
    T = frequency_response(truth_plant.discrete, f)
    Gf, Gb = T[0], T[1]
    if bandwidth_hz is None:
        B2 = np.ones_like(f)
    else:
        sos = scipy.signal.butter(lowpass_order, bandwidth_hz, fs=1.0 / dt, output="sos")
        _, h = scipy.signal.sosfreqz(sos, worN=f, fs=1.0 / dt)
        B2 = np.abs(h) ** 2
    dens = B2 ** 2 * (voltage_noise_density ** 2 / np.abs(Gf) ** 2
                      + 2 * dt * base_noise_std ** 2 * np.abs(Gb / Gf) ** 2)
    return float(math.sqrt(np.trapezoid(dens, f)))
