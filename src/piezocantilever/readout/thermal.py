"""Self-heating of the beam by the bridge bias: the steady 1-D fin
(docs/theory.md section 16.6).

With theta = T - T_ambient along the beam::

    k A theta'' - h_c P theta + q(x) = 0,   theta(0) = 0,   theta'(L) = 0,

A = b h, P = 2 (b + h), k the beam's thermal conductivity
(``material.thermal_conductivity``), h_c the convection coefficient of the
fluid (``fluid.heat_transfer_coefficient``, 0 in vacuum) and q the heat per
length, uniform over the resistor [L1, L2]: each active arm dissipates
V_b^2 / (4 R), so q = n_a V_b^2 / (4 R (L2 - L1)).

With m^2 = h_c P / (k A), the Green's function of the operator with these
boundary conditions is G(x, xi) = sinh(m x<) cosh(m (L - x>)) / (m cosh(m L))
(x< and x> the smaller and larger of x, xi), so
theta(x) = (q / k A) int_{L1}^{L2} G(x, xi) dxi in closed form::

    theta = q / (k A m^2 cosh mL) [ cosh(m (L - x)) 2 sinh(m (a1 + b1) / 2) sinh(m (b1 - a1) / 2)
                                    + sinh(m x) 2 cosh(m (2L - a2 - b2) / 2) sinh(m (b2 - a2) / 2) ]

with [a1, b1] = [L1, min(x, L2)] (sources behind x) and [a2, b2] = [max(x, L1), L2]
(sources ahead of x), each empty when reversed; the products of sinh are the
differences cosh - cosh and sinh - sinh written without cancellation. In
vacuum (m = 0) G = min(x, xi) and theta = (q / k A) [(b1^2 - a1^2) / 2 + x (b2 - a2)].

The resistance changes by tcr theta, so the heated arms offset the bridge by
G_a n_a (V_b / 4) tcr theta_mean (the signal formula of docs/theory.md section
4.3 with dR/R = tcr theta_mean), when the completion arms stay at ambient.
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
    """The temperature rise theta(x) [K] at positions ``x`` [m] (module docstring)."""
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
    """The self-heating of ``sensor`` in its fluid, on ``points`` positions.

    The maximum is located to round-off (the profile's one interior maximum
    lies on the resistor or at the tip); the resistor mean uses 40-point
    Gauss-Legendre quadrature, exact for this smooth profile.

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
    # theta' > 0 up to L1 and theta'' >= 0 beyond L2 with theta'(L) = 0, so the maximum
    # lies in [L1, L2] or at L: bounded Brent on [L1, L]
    res = scipy.optimize.minimize_scalar(
        lambda x: -float(fin_temperature(sensor, [x])[0]), bounds=(pr.start, c.length),
        method="bounded", options={"xatol": 1e-12 * c.length})
    return SelfHeating(x=x, rise=fin_temperature(sensor, x), max_rise=max(-float(res.fun), tip),
                       mean_resistor_rise=mean, tip_rise=tip,
                       thermal_offset=float(br.gain * br.active_arms * br.bias / 4 * pr.tcr
                                            * mean),
                       power=br.active_arms * br.bias ** 2 / (4 * pr.resistance))
