"""The piezoresistive readout, strain over the resistor to bridge voltage
V_o = C_pz Y with Y = w'(L2) - w'(L1) (paper eqs. 6-7, docs/theory.md
section 4: the signed offset z, the narrow and plate stress states, the
bridge of n active arms). Each function takes a :class:`~piezocantilever.Sensor`
or a :class:`~piezocantilever.parameters.SensorArrays` (design sweeps:
results of shape (n_designs,)).
"""

from __future__ import annotations

from ..beam.static import slope_difference_per_force
from ..parameters import Sensor, SensorArrays

__all__ = ["gauge_factor", "static_sensitivity", "voltage_per_slope", "voltage_per_strain"]


def gauge_factor(sensor: Sensor | SensorArrays):
    """(dR/R) / eps_bar: the effective gauge factor of the resistor [-]."""
    pr, mat = sensor.piezoresistor, sensor.material
    E, nu = mat.youngs_modulus, mat.poisson_ratio
    if pr.stress_state == "narrow":
        sl, st = E, 0.0
    else:
        sl, st = E / (1 - nu ** 2), nu * E / (1 - nu ** 2)
    geometric = (1 + 2 * nu) if pr.geometric_term else 0.0
    return geometric + pr.pi_longitudinal * sl + pr.pi_transverse * st


def voltage_per_strain(sensor: Sensor | SensorArrays):
    """V_o per unit mean strain over the resistor [V]."""
    br = sensor.bridge
    return br.gain * br.active_arms * br.bias / 4.0 * gauge_factor(sensor)


def voltage_per_slope(sensor: Sensor | SensorArrays):
    """C_pz: V_o per unit slope difference Y = w'(L2) - w'(L1) [V]."""
    return voltage_per_strain(sensor) * sensor.offset / sensor.piezoresistor.length


def static_sensitivity(sensor: Sensor | SensorArrays):
    """The exact static sensitivity G_f(0) = C_pz D2 [V/N] (docs/theory.md sections 3-4).

    V_o per newton of constant tip force from the Euler-Bernoulli static
    solution, D2 = g'(L2) - g'(L1): the infinite-mode value, which the
    static-correction DPM-n reproduces for every n.

    Examples
    --------
    >>> from piezocantilever import presets
    >>> round(float(static_sensitivity(presets.prc400())), 1)
    1183.1
    """
    return voltage_per_slope(sensor) * slope_difference_per_force(sensor)
