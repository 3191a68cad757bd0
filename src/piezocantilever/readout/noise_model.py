"""The readout's noise parameters: the amplifier, the resistor's cross-section
and the noise model the sources and the resolution of
:mod:`piezocantilever.readout.noise` take (docs/theory.md sections 4 and 11)."""

from __future__ import annotations

from dataclasses import dataclass, field

from ..errors import ParameterError
from ..parameters import Sensor
from ..validation import nonnegative, positive

__all__ = ["BOLTZMANN", "Amplifier", "ResistorGeometry", "NoiseModel", "NoiseReadout",
           "with_resistor_geometry", "completion_resistance"]

BOLTZMANN = 1.380649e-23  # k_B [J/K], exact in the 2019 SI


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
        for name, unit in (("voltage_density", "V/sqrt(Hz)"), ("current_density", "A/sqrt(Hz)"),
                           ("voltage_corner", "Hz"), ("current_corner", "Hz")):
            nonnegative(getattr(self, name), where=f"amplifier.{name}", unit=unit)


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
        positive(self.width, where="resistor_geometry.width", unit="m")
        positive(self.junction_depth, where="resistor_geometry.junction_depth", unit="m")
        if isinstance(self.legs, bool) or not isinstance(self.legs, int) or self.legs < 1:
            raise ParameterError(f"resistor_geometry.legs = {self.legs!r} must be an integer >= 1")
        if (self.sheet_resistance is None) == (self.resistivity is None):
            raise ParameterError("resistor_geometry needs exactly one of sheet_resistance "
                                 f"(got {self.sheet_resistance!r}) or resistivity "
                                 f"(got {self.resistivity!r})")
        for name, unit in (("sheet_resistance", "ohm/sq"), ("resistivity", "ohm m"),
                           ("carrier_concentration", "1/m^3")):
            if getattr(self, name) is not None:
                positive(getattr(self, name), where=f"resistor_geometry.{name}", unit=unit)

    @property
    def sheet(self) -> float:
        """R_s [ohm/sq] (rho_e / t_j when the resistivity was given)."""
        return self.sheet_resistance if self.sheet_resistance is not None \
            else self.resistivity / self.junction_depth

    def resistance(self, length: float) -> float:
        """R = R_s legs l / w [ohm] for strips of length ``length`` [m]."""
        positive(length, where="resistor.length", unit="m")
        return self.sheet * self.legs * length / self.width

    def carrier_count(self, length: float) -> float:
        """N = p legs l w t_j [-]; needs ``carrier_concentration``."""
        positive(length, where="resistor.length", unit="m")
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
        positive(self.temperature, where="noise.temperature", unit="K")
        nonnegative(self.hooge_alpha, where="noise.hooge_alpha", unit="")
        if self.carrier_count is not None:
            positive(self.carrier_count, where="noise.carrier_count", unit="")
        if self.hooge_alpha > 0 and self.carrier_count is None:
            raise ParameterError(f"noise.hooge_alpha = {self.hooge_alpha!r} needs a carrier "
                                 "count N (give carrier_count, or a ResistorGeometry with "
                                 "a carrier concentration)")
        if not isinstance(self.amplifier, Amplifier):
            raise ParameterError(f"noise.amplifier must be an Amplifier, got {self.amplifier!r}")
        if self.completion_resistance is not None:
            positive(self.completion_resistance, where="noise.completion_resistance", unit="ohm")
        for name, unit in (("base_acceleration_density", "m/s^2/sqrt(Hz)"),
                           ("base_displacement_density", "m/sqrt(Hz)")):
            nonnegative(getattr(self, name), where=f"noise.{name}", unit=unit)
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


def completion_resistance(sensor: Sensor, noise: NoiseModel) -> float:
    """R_c, the arms of the other half-bridge [ohm] (R for a full bridge or when not given)."""
    return sensor.piezoresistor.resistance if sensor.bridge.active_arms == 4 \
        or noise.completion_resistance is None else noise.completion_resistance
