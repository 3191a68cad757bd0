"""Options of a closed-loop run: how the sensors are sampled
(:class:`Acquisition`), which faults are injected (:class:`Faults`) and how
the run is computed (:class:`Numerics`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import LoopError, ParameterError
from ..validation import choice, fmt, integer, nonnegative, number, positive

__all__ = ["Acquisition", "Faults", "Numerics"]


@dataclass(frozen=True)
class Acquisition:
    """Sampling of the sensors, at the controller rate.

    ``rate_hz`` is the rate of the sensors and the controller, 1 kHz to
    1 MHz (10-100 kHz intended); ``voltage_noise_density`` None means the
    bridge's Johnson noise
    (:func:`~piezocantilever.readout.noise.bridge_johnson_density`);
    ``voltage_lsb`` is the ADC step referred to V_o: 16 bits over +-10 V
    behind an amplifier of gain 1000 by default, 0.31 uV.
    """

    rate_hz: float = 100e3  # [Hz]
    voltage_noise_density: float | None = None  # [V/sqrt(Hz)]
    voltage_lsb: float = 20.0 / 2 ** 16 / 1000.0  # [V]
    noise: bool = True  # False: noiseless sensors (both V_o and position)

    def __post_init__(self) -> None:
        r = number(self.rate_hz, where="acquisition.rate_hz", unit="Hz", error=LoopError)
        if not 1e3 <= r <= 1e6:
            raise LoopError(f"acquisition.rate_hz = {fmt(r, 'Hz')} must lie in [1 kHz, 1 MHz]")
        object.__setattr__(self, "rate_hz", r)
        if self.voltage_noise_density is not None:
            nonnegative(self.voltage_noise_density, where="acquisition.voltage_noise_density",
                        unit="V/sqrt(Hz)")
        nonnegative(self.voltage_lsb, where="acquisition.voltage_lsb", unit="V")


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
        choice(self.dropout_sensor, ("voltage", "position", "both"),
               where="faults.dropout_sensor")
        nonnegative(self.noise_scale, where="faults.noise_scale")


@dataclass(frozen=True)
class Numerics:
    """How a closed-loop run is computed.

    ``plant_modes`` and ``estimator_modes`` are the modes of the plant's DPM
    and of a named estimator's model (``plant_modes`` must exceed
    ``estimator_modes`` for the DPM-based estimators unless they are equal on
    purpose); ``plant_step`` the largest plant sub-step [s]; ``engine`` the
    loop body's engine (:mod:`piezocantilever.control.loop`).
    """

    plant_modes: int = 8
    estimator_modes: int = 4
    plant_step: float = 1e-6  # [s]
    engine: str = "auto"  # "auto", "compiled" or "python"

    def __post_init__(self) -> None:
        for name in ("plant_modes", "estimator_modes"):
            object.__setattr__(self, name, integer(getattr(self, name), where=f"numerics.{name}",
                                                   lo=1, error=LoopError))
        object.__setattr__(self, "plant_step", positive(
            self.plant_step, where="numerics.plant_step", unit="s", error=LoopError))
        choice(self.engine, ("auto", "compiled", "python"), where="numerics.engine",
               error=LoopError)
