"""The nanopositioning stage that moves the cantilever base (docs/theory.md
sections 8.1-8.2: the axis, the advance a = -S toward the sample, in which
every stage quantity here is given [m], and the model
``a'' + 2 zeta_s omega_s a' + omega_s^2 a = omega_s^2 (g_s u - h)`` with the
Bouc-Wen hysteresis h, the amplifier voltage u clipped to its limits and a
held inside the travel by hard stops). The defaults are *representative* of
a flexure-guided PZT stage of the PI P-753 class, not datasheet values.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..kernels.loop import bouc_wen_jump
from ..errors import ParameterError
from ..validation import choice, nonnegative, positive

__all__ = ["BoucWen", "PositionSensor", "Stage", "p753_like", "bouc_wen_jump"]


@dataclass(frozen=True)
class BoucWen:
    """Bouc-Wen hysteresis of a PZT actuator, in metres of stage advance:
    ``h' = alpha g_s u' - beta |u'| h - gamma u' |h|`` (docs/theory.md section
    8.2), ``|gamma| < beta``. The defaults give a loop width over a 0-120 V
    cycle in the 10-15 % of the travel typical of PZT stacks (tested).
    """

    alpha: float = 0.24  # [-]
    beta: float = 0.012  # [1/V]
    gamma: float = 0.008  # [1/V]

    def __post_init__(self) -> None:
        positive(self.alpha, where="hysteresis.alpha")
        positive(self.beta, where="hysteresis.beta", unit="1/V")
        if not math.isfinite(self.gamma) or abs(self.gamma) >= self.beta:
            raise ParameterError(
                f"hysteresis.gamma = {self.gamma!r} 1/V must satisfy |gamma| < beta = "
                f"{self.beta!r} 1/V")


@dataclass(frozen=True)
class PositionSensor:
    """The stage's capacitive position sensor: white noise and an ADC step."""

    noise_rms: float = 0.2e-9  # rms noise per sample at the controller rate [m]
    resolution: float = 12e-6 / 2 ** 18  # quantization step (18 bit over 12 um) [m]

    def __post_init__(self) -> None:
        nonnegative(self.noise_rms, where="position_sensor.noise_rms", unit="m")
        nonnegative(self.resolution, where="position_sensor.resolution", unit="m")


@dataclass(frozen=True)
class Stage:
    """A second-order PZT stage with amplifier limits, travel limits and
    optional hysteresis (module docstring for the equations).

    Attributes are SI; ``gain`` g_s converts volts to metres of advance.
    """

    resonance_hz: float = 3.0e3  # f_s = omega_s / (2 pi) [Hz]
    damping_ratio: float = 0.05  # zeta_s [-]
    gain: float = 0.1e-6  # g_s [m/V]
    travel: tuple[float, float] = (0.0, 12e-6)  # hard stops of the advance a [m]
    voltage_limits: tuple[float, float] = (-20.0, 120.0)  # amplifier range [V]
    hysteresis: BoucWen | None = field(default_factory=BoucWen)
    sensor: PositionSensor = field(default_factory=PositionSensor)

    def __post_init__(self) -> None:
        positive(self.resonance_hz, where="stage.resonance_hz", unit="Hz")
        positive(self.damping_ratio, where="stage.damping_ratio")
        positive(self.gain, where="stage.gain", unit="m/V")
        for name, unit in (("travel", "m"), ("voltage_limits", "V")):
            lo, hi = getattr(self, name)
            if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                raise ParameterError(
                    f"stage.{name} = ({lo!r}, {hi!r}) {unit} must be finite with low < high")
            object.__setattr__(self, name, (float(lo), float(hi)))
        if self.hysteresis is not None and not isinstance(self.hysteresis, BoucWen):
            raise ParameterError(
                f"stage.hysteresis = {self.hysteresis!r} must be a BoucWen or None")

    @property
    def omega(self) -> float:
        """omega_s [rad/s]."""
        return 2 * math.pi * self.resonance_hz

    @property
    def input_gain(self) -> float:
        """b = omega_s^2 g_s: acceleration per volt [m/s^2/V], the b of MRC-PE."""
        return self.omega ** 2 * self.gain

    def linear_model(self, *, input_: str = "voltage"):
        """The linear stage ``a'' + 2 zeta_s omega_s a' + omega_s^2 a = omega_s^2 v``
        as a :class:`~piezocantilever.models.statespace.LinearModel`, state
        [a, a'], output a [m]; input the amplifier voltage u [V] (v = g_s u,
        ``input_="voltage"``) or the drive v [m] itself (``"drive"``)."""
        from ..models.statespace import LinearModel
        g, unit = {"voltage": (self.gain, "V"), "drive": (1.0, "m")}[
            choice(input_, ("voltage", "drive"), where="input_")]
        w, z = self.omega, self.damping_ratio
        return LinearModel(A=np.array([[0.0, 1.0], [-w * w, -2 * z * w]]),
                           B=np.array([[0.0], [w * w * g]]), C=np.array([[1.0, 0.0]]),
                           D=np.zeros((1, 1)), input_names=(input_,),
                           output_names=("advance",), state_names=("advance", "rate"),
                           input_units=(unit,), output_units=("m",), name="stage")

    def hysteresis_parameters(self) -> tuple[float, float, float]:
        """(alpha g_s [m/V], beta [1/V], gamma [1/V]); zeros without hysteresis."""
        hw = self.hysteresis
        return (0.0, 0.0, 0.0) if hw is None else (hw.alpha * self.gain, hw.beta, hw.gamma)

    def quasi_static(self, voltage) -> np.ndarray:
        """Static advance g_s u - h [m] along a voltage history, shape (n,).

        The stage is taken at rest at every voltage (no dynamics); this is
        the hysteresis loop a slow triangle drive traces.
        """
        u = np.asarray(voltage, dtype=float)
        ag, b, g = self.hysteresis_parameters()
        out = np.empty_like(u)
        h = 0.0
        prev = u[0] if len(u) else 0.0
        for i, ui in enumerate(u):
            if ag > 0:
                h = bouc_wen_jump(h, ui - prev, ag, b, g)
            prev = ui
            out[i] = self.gain * ui - h
        return out


def p753_like() -> Stage:
    """The default :class:`Stage`: representative of a PI P-753-class flexure
    PZT stage (not datasheet values)."""
    return Stage()
