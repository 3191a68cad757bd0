"""Options of a closed-loop run: how the sensors are sampled
(:class:`Acquisition`) and which faults are injected (:class:`Faults`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import ParameterError

__all__ = ["Acquisition", "Faults"]


@dataclass(frozen=True)
class Acquisition:
    """Sampling of the piezoresistor voltage.

    ``voltage_noise_density`` None means the bridge's Johnson noise
    (:func:`~piezocantilever.readout.noise.bridge_johnson_density`);
    ``voltage_lsb`` is the ADC step referred to V_o: 16 bits over +-10 V
    behind an amplifier of gain 1000 by default, 0.31 uV.
    """

    voltage_noise_density: float | None = None  # [V/sqrt(Hz)]
    voltage_lsb: float = 20.0 / 2 ** 16 / 1000.0  # [V]
    noise: bool = True  # False: noiseless sensors (both V_o and position)

    def __post_init__(self) -> None:
        d = self.voltage_noise_density
        if d is not None and not (math.isfinite(d) and d >= 0):
            raise ParameterError(f"acquisition.voltage_noise_density = {d!r} V/sqrt(Hz) "
                                 "must be >= 0 and finite")
        if not (math.isfinite(self.voltage_lsb) and self.voltage_lsb >= 0):
            raise ParameterError(f"acquisition.voltage_lsb = {self.voltage_lsb!r} V must be "
                                 ">= 0 and finite")


@dataclass(frozen=True)
class Faults:
    """Faults injected into a run (the loop must stay bounded and say so).

    ``dropouts``: time windows (start, stop) [s] in which ``dropout_sensor``
    ("voltage", "position" or "both") returns NaN. ``noise_scale``
    multiplies both sensor noises (10 for the 10x-noise fault). Loss of
    contact, a stiffer sample or saturation are set up through the surface
    drift, the sample and the trajectory.
    """

    dropouts: tuple[tuple[float, float], ...] = ()
    dropout_sensor: str = "voltage"
    noise_scale: float = 1.0

    def __post_init__(self) -> None:
        wins = tuple((float(a), float(b)) for a, b in self.dropouts)
        for a, b in wins:
            if not (math.isfinite(a) and math.isfinite(b) and 0 <= a < b):
                raise ParameterError(f"faults.dropouts window ({a!r}, {b!r}) s must have "
                                     "0 <= start < stop")
        object.__setattr__(self, "dropouts", wins)
        if self.dropout_sensor not in ("voltage", "position", "both"):
            raise ParameterError(f"faults.dropout_sensor = {self.dropout_sensor!r} must be "
                                 "'voltage', 'position' or 'both'")
        if not (math.isfinite(self.noise_scale) and self.noise_scale >= 0):
            raise ParameterError(f"faults.noise_scale = {self.noise_scale!r} must be >= 0")
