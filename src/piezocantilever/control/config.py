"""Options of a closed-loop run: how the sensors are sampled
(:class:`Acquisition`), which faults are injected (:class:`Faults`) and how
the run is computed (:class:`Numerics`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import LoopError, ParameterError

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
        r = self.rate_hz
        if isinstance(r, bool) or not (isinstance(r, (int, float)) and 1e3 <= r <= 1e6):
            raise LoopError(f"acquisition.rate_hz = {r!r} Hz must lie in [1 kHz, 1 MHz]")
        object.__setattr__(self, "rate_hz", float(r))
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
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
                raise LoopError(f"numerics.{name} = {v!r} must be an integer >= 1")
            object.__setattr__(self, name, int(v))
        h = self.plant_step
        if isinstance(h, bool) or not (isinstance(h, (int, float)) and math.isfinite(h)
                                       and h > 0):
            raise LoopError(f"numerics.plant_step = {h!r} s must be positive")
        object.__setattr__(self, "plant_step", float(h))
        if self.engine not in ("auto", "compiled", "python"):
            raise LoopError(f"numerics.engine = {self.engine!r} must be 'auto', 'compiled' "
                            "or 'python'")
