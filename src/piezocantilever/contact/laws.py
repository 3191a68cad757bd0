"""The contact laws f = M g(d) (docs/theory.md sections 8.3 and 13.2, where
they and their constants are discussed): ``Spring``, Hertz's paraboloid
(``Hertz``, d << R), Sneddon's exact rigid sphere (``SneddonSphere``, d(s)
with s = artanh(a / R) solved by Newton's method, df/dd = 2 a E*), the rigid
``Cone`` and the four-sided ``Pyramid`` (Bilodeau, J. Appl. Mech. 59, 519,
1992, the constant AtomicJ uses; others in use give a scale error of the
modulus, not in the uncertainties), and the Kelvin-Voigt solid
(:func:`kelvin_voigt_force`: it needs the rate, so it is no law f = M g(d);
the loop solves it in closed form, characterization identifies it from
dynamic protocols).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .base import ContactLaw, LawInfo, PowerLaw

__all__ = ["Spring", "Hertz", "SneddonSphere", "Cone", "Pyramid", "PYRAMID_COEFFICIENT",
           "KELVIN_VOIGT_INFO", "kelvin_voigt_force"]

PYRAMID_COEFFICIENT = 0.7453  # Bilodeau (1992), 1.4906 / 2
_RADIUS = dict(geometry=("tip_radius",), geometry_units=("m",))
_ANGLE = dict(geometry=("half_angle",), geometry_units=("rad",))


@dataclass(frozen=True)
class Spring(PowerLaw):
    """f = k_s max(d, 0): M is the stiffness k_s [N/m], g(d) = d."""

    info = LawInfo(key="spring", parameter="stiffness", unit="N/m", code=0)

    def power(self):
        return 1.0, 1.0

    def shape(self, d):
        return np.maximum(d, 0.0)

    def slope(self, d):
        return (np.asarray(d) > 0).astype(float)


@dataclass(frozen=True)
class Hertz(PowerLaw):
    """g(d) = (4/3) sqrt(R) d^1.5 with the tip radius R [m]; M = E* [Pa]."""

    tip_radius: float  # R [m]

    info = LawInfo(key="hertz", parameter="reduced_modulus", unit="Pa", code=2, **_RADIUS)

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


@dataclass(frozen=True)
class SneddonSphere(ContactLaw):
    """Sneddon's sphere of tip radius R [m] (module docstring); not a power law."""

    tip_radius: float  # R [m]

    info = LawInfo(key="sneddon-sphere", parameter="reduced_modulus", unit="Pa", **_RADIUS)

    def contact_radius(self, d):
        """(a [m], s) at indentations ``d`` [m] (module docstring)."""
        R = self.tip_radius
        delta = np.maximum(np.asarray(d, float), 0.0) / R
        # s tanh(s) = delta; start from the small- and large-delta limits
        s = np.where(delta < 1.0, np.sqrt(delta), delta + 0.5)
        for _ in range(50):
            th = np.tanh(s)
            phi = s * th - delta
            dphi = th + s * (1.0 - th ** 2)
            step = np.divide(phi, dphi, out=np.zeros_like(phi), where=dphi > 0)
            s = np.maximum(s - step, 0.5 * s)
            if np.all(np.abs(phi) <= 1e-14 * np.maximum(delta, 1e-300)):
                break
        return R * np.tanh(s), s

    def shape(self, d):
        R = self.tip_radius
        a, s = self.contact_radius(d)
        return np.where(np.asarray(d) > 0, (R ** 2 + a ** 2) * s - a * R, 0.0)

    def slope(self, d):
        a, _ = self.contact_radius(d)
        return np.where(np.asarray(d) > 0, 2.0 * a, 0.0)


@dataclass(frozen=True)
class Cone(PowerLaw):
    """g(d) = (2 / pi) tan(alpha) d^2, alpha [rad] between the axis and the surface."""

    half_angle: float  # alpha [rad]

    info = LawInfo(key="cone", parameter="reduced_modulus", unit="Pa", **_ANGLE)

    def power(self):
        return 2.0 / math.pi * math.tan(self.half_angle), 2.0


@dataclass(frozen=True)
class Pyramid(PowerLaw):
    """g(d) = 0.7453 tan(alpha) d^2, alpha [rad] face to axis (module docstring)."""

    half_angle: float  # alpha [rad]

    info = LawInfo(key="pyramid", parameter="reduced_modulus", unit="Pa", **_ANGLE)

    def power(self):
        return PYRAMID_COEFFICIENT * math.tan(self.half_angle), 2.0


KELVIN_VOIGT_INFO = LawInfo(key="kelvin-voigt", parameter="stiffness", unit="N/m", code=1)


def kelvin_voigt_force(d, rate, stiffness: float, damping: float) -> np.ndarray:
    """f = max(k_s d + c_s d', 0) for d > 0, else 0 [N]: the clip lets the tip
    leave a surface that retracts faster than the dashpot follows (no adhesion)."""
    d = np.asarray(d, float)
    f = stiffness * d + damping * np.asarray(rate, float)
    return np.where(d > 0, np.maximum(f, 0.0), 0.0)
