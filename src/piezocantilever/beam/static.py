"""Exact static deflections of the clamped-free beam (docs/theory.md sections 3 and 9).

These are the closed-form Euler-Bernoulli solutions the assumed-modes models
are checked against and from which their static corrections are built. Each
takes a :class:`~piezocantilever.Sensor` or, for design sweeps, a
:class:`~piezocantilever.parameters.SensorArrays` (then every result is an
array of shape (n_designs,)).
"""

from __future__ import annotations

import numpy as np

from ..parameters import Sensor, SensorArrays

__all__ = ["tip_load_shape", "tip_load_slope", "uniform_load_slope",
           "uniform_load_deflection", "slope_difference_per_force",
           "slope_difference_per_base_acceleration", "tip_deflection_per_base_acceleration"]


def tip_load_shape(sensor: Sensor | SensorArrays, x: np.ndarray | float) -> np.ndarray:
    """g(x) = x^2 (3L - x) / (6 EI): deflection per unit tip force [m/N]."""
    L, x = sensor.cantilever.length, np.asarray(x, dtype=float)
    return x ** 2 * (3 * L - x) / (6 * sensor.bending_stiffness)


def tip_load_slope(sensor: Sensor, x: np.ndarray | float) -> np.ndarray:
    """g'(x) = x (2L - x) / (2 EI): slope per unit tip force [1/N]."""
    L, x = sensor.cantilever.length, np.asarray(x, dtype=float)
    return x * (2 * L - x) / (2 * sensor.bending_stiffness)


def uniform_load_slope(sensor: Sensor, x: np.ndarray | float) -> np.ndarray:
    """Slope per unit uniform load, x (3L^2 - 3Lx + x^2) / (6 EI) [m/N]."""
    L, x = sensor.cantilever.length, np.asarray(x, dtype=float)
    return x * (3 * L ** 2 - 3 * L * x + x ** 2) / (6 * sensor.bending_stiffness)


def uniform_load_deflection(sensor: Sensor, x: np.ndarray | float) -> np.ndarray:
    """Deflection per unit uniform load, x^2 (6L^2 - 4Lx + x^2) / (24 EI) [m^2/N]."""
    L, x = sensor.cantilever.length, np.asarray(x, dtype=float)
    return x ** 2 * (6 * L ** 2 - 4 * L * x + x ** 2) / (24 * sensor.bending_stiffness)


def slope_difference_per_force(sensor: Sensor) -> float:
    """D2 = g'(L2) - g'(L1), the paper's eq. 12 [1/N]."""
    pr = sensor.piezoresistor
    return tip_load_slope(sensor, pr.end) - tip_load_slope(sensor, pr.start)


def slope_difference_per_base_acceleration(sensor: Sensor) -> float:
    """Static Y per unit base acceleration S'' [s^2/m].

    A unit S'' loads the beam with -m per length and the tip with -m_t
    (d'Alembert), docs/theory.md section 3.
    """
    pr = sensor.piezoresistor
    m, mt = sensor.mass_per_length, sensor.cantilever.tip_mass
    uni = uniform_load_slope(sensor, pr.end) - uniform_load_slope(sensor, pr.start)
    return -m * uni - mt * slope_difference_per_force(sensor)


def tip_deflection_per_base_acceleration(sensor: Sensor) -> float:
    """Static w_L per unit S'': -(m L^4 / (8 EI) + m_t L^3 / (3 EI)) [s^2]."""
    L = sensor.cantilever.length
    EI = sensor.bending_stiffness
    return -(sensor.mass_per_length * L ** 4 / (8 * EI)
             + sensor.cantilever.tip_mass * L ** 3 / (3 * EI))
