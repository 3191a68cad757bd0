"""Self-heating of the beam by the bridge bias: the steady 1-D fin
theta = T - T_ambient with the bridge's heat on the resistor, its closed form
and the bridge offset it causes (docs/theory.md sections 16.6 and 16.7).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from ..parameters import Sensor
from ..results import Result
from ..validation import integer

__all__ = ["SelfHeating", "self_heating", "fin_temperature"]


def fin_temperature(sensor: Sensor, x) -> np.ndarray:
    """The temperature rise theta(x) [K] at positions ``x`` [m], shape of ``x``
    (closed form of docs/theory.md section 16.7)."""
    c, br, pr = sensor.cantilever, sensor.bridge, sensor.piezoresistor
    x = np.asarray(x, dtype=float)
    if np.any(~np.isfinite(x)) or np.any(x < 0) or np.any(x > c.length * (1 + 1e-12)):
        raise ParameterError(f"positions must lie on the beam [0, {c.length!r}] m")
    L, L1, L2 = c.length, pr.start, pr.end
    kA = sensor.material.thermal_conductivity * c.width * c.thickness
    q = br.active_arms * br.bias ** 2 / (4 * pr.resistance * (L2 - L1))
    a1, b1 = np.full_like(x, L1), np.clip(x, L1, L2)  # sources behind x
    a2, b2 = np.clip(x, L1, L2), np.full_like(x, L2)  # sources ahead of x
    h = sensor.fluid.heat_transfer_coefficient
    if h == 0:
        return q / kA * ((b1 ** 2 - a1 ** 2) / 2 + x * (b2 - a2))
    m = math.sqrt(h * 2 * (c.width + c.thickness) / kA)
    behind = np.cosh(m * (L - x)) * 2 * np.sinh(m * (a1 + b1) / 2) * np.sinh(m * (b1 - a1) / 2)
    ahead = np.sinh(m * x) * 2 * np.cosh(m * (2 * L - a2 - b2) / 2) * np.sinh(m * (b2 - a2) / 2)
    return q / (kA * m ** 2 * math.cosh(m * L)) * (behind + ahead)


@dataclass(frozen=True)
class SelfHeating(Result):
    """The steady temperature rise along the beam (docs/theory.md section 16.6).

    ``x`` and ``rise`` have shape (n_points,).
    """

    x: np.ndarray  # positions [m]
    rise: np.ndarray  # theta(x) = T - T_ambient [K]
    max_rise: float  # max theta [K]
    mean_resistor_rise: float  # mean of theta over [L1, L2] [K]
    tip_rise: float  # theta(L) [K]
    thermal_offset: float  # bridge offset from the heated arms [V]
    power: float  # heat dissipated on the beam [W]

    def to_dict(self) -> dict:
        return {"max_temperature_rise_k": self.max_rise,
                "mean_resistor_temperature_rise_k": self.mean_resistor_rise,
                "tip_temperature_rise_k": self.tip_rise, "thermal_offset_v": self.thermal_offset,
                "heating_power_w": self.power}

    def columns(self) -> dict:
        return {"x_m": self.x, "temperature_rise_k": self.rise}

    def column_units(self) -> dict:
        return {"x_m": "m", "temperature_rise_k": "K"}

    def plot(self):
        """The profile (:func:`piezocantilever.plotting.fluid.plot_self_heating`)."""
        from ..plotting.fluid import plot_self_heating
        return plot_self_heating({"temperature rise": self})


def self_heating(sensor: Sensor, *, points: int = 201) -> SelfHeating:
    """The self-heating of ``sensor`` in its fluid, the profile on ``points``
    (>= 2) equally spaced positions over the beam; the maximum and the resistor
    mean as docs/theory.md section 16.7 states.

    Examples
    --------
    >>> from piezocantilever import presets
    >>> r = self_heating(presets.prc400())
    >>> r.max_rise == r.tip_rise  # in vacuum the tip is hottest
    True
    """
    points = integer(points, where="points", lo=2)
    import scipy.optimize  # loaded on first use: the package imports without it
    c, pr, br = sensor.cantilever, sensor.piezoresistor, sensor.bridge
    x = np.linspace(0.0, c.length, points)
    g, w = np.polynomial.legendre.leggauss(40)
    mean = float(fin_temperature(sensor, pr.start + (g + 1) * pr.length / 2) @ w / 2)
    tip = float(fin_temperature(sensor, [c.length])[0])
    # the maximum lies in [L1, L2] or at L (docs/theory.md section 16.7)
    res = scipy.optimize.minimize_scalar(
        lambda x: -float(fin_temperature(sensor, [x])[0]), bounds=(pr.start, c.length),
        method="bounded", options={"xatol": 1e-12 * c.length})
    return SelfHeating(x=x, rise=fin_temperature(sensor, x), max_rise=max(-float(res.fun), tip),
                       mean_resistor_rise=mean, tip_rise=tip,
                       thermal_offset=float(br.gain * br.active_arms * br.bias / 4 * pr.tcr
                                            * mean),
                       power=br.active_arms * br.bias ** 2 / (4 * pr.resistance))
