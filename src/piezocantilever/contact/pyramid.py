"""The rigid regular four-sided pyramid: f = 0.7453 E* tan(alpha) d^2, alpha
the half-angle between the axis and a face (docs/theory.md section 13.2).

The constant is Bilodeau's approximate solution of the regular pyramid
punch (Bilodeau, J. Appl. Mech. 59, 519, 1992), 1.4906 / 2, the value
AtomicJ's pyramid model uses (Hermanowicz et al., Rev. Sci. Instrum. 85,
063703, 2014). Rico et al. (Phys. Rev. E 72, 021914, 2005) use
1 / sqrt(2) = 0.7071 for the same tip, which gives a modulus 5.4 % higher
from the same curve; the cone of the same cross-sectional area gives
(2 / pi)(2 / sqrt(pi)) = 0.7183, and King's correction of flat punches of
square section to the circular one (factor 1.012; Int. J. Solids Struct.
23, 1657, 1987) 0.727, between the two. The choice is a scale error of the
reported modulus, not a statistical one; it is not included in the
uncertainties.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .base import ContactLaw, LawInfo, positive_geometry

__all__ = ["Pyramid", "INFO", "COEFFICIENT"]

COEFFICIENT = 0.7453  # Bilodeau (1992), 1.4906 / 2
INFO = LawInfo(key="pyramid", parameter="reduced_modulus", unit="Pa", geometry=("half_angle",),
               geometry_units=("rad",),
               description="rigid four-sided pyramid, f = 0.7453 E* tan(alpha) d^2")


@dataclass(frozen=True)
class Pyramid(ContactLaw):
    """Parameters
    ----------
    half_angle : float
        alpha [rad], face to axis.
    """

    half_angle: float  # alpha [rad]

    info = INFO
    coefficient = COEFFICIENT

    def __post_init__(self):
        object.__setattr__(self, "half_angle", positive_geometry(
            "pyramid", "half_angle", self.half_angle, "rad", upper=math.pi / 2))

    def power(self):
        return COEFFICIENT * math.tan(self.half_angle), 2.0

    def shape(self, d):
        return COEFFICIENT * math.tan(self.half_angle) * np.maximum(d, 0.0) ** 2

    def slope(self, d):
        return 2.0 * COEFFICIENT * math.tan(self.half_angle) * np.maximum(d, 0.0)
