"""Noise of the piezoresistive readout and the force resolution it allows
(docs/theory.md section 11; the parameters are in
:mod:`piezocantilever.readout.noise_model`, importable from here too).

Every source is a one-sided power spectral density of the bridge output voltage
after the amplifier [V^2/Hz] against frequency f [Hz]: Johnson, Hooge 1/f,
amplifier, thermomechanical per mode and base-sensor noise (sections
11.1-11.5; :func:`hooge_resistor_psd` gives piezoD's resistor-level Hooge
value, section 11.2). Over a band they give the force noise density and the
static and dynamic minimum detectable forces (section 11.6), and the
self-heating trade-off of section 11.7.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..beam.fluid import fluid_modes
from ..beam.modes import check_frequencies, mode_set
from ..errors import ParameterError
from ..io.naming import key
from ..models.cantilever import (ModalCoefficients, exact_frequency_response,
                                 lumped_sensitivity, modal_coefficients)
from ..parameters import Sensor
from ..results import Result
from ..validation import band as validated_band, positive
from .noise_model import (BOLTZMANN, Amplifier, NoiseModel, NoiseReadout, ResistorGeometry,
                          completion_resistance, with_resistor_geometry)
from .piezoresistor import static_sensitivity

__all__ = ["BOLTZMANN", "SOURCES", "bridge_johnson_density", "Amplifier",
           "ResistorGeometry", "NoiseModel", "NoiseReadout", "with_resistor_geometry",
           "check_band", "johnson_psd", "johnson_arm_psd", "hooge_psd", "hooge_resistor_psd",
           "amplifier_psd", "thermomechanical_psd", "thermomechanical_tip_psd",
           "base_sensor_psd", "NoiseBudget", "noise_budget", "Resolution", "resolution",
           "band_grid", "bias_power", "BiasTradeoff", "bias_tradeoff", "completion_resistance",
           "check_positive_frequencies"]

SOURCES = ("johnson", "hooge", "amplifier", "thermomechanical", "base_sensor")


def bridge_johnson_density(sensor: Sensor, *, temperature: float = 300.0) -> float:
    """Johnson voltage noise density at the amplifier output [V/sqrt(Hz)].

    ``G_a sqrt(4 k_B T R)`` with R the arm resistance (``piezoresistor.resistance``):
    four equal arms. For R = 800 ohm at 300 K, 3.64 nV/sqrt(Hz) (docs/theory.md section 4).
    """
    positive(temperature, where="temperature", unit="K")
    R = sensor.piezoresistor.resistance
    return sensor.bridge.gain * float(np.sqrt(4 * BOLTZMANN * temperature * R))


def check_positive_frequencies(sensor: Sensor, freq_hz) -> np.ndarray:
    """``freq_hz`` as a checked 1-D array of frequencies > 0 Hz (the 1/f terms)."""
    f = check_frequencies(sensor, freq_hz)
    if f.size == 0 or np.any(f <= 0):
        raise ParameterError("frequencies must be a non-empty 1-D array of values > 0 Hz "
                             f"(the 1/f terms), got {np.asarray(freq_hz)!r}")
    return f


def johnson_arm_psd(sensor: Sensor, noise: NoiseModel) -> dict[str, float]:
    """Johnson PSD at the output from each arm [V^2/Hz]: ``G_a^2 k_B T R_j``."""
    R, Rc = sensor.piezoresistor.resistance, completion_resistance(sensor, noise)
    g2kT = sensor.bridge.gain ** 2 * (BOLTZMANN * noise.temperature)
    n = sensor.bridge.active_arms
    # arms 1, 2 form the active half-bridge; 3, 4 the other one
    return {f"arm{j + 1}_" + ("active" if j < n else "partner" if j < 2 else "completion"):
            g2kT * (R if j < 2 or n == 4 else Rc) for j in range(4)}


def johnson_psd(sensor: Sensor, noise: NoiseModel, freq_hz) -> np.ndarray:
    """Johnson noise of all four arms, G_a^2 4 k_B T (R/2 + R_c/2) [V^2/Hz], shape (n_freq,)."""
    f = check_positive_frequencies(sensor, freq_hz)
    return np.full(f.shape, sum(johnson_arm_psd(sensor, noise).values()))


def hooge_resistor_psd(sensor: Sensor, noise: NoiseModel, freq_hz) -> np.ndarray:
    """1/f voltage across one active resistor, alpha (V_b/2)^2 / (N f) [V^2/Hz].

    Harley and Kenny (2000)'s form with the resistor's voltage V_b / 2, not
    referred to the bridge output and without amplifier gain; shape (n_freq,).
    """
    f = check_positive_frequencies(sensor, freq_hz)
    if noise.hooge_alpha == 0:
        return np.zeros_like(f)
    return noise.hooge_alpha * (sensor.bridge.bias / 2) ** 2 / (noise.carrier_count * f)


def hooge_psd(sensor: Sensor, noise: NoiseModel, freq_hz) -> np.ndarray:
    """Hooge noise at the output, G_a^2 n V_b^2 alpha / (16 N f) [V^2/Hz], shape (n_freq,)."""
    f = check_positive_frequencies(sensor, freq_hz)
    if noise.hooge_alpha == 0:
        return np.zeros_like(f)
    br = sensor.bridge
    return (br.gain ** 2 * br.active_arms * br.bias ** 2 * noise.hooge_alpha
            / (16 * noise.carrier_count * f))


def amplifier_psd(sensor: Sensor, noise: NoiseModel, freq_hz) -> np.ndarray:
    """Amplifier voltage and current noise at the output [V^2/Hz], shape (n_freq,)."""
    f = check_positive_frequencies(sensor, freq_hz)
    a = noise.amplifier
    R, Rc = sensor.piezoresistor.resistance, completion_resistance(sensor, noise)
    v = a.voltage_density ** 2 * (1 + a.voltage_corner / f)
    i = a.current_density ** 2 * (1 + a.current_corner / f) * (R ** 2 + Rc ** 2) / 4
    return sensor.bridge.gain ** 2 * (v + i)


def thermomechanical_psd(sensor: Sensor, freq_hz, *, temperature: float = 300.0,
                         n_modes: int = 6, output: str = "voltage") -> np.ndarray:
    """Thermomechanical noise from the fluctuation-dissipation theorem per mode.

    ``sum_i c_i^2 8 k_B T zeta_i omega_i |H_i|^2`` (docs/theory.md section 11.4), with
    c_i = C_pz a_i for ``output="voltage"`` [V^2/Hz, after the gain] or
    c_i = phi_i(L) for ``output="tip-deflection"`` [m^2/Hz]. Shape (n_freq,).
    """
    positive(temperature, where="noise.temperature", unit="K")
    if output not in ("voltage", "tip-deflection"):
        raise ParameterError(f"output = {output!r} must be 'voltage' or 'tip-deflection'")
    f = check_positive_frequencies(sensor, freq_hz)
    return _thermomechanical(modal_coefficients(sensor, n_modes), f, temperature, output)


def _thermomechanical(mc: ModalCoefficients, freq: np.ndarray, temperature: float,
                      output: str = "voltage") -> np.ndarray:
    c = mc.output_coefficients[mc.output_row(output)]
    if not mc.sensor.fluid.is_vacuum:
        # fluctuation-dissipation with the frequency-dependent fluid loss
        # (docs/theory.md section 16.5): each mode is driven by 4 k_B T times
        # its dissipative part, -Im(c^T H c) / omega with the coupled receptance
        H = mc.modal_response(freq, c, c)
        return -H.imag / (2 * np.pi * freq) * (4 * BOLTZMANN * temperature)
    H2 = np.abs(mc.receptance(freq)) ** 2
    return H2 @ (c ** 2 * 8 * BOLTZMANN * temperature * mc.zeta * mc.omega)


def thermomechanical_tip_psd(sensor: Sensor, freq_hz, *, temperature: float = 300.0,
                             loss_factor: float = 0.0) -> np.ndarray:
    """Tip-deflection thermal noise from the exact response, -(4 k_B T / omega) Im H [m^2/Hz].

    H is the exact tip-force-to-deflection response of the PDE
    (:func:`~piezocantilever.models.cantilever.exact_frequency_response`),
    fluid-loaded in the sensor's medium, with the hysteretic ``loss_factor``
    (docs/theory.md section 16.5; fluctuation-dissipation theorem, Callen and
    Welton 1951). ``freq_hz`` > 0, shape (n_freq,).
    """
    positive(temperature, where="noise.temperature", unit="K")
    f = check_positive_frequencies(sensor, freq_hz)
    H = exact_frequency_response(sensor, f, output="tip-deflection", loss_factor=loss_factor)
    return -4 * BOLTZMANN * temperature * H.imag / (2 * np.pi * f)


def base_sensor_psd(sensor: Sensor, noise: NoiseModel, freq_hz) -> np.ndarray:
    """Base-sensor noise at the output, |G_S|^2 (n_a^2 + (2 pi f)^4 x_n^2) [V^2/Hz]."""
    f = check_positive_frequencies(sensor, freq_hz)
    return _base_sensor(modal_coefficients(sensor, noise.n_modes), noise, f)


def _base_sensor(mc: ModalCoefficients, noise: NoiseModel, freq: np.ndarray) -> np.ndarray:
    om = 2 * np.pi * freq
    sa = noise.base_acceleration_density ** 2 + om ** 4 * noise.base_displacement_density ** 2
    return np.abs(mc.transfer(freq, input="base-acceleration")) ** 2 * sa


@dataclass(frozen=True)
class NoiseBudget(Result):
    """Output-voltage PSD of each source and their sum; arrays of shape (n_freq,)."""

    freq: np.ndarray  # frequencies [Hz]
    sources: dict  # SOURCES -> PSD at the amplifier output [V^2/Hz]
    force_response: np.ndarray  # G_f, V_o per N of tip force [V/N], complex
    n_modes: int | None = None  # modes of the DPM behind the shaped terms and G_f
    temperature: float | None = None  # of the resistors and the beam [K]
    bias: float | None = None  # the bridge bias [V] (for the figure)
    resistance: float | None = None  # the arm resistance [ohm] (for the figure)

    @property
    def total(self) -> np.ndarray:
        """Sum of all sources [V^2/Hz], shape (n_freq,) (they are uncorrelated)."""
        return np.sum([self.sources[k] for k in SOURCES], axis=0)

    @property
    def voltage_density(self) -> np.ndarray:
        """sqrt(total) [V/sqrt(Hz)], shape (n_freq,)."""
        return np.sqrt(self.total)

    @property
    def force_density(self) -> np.ndarray:
        """Input-referred force noise sqrt(S_V) / |G_f| [N/sqrt(Hz)], shape (n_freq,)."""
        return self.voltage_density / np.abs(self.force_response)

    def _table(self) -> list:
        return [("frequency", "Hz", self.freq), ("psd", "V^2/Hz", self.total),
                *[(f"psd_{k}", "V^2/Hz", self.sources[k]) for k in SOURCES],
                ("force_density", "N/Hz^0.5", self.force_density)]

    def columns(self) -> dict:
        """The table ``noise --out`` writes (SI, unit-suffixed names):
        ``frequency_hz``, ``psd_v2_per_hz`` (the total, the column a thermal
        spectrum is read from), ``psd_<source>_v2_per_hz`` for each source, and
        ``force_density_n_per_rthz``."""
        return {key(n, u): v for n, u, v in self._table()}

    def column_units(self) -> dict:
        return {key(n, u): u for n, u, _ in self._table()}

    def to_dict(self) -> dict:
        """Band edges, points and each source's peak PSD (the arrays are in :meth:`columns`)."""
        return {key("frequency_min", "Hz"): float(self.freq.min()),
                key("frequency_max", "Hz"): float(self.freq.max()),
                "points": int(self.freq.size),
                key("peak_psd", "V^2/Hz"): {k: float(np.max(v))
                                            for k, v in self.sources.items()}}

    def plot(self, **options):
        """Voltage density of each source and the force density
        (:func:`piezocantilever.plotting.noise.plot_noise_budget`)."""
        from ..plotting.noise import plot_noise_budget
        return plot_noise_budget(self, **options)


def noise_budget(sensor: Sensor, noise: NoiseModel, freq_hz) -> NoiseBudget:
    """Every noise source of ``sensor`` read out as described by ``noise``."""
    f = check_positive_frequencies(sensor, freq_hz)
    mc = modal_coefficients(sensor, noise.n_modes)
    sources = {
        "johnson": johnson_psd(sensor, noise, f),
        "hooge": hooge_psd(sensor, noise, f),
        "amplifier": amplifier_psd(sensor, noise, f),
        # C_pz in the modal coefficients already holds the amplifier gain
        "thermomechanical": _thermomechanical(mc, f, noise.temperature),
        "base_sensor": _base_sensor(mc, noise, f),
    }
    return NoiseBudget(freq=f, sources=sources, force_response=mc.transfer(f),
                       n_modes=noise.n_modes, temperature=noise.temperature,
                       bias=sensor.bridge.bias, resistance=sensor.piezoresistor.resistance)


def bias_power(sensor: Sensor) -> dict[str, float]:
    """Self-heating (docs/theory.md section 11.7): ``per_arm_w`` V_b^2 / (4 R) (an
    arm of an equal-arm half-bridge has V_b / 2 across it), ``active_w`` of the
    active arms and ``bridge_w`` of all four [W], the other half-bridge taken as R."""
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
        pts = fi + np.linspace(-40, 40, 801) * z * fi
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
    """Minimum detectable force and self-heating against the bridge bias
    (docs/theory.md section 11.7), each of ``biases`` [V] over ``band``."""
    v = np.atleast_1d(np.asarray(biases, dtype=float))
    if v.ndim != 1 or v.size == 0 or np.any(~np.isfinite(v)) or np.any(v <= 0):
        raise ParameterError(f"biases must be positive finite voltages, got {biases!r}")
    rs = [resolution(sensor.with_bridge(bias=float(vb)), noise, band=band, points=400)
          for vb in v]
    return BiasTradeoff(band=rs[0].band, bias=v,
                        power_per_arm=np.array([r.power["per_arm_w"] for r in rs]),
                        **{n: np.array([getattr(r, n) for r in rs])
                           for n in ("mdf_dynamic", "mdf_static")})
