"""Sneddon's exact rigid sphere on a half-space, for indentations not small
against R (Sneddon, Int. J. Eng. Sci. 3, 47, 1965, section 6; docs/theory.md
section 13).

With a the contact radius,

    d = (a / 2) ln((R + a) / (R - a)),
    f = (E* / 2) [(R^2 + a^2) ln((R + a) / (R - a)) - 2 a R].

With s = artanh(a / R): d = R tanh(s) s and f = E* [(R^2 + a^2) s - a R];
d(s) is solved by Newton's method (monotonic, a few iterations). The
contact stiffness is df/dd = 2 a E*. For d << R it tends to Hertz.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .base import ContactLaw, LawInfo, positive_geometry

__all__ = ["SneddonSphere", "INFO"]

INFO = LawInfo(key="sneddon-sphere", parameter="reduced_modulus", unit="Pa",
               geometry=("tip_radius",), geometry_units=("m",),
               description="Sneddon's rigid sphere (exact), df/dd = 2 a E*")


@dataclass(frozen=True)
class SneddonSphere(ContactLaw):
    """Parameters
    ----------
    tip_radius : float
        R [m].
    """

    tip_radius: float  # R [m]

    info = INFO

    def __post_init__(self):
        object.__setattr__(self, "tip_radius", positive_geometry(
            "sneddon-sphere", "tip_radius", self.tip_radius, "m"))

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
