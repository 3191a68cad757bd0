"""The calibration problem: the parameter map theta <-> Sensor, the checked
fit names and data, the DPM's modes and the starting point of
:func:`piezocantilever.calibration.calibrate`, aligned to a measured resonance
peak and sensitivity (docs/theory.md sections 12.5 and 12.6).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ..beam.fluid import fluid_modes
from ..errors import CalibrationError
from ..parameters import Sensor
from ..validation import positive
from ..readout.piezoresistor import static_sensitivity
from .data import FRFData, StaticData, ThermalData
from .parameters import NUISANCE, PARAMETERS, build_sensor, calibration_parameter
from .result import frf_model

__all__ = ["ParameterMap", "Problem", "build_problem", "resonance_peak"]


@dataclass(frozen=True)
class ParameterMap:
    """theta (dimensionless, ~1) <-> Sensor and physical values, through the
    registry of :mod:`piezocantilever.calibration.parameters`."""

    nominal: Sensor
    names: tuple  # nuisance names then physical names
    n_damping: int
    nuisance: dict  # name -> NuisanceParameter (with its scale)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        lo, hi = zip(*[(self.nuisance[n].lower, self.nuisance[n].upper) if n in self.nuisance
                       else calibration_parameter(n).bounds(self.nominal, self.names)
                       for n in self.names])
        return np.array(lo, float), np.array(hi, float)

    def theta0(self) -> np.ndarray:
        return np.array([self.nuisance[n].start if n in self.nuisance
                         else calibration_parameter(n).start(self.nominal)
                         for n in self.names], float)

    def sensor(self, theta) -> Sensor:
        return build_sensor(self.nominal, {n: t for n, t in zip(self.names, theta)
                                           if n not in self.nuisance}, n_modes=self.n_damping)

    def physical(self, theta) -> np.ndarray:
        s = self.sensor(theta)
        return np.array([t * self.nuisance[n].scale if n in self.nuisance
                         else calibration_parameter(n).value(s)
                         for n, t in zip(self.names, theta)], float)


def _check_fit_names(fit) -> tuple[str, ...]:
    if isinstance(fit, str):
        fit = [f.strip() for f in fit.split(",") if f.strip()]
    names = tuple(fit)
    if not names:
        raise CalibrationError("nothing to fit: give at least one parameter")
    for n in names:
        calibration_parameter(n)
    if len(set(names)) != len(names):
        raise CalibrationError(f"parameter list {list(names)} names one twice")
    return names


def resonance_peak(freq, y) -> tuple[float, float] | None:
    """Peak frequency and half-power width [Hz] of an interior resonance of
    ``y`` over ``freq``, or None (the detection rule of docs/theory.md section 12.6)."""
    y = np.asarray(y, float)
    if y.size < 7:
        return None
    ys = np.convolve(y, np.ones(5) / 5, mode="same")
    ys[:2], ys[-2:] = y[:2], y[-2:]
    base = float(np.median(ys))
    ex = ys - base
    k = int(np.argmax(ex))
    if k < 2 or k > y.size - 3 or ex[k] < 0.5 * base:
        return None
    # the nearest points at or below half the excess on each side of the peak
    below = np.flatnonzero(ex <= ex[k] / 2)
    lo, hi = below[below <= k], below[below >= k]
    if not (lo.size and hi.size):
        return float(freq[k]), float("nan")
    return float(freq[k]), float(freq[hi[0]] - freq[lo[-1]])


@dataclass
class Problem:
    """Stage 1 of :func:`piezocantilever.calibration.calibrate`: the data, the
    parameter map and the aligned start."""

    static: StaticData | None
    frf: FRFData | None
    thermal: ThermalData | None
    phys: tuple
    nuis: tuple
    names: tuple
    mp: ParameterMap
    lb: np.ndarray
    ub: np.ndarray
    theta_nominal: np.ndarray
    theta: np.ndarray
    n_modes: int
    temperature: float
    rank_tol: float
    vscale: float
    floor0: float
    notes: list


def build_problem(sensor, *, static, frf, thermal, fit, temperature, n_modes,
                  rank_tol) -> Problem:
    """Check the data and the fit names, map the parameters, align the start."""
    if static is None and frf is None and thermal is None:
        raise CalibrationError("no data: give static, frf or thermal data (or several)")
    positive(temperature, where="temperature", unit="K", error=CalibrationError)
    phys = _check_fit_names(fit)
    qmax = max([int(n[1:]) for n in phys if n not in PARAMETERS] or [1])
    n_modes = _modes(sensor, n_modes, qmax, frf, thermal)
    nuis = (("voltage_offset",) if static is not None else ()) + (
        ("noise_floor",) if thermal is not None else ())
    vscale = float(np.max(np.abs(static.voltage))) if static is not None else 1.0
    floor0 = float(np.min(thermal.psd)) if thermal is not None else 1.0
    scales = {"voltage_offset": vscale, "noise_floor": floor0}
    names = nuis + phys
    mp = ParameterMap(nominal=sensor, names=names, n_damping=max(n_modes, qmax),
              nuisance={n: dataclasses.replace(NUISANCE[n], scale=scales[n]) for n in nuis})
    lb, ub = mp.bounds()
    theta_nominal = np.clip(mp.theta0(), lb, ub)
    # starting values: f_1 and Q_1 from a measured peak, the sensitivity from the static
    # slope or the low-frequency FRF (docs/theory.md section 12.6)
    theta = theta_nominal.copy()
    aligned = _align_resonance(mp, theta, frf, thermal)
    _align_amplitude(mp, theta, static, frf, n_modes)
    notes = []
    if not aligned and any(calibration_parameter(n).moves_resonance for n in phys) \
            and (frf is not None or thermal is not None):
        notes.append("no resonance peak found in the FRF or thermal data to start f_1 from: "
                     "if the nominal f_1 is off by more than a few peak widths the fit may "
                     "have stopped in a local minimum")
    return Problem(static=static, frf=frf, thermal=thermal, phys=phys,
                    nuis=nuis, names=names, mp=mp, lb=lb, ub=ub, theta_nominal=theta_nominal,
                    theta=np.clip(theta, lb, ub), n_modes=n_modes, temperature=temperature,
                    rank_tol=rank_tol, vscale=vscale, floor0=floor0, notes=notes)


def _modes(sensor, n_modes, qmax: int, frf, thermal) -> int:
    """The DPM's modes: given, or every mode up to 1.5 times the highest measured
    frequency, plus two (at least 3, and enough for the highest q_i fitted)."""
    if n_modes is None:
        fmax = max([d.freq.max() for d in (frf, thermal) if d is not None] or [0.0])
        fi = fluid_modes(sensor, 30).fluid_frequency_hz  # the resonances in the medium
        n_modes = int(min(30, max(3, qmax + 1, np.sum(fi <= 1.5 * fmax) + 2)))
    if n_modes < qmax:
        raise CalibrationError(f"n_modes = {n_modes} cannot carry q{qmax}")
    return n_modes


def _align_resonance(mp: ParameterMap, theta, frf, thermal) -> bool:
    """Move the first parameter f_1 depends on (and Q_1) to the measured peak."""
    names = list(mp.names)
    peak = None if frf is None else resonance_peak(frf.freq, np.abs(frf.response) ** 2)
    if peak is None and thermal is not None:
        peak = resonance_peak(thermal.freq, thermal.psd)
    if peak is None:
        return False
    # f_1 ~ theta^p: one step in vacuum, a few in a fluid (docs/theory.md section 12.6)
    tuner = next((p for n, p in PARAMETERS.items() if n in names and p.f1_power), None)
    for _ in range(0 if tuner is None else 1 if mp.nominal.fluid.is_vacuum else 4):
        ratio = peak[0] / fluid_modes(mp.sensor(theta), 1).fluid_frequency_hz[0]
        theta[names.index(tuner.name)] *= ratio ** (1.0 / tuner.f1_power)
    if "q1" in names and math.isfinite(peak[1]) and peak[1] > 0:
        fm = fluid_modes(mp.sensor(theta), 1)
        q_data = float(np.clip(peak[0] / peak[1], 0.5, 1e5))
        # the fluid's loss adds to the intrinsic one, 1/Q = 1/Q_fluid + 1/Q_int
        inverse = 1.0 / q_data - 1.0 / fm.fluid_quality_factor[0]
        if inverse > 0:
            theta[names.index("q1")] *= 1.0 / (inverse * fm.intrinsic_quality_factor[0])
    return True


def _align_amplitude(mp: ParameterMap, theta, static, frf, n_modes) -> None:
    """Scale the first parameter V_o is proportional to, to the measured level."""
    names = list(mp.names)
    amp = next((n for n, p in PARAMETERS.items() if n in names and p.scales_signal), None)
    if amp is None:
        return
    s = mp.sensor(theta)
    factor = None
    if static is not None:
        factor = np.polyfit(static.force, static.voltage, 1)[0] / static_sensitivity(s)
    elif frf is not None:
        factor = abs(frf.response[0]) / abs(frf_model(s, frf, n_modes)[0])
    if factor is not None and math.isfinite(factor) and factor > 0:
        i = names.index(amp)
        upper = PARAMETERS[amp].bounds(mp.nominal, mp.names)[1]
        theta[i] = min(theta[i] * factor, upper)
