"""The rigid cone of half-angle alpha: f = (2 / pi) E* tan(alpha) d^2
(Sneddon, Int. J. Eng. Sci. 3, 47, 1965, section 6; docs/theory.md section 13)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .base import ContactLaw, LawInfo, positive_geometry

__all__ = ["Cone", "INFO"]

INFO = LawInfo(key="cone", parameter="reduced_modulus", unit="Pa", geometry=("half_angle",),
               geometry_units=("rad",), description="rigid cone, f = (2/pi) E* tan(alpha) d^2")


@dataclass(frozen=True)
class Cone(ContactLaw):
    """Parameters
    ----------
    half_angle : float
        alpha [rad], between the axis and the cone's surface.
    """

    half_angle: float  # alpha [rad]

    info = INFO

    def __post_init__(self):
        object.__setattr__(self, "half_angle", positive_geometry(
            "cone", "half_angle", self.half_angle, "rad", upper=math.pi / 2))

    def power(self):
        return 2.0 / math.pi * math.tan(self.half_angle), 2.0

    def shape(self, d):
        return 2.0 / math.pi * math.tan(self.half_angle) * np.maximum(d, 0.0) ** 2

    def slope(self, d):
        return 4.0 / math.pi * math.tan(self.half_angle) * np.maximum(d, 0.0)
