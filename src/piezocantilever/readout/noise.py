"""Noise of the piezoresistive readout and the force resolution it allows.

Every source is a one-sided power spectral density of the bridge output
voltage after the amplifier [V^2/Hz], as a function of frequency f [Hz]. The
bridge is the one of docs/theory.md section 4: four arms, the ``n_active`` active
ones of resistance R (``piezoresistor.resistance``). The active arms and
their partners in the same half-bridge are R (that is what makes the signal
``n V_b / 4 dR/R``); for a quarter or half bridge the two arms of the other
half-bridge, which only set the reference potential, may have another value
R_c (``NoiseModel.completion_resistance``).

Johnson noise (Nyquist 1928). Arm j, a Thevenin source of density
4 k_B T R_j in series with R_j, reaches the output through the divider it
forms with its half-bridge partner, R_p / (R_j + R_p) = 1/2 for equal arms.
Each arm thus adds k_B T R_j, and the four arms together

    S_J = G_a^2 4 k_B T (R / 2 + R_c / 2)

which is 4 k_B T R for four equal arms: the bridge's output resistance.

Hooge 1/f noise (Hooge 1969; for piezoresistive cantilevers Harley and
Kenny, J. MEMS 9, 226, 2000). A resistor of N carriers has resistance
fluctuations S_R / R^2 = alpha / (N f). In the bridge the output moves by
dV = V_b dR / (4 R) for one arm (the same divider), so each active arm adds

    S_H = G_a^2 (V_b^2 / 16) alpha / (N f)

and the n active arms fluctuate independently (their PSDs add). Note: the
``piezod`` code (piezoD 0.13, the design tool of Doll, Park and Pruitt,
J. Appl. Phys. 106, 064310, 2009) writes the bridge's Hooge noise as
alpha V_b^2 n / (4 N f). That is the resistor's own Thevenin 1/f voltage
(alpha V_R^2 / (N f) with V_R = V_b / 2, Harley and Kenny's form), not yet
divided by the half-bridge divider that its Johnson term does include; it is
4 times this module's PSD (2 times in amplitude).
:func:`hooge_resistor_psd` gives the resistor's own value.

Amplifier. Input voltage noise e_n (1 + f_ce / f) and input current noise
i_n (1 + f_ci / f) flowing in each input's source resistance, R / 2 for the
active half-bridge and R_c / 2 for the other:

    S_A = G_a^2 [ e_n^2 (1 + f_ce / f) + i_n^2 (1 + f_ci / f) (R^2 + R_c^2) / 4 ]

Thermomechanical noise (fluctuation-dissipation theorem, Callen and Welton
1951, applied per mode). With mass-normalised modes the modal damping force
is 2 zeta_i omega_i q_i', so mode i is driven by an independent thermal force
of one-sided PSD 4 k_B T (2 zeta_i omega_i), and

    S_TM(f) = sum_i |c_i|^2 8 k_B T zeta_i omega_i / |omega_i^2 - omega^2 + 2 j zeta_i omega_i omega|^2

with c_i = C_pz a_i for V_o and c_i = phi_i(L) for the tip deflection. Each
term integrates over all f to k_B T c_i^2 / omega_i^2, so the tip-deflection
variance is k_B T sum phi_i(L)^2 / omega_i^2 -> k_B T g(L) = k_B T / k as the
number of modes grows (equipartition): resonances show in the PSD.

Base sensor. Force estimation subtracts the base-inertia part of V_o using a
measured base acceleration S'' (docs/theory.md section 6). Noise n_a in that
measurement (white acceleration density, or a displacement sensor's white
density x_n seen as (2 pi f)^2 x_n) enters the output as |G_S(f)|^2 S_a with
G_S the S'' -> V_o response.

Force referred. The force noise density is sqrt(S_V) / |G_f(f)| [N/sqrt(Hz)]
with G_f the DPM's force -> V_o response (static-correction form, exact at
DC). The minimum detectable force over [f_lo, f_hi] is given two ways: the
static textbook figure sqrt(int S_V df) / G_f(0), and the dynamic one
sqrt(int S_V / |G_f|^2 df), which differ once the band nears a resonance.

Self-heating. Each arm dissipates (V_b / 2)^2 / R = V_b^2 / (4 R): the
bias that raises the signal linearly raises the heat quadratically.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..beam.fluid import fluid_modes
from ..beam.modes import check_frequencies, mode_set
from ..io.naming import key
from ..models.cantilever import (ModalCoefficients, exact_frequency_response,
                                 lumped_sensitivity, modal_coefficients)
from ..errors import ParameterError
from ..parameters import Sensor
from ..results import Result
from ..validation import band as validated_band
from .piezoresistor import static_sensitivity

__all__ = ["BOLTZMANN", "ELEMENTARY_CHARGE", "bridge_johnson_density", "Amplifier",
           "ResistorGeometry", "NoiseModel", "NoiseReadout", "with_resistor_geometry",
           "check_band",
           "johnson_psd", "johnson_arm_psd", "hooge_psd", "hooge_resistor_psd",
           "amplifier_psd", "thermomechanical_psd", "thermomechanical_tip_psd", "base_sensor_psd", "NoiseBudget",
           "noise_budget", "Resolution", "resolution", "band_grid", "bias_power",
           "BiasTradeoff", "bias_tradeoff", "completion_resistance"]

BOLTZMANN = 1.380649e-23  # k_B [J/K], exact in the 2019 SI
ELEMENTARY_CHARGE = 1.602176634e-19  # q [C], exact in the 2019 SI

SOURCES = ("johnson", "hooge", "amplifier", "thermomechanical", "base_sensor")


def bridge_johnson_density(sensor: Sensor, *, temperature: float = 300.0) -> float:
    """Johnson voltage noise density at the amplifier output [V/sqrt(Hz)].

    ``G_a sqrt(4 k_B T R)`` with R the arm resistance (``piezoresistor.resistance``):
    four equal arms. For R = 800 ohm at 300 K, 3.64 nV/sqrt(Hz) (docs/theory.md section 4).
    """
    if not math.isfinite(temperature) or temperature <= 0:
        raise ParameterError(f"temperature = {temperature!r} K must be positive and finite")
    R = sensor.piezoresistor.resistance
    return sensor.bridge.gain * math.sqrt(4 * BOLTZMANN * temperature * R)


def _nonneg(owner: str, name: str, value, unit: str) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(f"{owner}.{name} must be a number, got {value!r}")
    if not math.isfinite(value) or value < 0:
        raise ParameterError(f"{owner}.{name} = {value!r} {unit} must be finite and >= 0")


def _pos(owner: str, name: str, value, unit: str) -> None:
    _nonneg(owner, name, value, unit)
    if value == 0:
        raise ParameterError(f"{owner}.{name} = 0 {unit} must be positive")


@dataclass(frozen=True)
class Amplifier:
    """Input-referred noise of the bridge amplifier (its gain is ``bridge.gain``).

    The default is a noiseless amplifier.
    """

    voltage_density: float = 0.0  # white input voltage noise e_n [V/sqrt(Hz)]
    current_density: float = 0.0  # white input current noise i_n per input [A/sqrt(Hz)]
    voltage_corner: float = 0.0  # 1/f corner of e_n, f_ce [Hz]
    current_corner: float = 0.0  # 1/f corner of i_n, f_ci [Hz]

    def __post_init__(self) -> None:
        _nonneg("amplifier", "voltage_density", self.voltage_density, "V/sqrt(Hz)")
        _nonneg("amplifier", "current_density", self.current_density, "A/sqrt(Hz)")
        _nonneg("amplifier", "voltage_corner", self.voltage_corner, "Hz")
        _nonneg("amplifier", "current_corner", self.current_corner, "Hz")


@dataclass(frozen=True)
class ResistorGeometry:
    """Cross-section of a diffused or implanted piezoresistor.

    The resistor's length along the beam is the Sensor's L2 - L1; ``legs``
    such strips are in series (2 for the usual U-shaped resistor). Give the
    sheet resistance, or the resistivity (then R_s = rho_e / t_j).

    R = R_s legs l / w  and  N = p legs l w t_j   (uniform-doping model).
    """

    width: float  # strip width w_p [m]
    junction_depth: float  # conducting thickness t_j [m]
    legs: int = 2  # strips of length L2 - L1 in series [-]; 2: the usual U shape
    sheet_resistance: float | None = None  # R_s [ohm/sq]
    resistivity: float | None = None  # rho_e [ohm m]
    carrier_concentration: float | None = None  # p or n [1/m^3]

    def __post_init__(self) -> None:
        _pos("resistor_geometry", "width", self.width, "m")
        _pos("resistor_geometry", "junction_depth", self.junction_depth, "m")
        if isinstance(self.legs, bool) or not isinstance(self.legs, int) or self.legs < 1:
            raise ParameterError(f"resistor_geometry.legs = {self.legs!r} must be an integer >= 1")
        if (self.sheet_resistance is None) == (self.resistivity is None):
            raise ParameterError("resistor_geometry needs exactly one of sheet_resistance "
                                 f"(got {self.sheet_resistance!r}) or resistivity "
                                 f"(got {self.resistivity!r})")
        if self.sheet_resistance is not None:
            _pos("resistor_geometry", "sheet_resistance", self.sheet_resistance, "ohm/sq")
        if self.resistivity is not None:
            _pos("resistor_geometry", "resistivity", self.resistivity, "ohm m")
        if self.carrier_concentration is not None:
            _pos("resistor_geometry", "carrier_concentration", self.carrier_concentration,
                 "1/m^3")

    @property
    def sheet(self) -> float:
        """R_s [ohm/sq] (rho_e / t_j when the resistivity was given)."""
        if self.sheet_resistance is not None:
            return self.sheet_resistance
        return self.resistivity / self.junction_depth

    def resistance(self, length: float) -> float:
        """R = R_s legs l / w [ohm] for strips of length ``length`` [m]."""
        _pos("resistor", "length", length, "m")
        return self.sheet * self.legs * length / self.width

    def carrier_count(self, length: float) -> float:
        """N = p legs l w t_j [-]; needs ``carrier_concentration``."""
        _pos("resistor", "length", length, "m")
        if self.carrier_concentration is None:
            raise ParameterError("resistor_geometry.carrier_concentration is not given, so "
                                 "the carrier count cannot be computed")
        return (self.carrier_concentration * self.legs * length * self.width
                * self.junction_depth)


@dataclass(frozen=True)
class NoiseModel:
    """Noise parameters the Sensor does not hold (SI units).

    Hooge noise needs both ``hooge_alpha`` > 0 and ``carrier_count``; with
    alpha = 0 it is absent. ``n_modes`` modes shape the thermomechanical and
    base-sensor terms and the force response.
    """

    temperature: float = 300.0  # T of the resistors and the beam [K]
    hooge_alpha: float = 0.0  # Hooge parameter alpha [-]
    carrier_count: float | None = None  # N, carriers in one active resistor [-]
    amplifier: Amplifier = field(default_factory=Amplifier)
    completion_resistance: float | None = None  # R_c of the other half-bridge [ohm]; None -> R
    base_acceleration_density: float = 0.0  # white S'' sensor noise [m/s^2/sqrt(Hz)]
    base_displacement_density: float = 0.0  # white S sensor noise [m/sqrt(Hz)]
    n_modes: int = 6  # modes of the DPM used for the shaped terms [-]

    def __post_init__(self) -> None:
        _pos("noise", "temperature", self.temperature, "K")
        _nonneg("noise", "hooge_alpha", self.hooge_alpha, "")
        if self.carrier_count is not None:
            _pos("noise", "carrier_count", self.carrier_count, "")
        if self.hooge_alpha > 0 and self.carrier_count is None:
            raise ParameterError(f"noise.hooge_alpha = {self.hooge_alpha!r} needs a carrier "
                                 "count N (give carrier_count, or a ResistorGeometry with "
                                 "a carrier concentration)")
        if not isinstance(self.amplifier, Amplifier):
            raise ParameterError(f"noise.amplifier must be an Amplifier, got {self.amplifier!r}")
        if self.completion_resistance is not None:
            _pos("noise", "completion_resistance", self.completion_resistance, "ohm")
        _nonneg("noise", "base_acceleration_density", self.base_acceleration_density,
                "m/s^2/sqrt(Hz)")
        _nonneg("noise", "base_displacement_density", self.base_displacement_density,
                "m/sqrt(Hz)")
        if isinstance(self.n_modes, bool) or not isinstance(self.n_modes, int) \
                or self.n_modes < 1:
            raise ParameterError(f"noise.n_modes = {self.n_modes!r} must be an integer >= 1")

    @classmethod
    def from_geometry(cls, sensor: Sensor, geometry: ResistorGeometry, **fields
                      ) -> "NoiseModel":
        """A NoiseModel whose carrier count follows ``geometry`` and the
        sensor's resistor length L2 - L1 (other fields as given); pair it with
        :func:`with_resistor_geometry` for the resistance."""
        if geometry.carrier_concentration is not None:
            fields.setdefault("carrier_count",
                              geometry.carrier_count(sensor.piezoresistor.length))
        return cls(**fields)


@dataclass(frozen=True)
class NoiseReadout:
    """A sensor as read out: its noise model, the sensor itself (its
    resistance set from the resistor geometry when one is given) and that
    geometry. What a config's ``[noise]`` table describes
    (:func:`piezocantilever.config.noise_readout`)."""

    noise: NoiseModel
    sensor: Sensor
    geometry: ResistorGeometry | None = None


def with_resistor_geometry(sensor: Sensor, geometry: ResistorGeometry) -> Sensor:
    """Copy of ``sensor`` whose resistance R = R_s legs (L2 - L1) / w follows ``geometry``."""
    return sensor.with_piezoresistor(
        resistance=geometry.resistance(sensor.piezoresistor.length))


def _freq(sensor: Sensor, freq_hz) -> np.ndarray:
    f = check_frequencies(sensor, freq_hz)
    if f.size == 0 or np.any(f <= 0):
        raise ParameterError("frequencies must be a non-empty 1-D array of values > 0 Hz "
                             f"(the 1/f terms), got {np.asarray(freq_hz)!r}")
    return f


def completion_resistance(sensor: Sensor, noise: NoiseModel) -> float:
    """R_c, the arms of the other half-bridge [ohm] (R for a full bridge or when not given)."""
    R = sensor.piezoresistor.resistance
    if sensor.bridge.active_arms == 4 or noise.completion_resistance is None:
        return R
    return noise.completion_resistance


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
    f = _freq(sensor, freq_hz)
    return np.full(f.shape, sum(johnson_arm_psd(sensor, noise).values()))


def hooge_resistor_psd(sensor: Sensor, noise: NoiseModel, freq_hz) -> np.ndarray:
    """1/f voltage across one active resistor, alpha (V_b/2)^2 / (N f) [V^2/Hz].

    Harley and Kenny (2000)'s form with the resistor's voltage V_b / 2, not
    referred to the bridge output and without amplifier gain; shape (n_freq,).
    """
    f = _freq(sensor, freq_hz)
    if noise.hooge_alpha == 0:
        return np.zeros_like(f)
    return noise.hooge_alpha * (sensor.bridge.bias / 2) ** 2 / (noise.carrier_count * f)


def hooge_psd(sensor: Sensor, noise: NoiseModel, freq_hz) -> np.ndarray:
    """Hooge noise at the output, G_a^2 n V_b^2 alpha / (16 N f) [V^2/Hz], shape (n_freq,)."""
    f = _freq(sensor, freq_hz)
    if noise.hooge_alpha == 0:
        return np.zeros_like(f)
    br = sensor.bridge
    return (br.gain ** 2 * br.active_arms * br.bias ** 2 * noise.hooge_alpha
            / (16 * noise.carrier_count * f))


def amplifier_psd(sensor: Sensor, noise: NoiseModel, freq_hz) -> np.ndarray:
    """Amplifier voltage and current noise at the output [V^2/Hz], shape (n_freq,)."""
    f = _freq(sensor, freq_hz)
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
    _pos("noise", "temperature", temperature, "K")
    if output not in ("voltage", "tip-deflection"):
        raise ParameterError(f"output = {output!r} must be 'voltage' or 'tip-deflection'")
    f = _freq(sensor, freq_hz)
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
    _pos("noise", "temperature", temperature, "K")
    f = _freq(sensor, freq_hz)
    H = exact_frequency_response(sensor, f, output="tip-deflection", loss_factor=loss_factor)
    return -4 * BOLTZMANN * temperature * H.imag / (2 * np.pi * f)


def base_sensor_psd(sensor: Sensor, noise: NoiseModel, freq_hz) -> np.ndarray:
    """Base-sensor noise at the output, |G_S|^2 (n_a^2 + (2 pi f)^4 x_n^2) [V^2/Hz]."""
    f = _freq(sensor, freq_hz)
    return _base_sensor(modal_coefficients(sensor, noise.n_modes), noise, f)


def _base_sensor(mc: ModalCoefficients, noise: NoiseModel, freq: np.ndarray) -> np.ndarray:
    om = 2 * np.pi * freq
    sa = noise.base_acceleration_density ** 2 + om ** 4 * noise.base_displacement_density ** 2
    return np.abs(mc.transfer(freq, input="base-acceleration")) ** 2 * sa


@dataclass(frozen=True)
class NoiseBudget(Result):
    """Output-voltage PSD of each source and their sum.

    Attributes
    ----------
    freq : ndarray, shape (n_freq,)
        Frequencies [Hz].
    sources : dict of str -> ndarray, shape (n_freq,)
        PSD of each source at the amplifier output [V^2/Hz], keys
        ``johnson, hooge, amplifier, thermomechanical, base_sensor``.
    force_response : ndarray, shape (n_freq,), complex
        G_f, V_o per N of tip force [V/N].
    n_modes : int or None
        Modes of the DPM (static-correction form) behind the shaped terms
        and G_f.
    temperature : float or None
        Temperature of the resistors and the beam [K].
    bias, resistance : float or None
        The bridge bias [V] and the arm resistance [ohm] (for the figure).
    """

    freq: np.ndarray
    sources: dict
    force_response: np.ndarray
    n_modes: int | None = None
    temperature: float | None = None
    bias: float | None = None
    resistance: float | None = None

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

    def columns(self) -> dict:
        """The table ``noise --out`` writes (SI, unit-suffixed names):
        ``frequency_hz``, ``psd_v2_per_hz`` (the total, the column a thermal
        spectrum is read from), ``psd_<source>_v2_per_hz`` for each source, and
        ``force_density_n_per_rthz``."""
        out = {key("frequency", "Hz"): self.freq, key("psd", "V^2/Hz"): self.total}
        out.update({key(f"psd_{k}", "V^2/Hz"): self.sources[k] for k in SOURCES})
        out[key("force_density", "N/Hz^0.5")] = self.force_density
        return out

    def column_units(self) -> dict:
        units = {key("frequency", "Hz"): "Hz", key("psd", "V^2/Hz"): "V^2/Hz"}
        units.update({key(f"psd_{k}", "V^2/Hz"): "V^2/Hz" for k in SOURCES})
        units[key("force_density", "N/Hz^0.5")] = "N/Hz^0.5"
        return units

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
    f = _freq(sensor, freq_hz)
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
        return {
            key("band", "Hz"): list(self.band),
            key("rms", "V"): dict(self.rms),
            key("total_rms", "V"): self.total_rms,
            key("sensitivity", "V/N"): self.sensitivity,
            key("lumped_sensitivity", "V/N"): self.lumped_sensitivity,
            key("mdf_static", "N"): self.mdf_static,
            key("mdf_dynamic", "N"): self.mdf_dynamic,
            key("mdf_lumped", "N"): self.mdf_lumped,
            key("thermomechanical_force", "N"): self.thermomechanical_force,
            "power": dict(self.power),
            key("temperature", "K"): self.temperature,
            "n_modes": self.n_modes,
            "notes": list(self.notes),
        }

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
        return {key("bias", "V"): self.bias, key("power_per_arm", "W"): self.power_per_arm,
                key("mdf_dynamic", "N"): self.mdf_dynamic,
                key("mdf_static", "N"): self.mdf_static}

    def column_units(self) -> dict:
        return {key("bias", "V"): "V", key("power_per_arm", "W"): "W",
                key("mdf_dynamic", "N"): "N", key("mdf_static", "N"): "N"}

    def to_dict(self) -> dict:
        out = {key("band", "Hz"): list(self.band)}
        out.update({k: v.tolist() for k, v in self.columns().items()})
        return out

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

