"""Noise sources of the piezoresistive readout, each a one-sided power spectral
density of the bridge output voltage after the amplifier [V^2/Hz] against
frequency f [Hz], and their budget (the bridge and the resistances as in
:mod:`piezocantilever.readout.noise`; the formulas and their sources in
docs/theory.md sections 11.1-11.5): Johnson noise of the four arms (Nyquist
1928), Hooge 1/f noise of the active arms (Hooge 1969; Harley and Kenny,
J. MEMS 9, 226, 2000), the amplifier's voltage and current noise,
thermomechanical noise from the fluctuation-dissipation theorem per mode
(Callen and Welton 1951), and the base sensor's noise through G_S.

The ``piezod`` code (piezoD 0.13, Doll, Park and Pruitt, J. Appl. Phys. 106,
064310, 2009) writes the bridge's Hooge noise as alpha V_b^2 n / (4 N f): the
resistor's own Thevenin 1/f voltage, 4 times this module's bridge PSD
(section 11.2); :func:`hooge_resistor_psd` gives the resistor's own value.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..beam.modes import check_frequencies
from ..errors import ParameterError
from ..io.naming import key
from ..models.cantilever import ModalCoefficients, exact_frequency_response, modal_coefficients
from ..parameters import Sensor
from ..results import Result
from ..validation import positive
from .noise_model import BOLTZMANN, NoiseModel, completion_resistance

__all__ = ["SOURCES", "bridge_johnson_density", "johnson_psd", "johnson_arm_psd", "hooge_psd",
           "hooge_resistor_psd", "amplifier_psd", "thermomechanical_psd",
           "thermomechanical_tip_psd", "base_sensor_psd", "NoiseBudget", "noise_budget",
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
    kT, g2 = BOLTZMANN * noise.temperature, sensor.bridge.gain ** 2
    n = sensor.bridge.active_arms
    arms = {}
    for j in range(4):
        # arms 0, 1 form the active half-bridge; 2, 3 the other one
        Rj = R if (j < 2 or n == 4) else Rc
        role = "active" if j < n else ("partner" if j < 2 else "completion")
        arms[f"arm{j + 1}_{role}"] = g2 * kT * Rj
    return arms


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

    ``sum_i c_i^2 8 k_B T zeta_i omega_i |H_i|^2`` (module docstring), with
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
