"""Hertz's paraboloid: f = (4/3) E* sqrt(R) d^(3/2) (Hertz 1882; Johnson,
*Contact Mechanics*, 1985, section 4.2; docs/theory.md sections 8.3 and 13).

Valid for d << R. E* is the reduced modulus, 1/E* = (1 - nu_1^2)/E_1 +
(1 - nu_2^2)/E_2 (E* = E / (1 - nu^2) for a rigid tip).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .base import ContactLaw, LawInfo, positive_geometry

__all__ = ["Hertz", "INFO"]

INFO = LawInfo(key="hertz", parameter="reduced_modulus", unit="Pa", geometry=("tip_radius",),
               geometry_units=("m",), code=2,
               description="Hertz paraboloid, f = (4/3) E* sqrt(R) d^1.5")


@dataclass(frozen=True)
class Hertz(ContactLaw):
    """g(d) = (4/3) sqrt(R) d^1.5; M = E* [Pa].

    Parameters
    ----------
    tip_radius : float
        R [m].
    """

    tip_radius: float  # R [m]

    info = INFO

    def __post_init__(self):
        object.__setattr__(self, "tip_radius",
                           positive_geometry("hertz", "tip_radius", self.tip_radius, "m"))

    def coefficient(self, modulus: float) -> float:
        """(4/3) E* sqrt(R) [N/m^1.5]."""
        return 4.0 / 3.0 * modulus * math.sqrt(self.tip_radius)

    def power(self):
        return 4.0 / 3.0 * math.sqrt(self.tip_radius), 1.5

    def shape(self, d):
        dd = np.maximum(d, 0.0)
        g = np.sqrt(dd)
        g *= dd  # d^1.5 without pow, in place: the profile calls this on large blocks
        g *= 4.0 / 3.0 * math.sqrt(self.tip_radius)
        return g

    def slope(self, d):
        return 2.0 * math.sqrt(self.tip_radius) * np.sqrt(np.maximum(d, 0.0))
