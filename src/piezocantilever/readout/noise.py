"""Noise of the piezoresistive readout.

Johnson noise of the bridge: a Wheatstone bridge of four equal arms R seen
from its output is R/2 + R/2 = R, so its open-circuit voltage noise density
is sqrt(4 k_B T R) (Nyquist 1928), before the amplifier gain.
"""

from __future__ import annotations

import math

from ..parameters import ParameterError, Sensor

__all__ = ["BOLTZMANN", "bridge_johnson_density"]

BOLTZMANN = 1.380649e-23  # k_B [J/K], exact in the 2019 SI


def bridge_johnson_density(sensor: Sensor, *, temperature: float = 300.0) -> float:
    """Johnson voltage noise density at the amplifier output [V/sqrt(Hz)].

    ``G_a sqrt(4 k_B T R)`` with R the arm resistance (``piezoresistor.resistance``).
    For R = 800 ohm at 300 K, 3.64 nV/sqrt(Hz) (MODEL.md section 4).
    """
    if not math.isfinite(temperature) or temperature <= 0:
        raise ParameterError(f"temperature = {temperature!r} K must be positive and finite")
    R = sensor.piezoresistor.resistance
    return sensor.bridge.gain * math.sqrt(4 * BOLTZMANN * temperature * R)
