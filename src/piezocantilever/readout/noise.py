"""Noise of the piezoresistive readout and the force resolution it allows
(docs/theory.md section 11).

The parameters are in :mod:`piezocantilever.readout.noise_model`, the sources
in :mod:`piezocantilever.readout.spectra`; this module integrates them over a
band: the force noise density sqrt(S_V) / |G_f(f)| and the minimum detectable
force, static (sqrt(int S_V df) / G_f(0)) and dynamic (sqrt(int S_V / |G_f|^2
df)), as in section 11.6, and the self-heating trade-off of section 11.7. All
of their public names are importable from here.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..beam.fluid import fluid_modes
from ..beam.modes import check_frequencies, mode_set
from ..errors import ParameterError
from ..io.naming import key
from ..models.cantilever import lumped_sensitivity
from ..parameters import Sensor
from ..results import Result
from ..validation import band as validated_band
from .noise_model import (BOLTZMANN, Amplifier, NoiseModel, NoiseReadout, ResistorGeometry,
                          completion_resistance, with_resistor_geometry)
from .piezoresistor import static_sensitivity
from .spectra import (SOURCES, NoiseBudget, amplifier_psd, base_sensor_psd,
                      bridge_johnson_density, hooge_psd, hooge_resistor_psd, johnson_arm_psd,
                      johnson_psd, noise_budget, thermomechanical_psd, thermomechanical_tip_psd)

__all__ = ["BOLTZMANN", "SOURCES", "bridge_johnson_density", "Amplifier",
           "ResistorGeometry", "NoiseModel", "NoiseReadout", "with_resistor_geometry",
           "check_band", "johnson_psd", "johnson_arm_psd", "hooge_psd", "hooge_resistor_psd",
           "amplifier_psd", "thermomechanical_psd", "thermomechanical_tip_psd",
           "base_sensor_psd", "NoiseBudget", "noise_budget", "Resolution", "resolution",
           "band_grid", "bias_power", "BiasTradeoff", "bias_tradeoff", "completion_resistance"]


def bias_power(sensor: Sensor) -> dict[str, float]:
    """Self-heating: power per arm V_b^2 / (4 R) and for the whole bridge [W].

    Each arm of an equal-arm half-bridge has V_b / 2 across it. The other
    half-bridge (R_c) is taken equal to R here.

    Returns
    -------
    dict of str -> float
        ``per_arm_w`` (one arm), ``active_w`` (the active arms) and
        ``bridge_w`` (all four arms) [W].
    """
    R, Vb = sensor.piezoresistor.resistance, sensor.bridge.bias
    per_arm = Vb ** 2 / (4 * R)
    return {key("per_arm", "W"): per_arm,
            key("active", "W"): sensor.bridge.active_arms * per_arm,
            key("bridge", "W"): 4 * per_arm}


def check_band(sensor: Sensor, band) -> tuple[float, float]:
    """``band`` = (f_lo, f_hi) [Hz] checked: 0 < f_lo < f_hi <= the beam's
    :func:`~piezocantilever.beam.modes.max_frequency_hz` (above it no beam
    model holds, and integrals of white noise over such a band mean nothing)."""
    lo, hi = validated_band(band, where="band")
    check_frequencies(sensor, [hi], where=f"band ({lo:g}, {hi:g}) Hz: its upper edge")
    return lo, hi


def band_grid(sensor: Sensor, band, *, n_modes: int = 6, points: int = 1500) -> np.ndarray:
    """Frequencies [Hz] for integrating over ``band``: log-spaced, refined
    around each resonance inside it (+-40 half-power widths), shape (n,)."""
    lo, hi = check_band(sensor, band)
    f = [np.geomspace(lo, hi, points)]
    if sensor.fluid.is_vacuum:
        peaks = zip(mode_set(sensor, n_modes).frequencies_hz, sensor.damping.zeta(n_modes))
    else:  # the resonances and widths in the medium (docs/theory.md section 16.3)
        fm = fluid_modes(sensor, n_modes)
        peaks = zip(fm.fluid_frequency_hz, 0.5 / fm.quality_factor)
    for fi, z in peaks:
        u = np.linspace(-40, 40, 801) * z * fi
        pts = fi + u
        f.append(pts[(pts > lo) & (pts < hi)])
    return np.unique(np.concatenate(f))


def _integrate(f: np.ndarray, psd: np.ndarray) -> float:
    return float(np.trapezoid(psd, f))


_RESOLUTION_KEYS = (("total_rms", "V"), ("sensitivity", "V/N"), ("lumped_sensitivity", "V/N"),
                    ("mdf_static", "N"), ("mdf_dynamic", "N"), ("mdf_lumped", "N"),
                    ("thermomechanical_force", "N"))
_BIAS_COLUMNS = (("bias", "V"), ("power_per_arm", "W"), ("mdf_dynamic", "N"), ("mdf_static", "N"))


@dataclass(frozen=True)
class Resolution(Result):
    """Integrated noise and the minimum detectable force over one band.

    ``rms`` holds each source's rms output voltage over the band [V];
    ``total_rms`` their root sum of squares [V]. ``sensitivity`` is the
    exact static V/N (:func:`~piezocantilever.readout.static_sensitivity`);
    ``lumped_sensitivity`` the LPM's (docs/theory.md section 5).
    ``mdf_static`` = total_rms / sensitivity [N], the textbook figure;
    ``mdf_dynamic`` = sqrt(int S_V / |G_f|^2 df) [N];
    ``mdf_lumped`` = total_rms / lumped_sensitivity [N]; ``thermomechanical_force``
    the thermomechanical part alone, referred dynamically [N]; ``power`` the
    self-heating of :func:`bias_power` [W]. ``notes`` flag
    where the model is stretched: a band reaching above the highest of the
    ``n_modes`` modes, whose thermomechanical and base-sensor terms then miss
    the modes above.
    """

    band: tuple[float, float]
    rms: dict
    total_rms: float
    sensitivity: float
    lumped_sensitivity: float
    mdf_static: float
    mdf_dynamic: float
    mdf_lumped: float
    thermomechanical_force: float
    power: dict
    temperature: float
    n_modes: int
    notes: tuple = ()

    def to_dict(self) -> dict:
        """JSON-ready summary (SI units, keys name the unit)."""
        return {key("band", "Hz"): list(self.band), key("rms", "V"): dict(self.rms),
                **{key(n, u): getattr(self, n) for n, u in _RESOLUTION_KEYS},
                "power": dict(self.power), key("temperature", "K"): self.temperature,
                "n_modes": self.n_modes, "notes": list(self.notes)}

    def columns(self) -> dict:
        """One row per source (and the total): its rms output voltage [V]."""
        names = list(self.rms) + ["total"]
        return {"source": np.array(names),
                key("rms", "V"): np.array(list(self.rms.values()) + [self.total_rms])}

    def column_units(self) -> dict:
        return {"source": "", key("rms", "V"): "V"}

    def plot(self, **options):
        """Bar chart of each source's rms voltage
        (:func:`piezocantilever.plotting.noise.plot_resolution`)."""
        from ..plotting.noise import plot_resolution
        return plot_resolution(self, **options)


def resolution(sensor: Sensor, noise: NoiseModel, *, band, points: int = 1500) -> Resolution:
    """Integrated noise and minimum detectable force over ``band`` = (f_lo, f_hi) [Hz].

    Examples
    --------
    >>> from piezocantilever import presets
    >>> r = resolution(presets.prc400(), NoiseModel(), band=(1, 10e3))
    >>> 0.2e-9 < r.mdf_static < 0.4e-9
    True
    """
    lo, hi = check_band(sensor, band)
    f = band_grid(sensor, (lo, hi), n_modes=noise.n_modes, points=points)
    b = noise_budget(sensor, noise, f)
    rms = {k: math.sqrt(_integrate(f, v)) for k, v in b.sources.items()}
    total = math.sqrt(_integrate(f, b.total))
    sens = float(static_sensitivity(sensor))
    lumped = lumped_sensitivity(sensor)
    g2 = np.abs(b.force_response) ** 2
    f_top = float(mode_set(sensor, noise.n_modes).frequencies_hz[-1])
    notes = () if hi <= f_top else (
        f"the band reaches {hi:.4g} Hz, above the highest of the {noise.n_modes} modes "
        f"({f_top:.4g} Hz): the thermomechanical and base-sensor noise of the modes above "
        "is missing (raise the number of modes)",)
    return Resolution(
        band=(lo, hi), rms=rms, total_rms=total, sensitivity=sens, lumped_sensitivity=lumped,
        mdf_static=total / abs(sens), mdf_dynamic=math.sqrt(_integrate(f, b.total / g2)),
        mdf_lumped=total / abs(lumped),
        thermomechanical_force=math.sqrt(_integrate(f, b.sources["thermomechanical"] / g2)),
        power=bias_power(sensor), temperature=noise.temperature, n_modes=noise.n_modes,
        notes=notes)


@dataclass(frozen=True)
class BiasTradeoff(Result):
    """Minimum detectable force and self-heating against the bridge bias.

    Arrays of shape (n_bias,): ``bias`` [V], ``power_per_arm`` [W],
    ``mdf_dynamic`` and ``mdf_static`` [N] (:class:`Resolution`).
    """

    band: tuple[float, float]
    bias: np.ndarray
    power_per_arm: np.ndarray
    mdf_dynamic: np.ndarray
    mdf_static: np.ndarray

    def columns(self) -> dict:
        return {key(n, u): getattr(self, n) for n, u in _BIAS_COLUMNS}

    def column_units(self) -> dict:
        return {key(n, u): u for n, u in _BIAS_COLUMNS}

    def to_dict(self) -> dict:
        return {key("band", "Hz"): list(self.band),
                **{k: v.tolist() for k, v in self.columns().items()}}

    def plot(self, **options):
        """MDF and power against bias
        (:func:`piezocantilever.plotting.noise.plot_bias_tradeoff`)."""
        from ..plotting.noise import plot_bias_tradeoff
        return plot_bias_tradeoff(self, **options)


def bias_tradeoff(sensor: Sensor, noise: NoiseModel, *, band, biases) -> BiasTradeoff:
    """Minimum detectable force and self-heating against the bridge bias.

    The signal grows as V_b and the Hooge noise as V_b too, Johnson,
    amplifier and thermomechanical noise do not: the force resolution improves
    as 1/V_b until 1/f noise dominates, while each arm heats as V_b^2 / (4 R).
    """
    v = np.atleast_1d(np.asarray(biases, dtype=float))
    if v.ndim != 1 or v.size == 0 or np.any(~np.isfinite(v)) or np.any(v <= 0):
        raise ParameterError(f"biases must be positive finite voltages, got {biases!r}")
    rs = [resolution(sensor.with_bridge(bias=float(vb)), noise, band=band, points=400)
          for vb in v]
    return BiasTradeoff(band=rs[0].band, bias=v,
                        power_per_arm=np.array([r.power["per_arm_w"] for r in rs]),
                        mdf_dynamic=np.array([r.mdf_dynamic for r in rs]),
                        mdf_static=np.array([r.mdf_static for r in rs]))
