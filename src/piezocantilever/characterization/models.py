"""Contact laws of a tip pressed into a sample (docs/theory.md section 13).

Every law gives the force on the tip as f = M g(d) for an indentation
d = x - x0 > 0 (no force for d <= 0), with M the law's one modulus-like
parameter (a stiffness k_s [N/m] or the reduced modulus E* [Pa]) and g a
known shape. Being linear in M, every law fits by variable projection:
for a trial contact point x0 the modulus and the baseline terms are a
linear least-squares problem (:mod:`~piezocantilever.characterization.fit`).

The reduced modulus of a rigid tip on an isotropic, linear elastic
half-space is E* = E / (1 - nu^2) (Johnson, *Contact Mechanics*, 1985,
section 4.2); E follows from E* once Poisson's ratio nu is given.

The Kelvin-Voigt law f = k_s d + c_s d' needs the rate as well and is
identified from dynamic protocols by the state-variable filter method
(:func:`~piezocantilever.characterization.dynamic.identify_kelvin_voigt`), not here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["ContactLaw", "Spring", "Hertz", "SneddonSphere", "Cone", "Pyramid",
           "make_law", "LAW_NAMES", "MODEL_NAMES"]

LAW_NAMES = ("spring", "hertz", "sneddon-sphere", "cone", "pyramid")
MODEL_NAMES = ("spring", "kelvin-voigt") + LAW_NAMES[1:]


class ContactLaw:
    """A law f = M g(d), d = x - x0 (module docstring).

    Subclasses are frozen dataclasses holding the tip geometry.
    """

    name: str = "law"
    parameter: str = "reduced_modulus"  # the key of M in results
    unit: str = "Pa"  # the SI unit of M

    def shape(self, d: np.ndarray) -> np.ndarray:
        """g(d) [N per unit of M], zero for d <= 0; shape of ``d``."""
        raise NotImplementedError

    def slope(self, d: np.ndarray) -> np.ndarray:
        """dg/dd, zero for d <= 0; shape of ``d``."""
        raise NotImplementedError

    def force(self, d, modulus: float) -> np.ndarray:
        """f = M g(d) [N] for indentations ``d`` [m]."""
        return modulus * self.shape(np.asarray(d, float))

    def geometry(self) -> dict:
        """The tip geometry, SI (for reports)."""
        return {}


@dataclass(frozen=True)
class Spring(ContactLaw):
    """Linear spring: f = k_s d (docs/theory.md section 13)."""

    name = "spring"
    parameter = "stiffness"
    unit = "N/m"

    def shape(self, d):
        return np.maximum(d, 0.0)

    def slope(self, d):
        return (d > 0).astype(float)


@dataclass(frozen=True)
class Hertz(ContactLaw):
    """Hertz paraboloid: f = (4/3) E* sqrt(R) d^(3/2).

    Valid for d << R (Hertz 1882; Johnson, *Contact Mechanics*, 1985,
    section 4.2; docs/theory.md section 13).

    Parameters
    ----------
    tip_radius : float
        R [m].
    """

    tip_radius: float  # R [m]

    name = "hertz"

    def shape(self, d):
        dd = np.maximum(d, 0.0)
        return 4.0 / 3.0 * math.sqrt(self.tip_radius) * (dd * np.sqrt(dd))  # d^1.5, faster

    def slope(self, d):
        return 2.0 * math.sqrt(self.tip_radius) * np.sqrt(np.maximum(d, 0.0))

    def geometry(self):
        return {"tip_radius": self.tip_radius}


@dataclass(frozen=True)
class SneddonSphere(ContactLaw):
    """Sneddon's exact rigid sphere on a half-space, for indentations not
    small against R.

    With a the contact radius (Sneddon, Int. J. Eng. Sci. 3, 47, 1965, section 6;
    docs/theory.md section 13)

        d = (a / 2) ln((R + a) / (R - a)),
        f = (E* / 2) [(R^2 + a^2) ln((R + a) / (R - a)) - 2 a R].

    With s = artanh(a / R): d = R tanh(s) s and f = E* [(R^2 + a^2) s - a R];
    d(s) is solved by Newton's method (monotonic, a few iterations).
    The contact stiffness is df/dd = 2 a E*. For d << R it tends to Hertz.

    Parameters
    ----------
    tip_radius : float
        R [m].
    """

    tip_radius: float  # R [m]

    name = "sneddon-sphere"

    def _contact_radius(self, d):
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
        a, s = self._contact_radius(d)
        return np.where(np.asarray(d) > 0, (R ** 2 + a ** 2) * s - a * R, 0.0)

    def slope(self, d):
        a, _ = self._contact_radius(d)
        return np.where(np.asarray(d) > 0, 2.0 * a, 0.0)

    def geometry(self):
        return {"tip_radius": self.tip_radius}


@dataclass(frozen=True)
class Cone(ContactLaw):
    """Rigid cone of half-angle alpha: f = (2 / pi) E* tan(alpha) d^2
    (Sneddon, Int. J. Eng. Sci. 3, 47, 1965, section 6; docs/theory.md section 13).

    Parameters
    ----------
    half_angle : float
        alpha [rad], between the axis and the cone's surface.
    """

    half_angle: float  # alpha [rad]

    name = "cone"

    def shape(self, d):
        return 2.0 / math.pi * math.tan(self.half_angle) * np.maximum(d, 0.0) ** 2

    def slope(self, d):
        return 4.0 / math.pi * math.tan(self.half_angle) * np.maximum(d, 0.0)

    def geometry(self):
        return {"half_angle": self.half_angle}


@dataclass(frozen=True)
class Pyramid(ContactLaw):
    """Rigid regular four-sided pyramid: f = 0.7453 E* tan(alpha) d^2, alpha
    the half-angle between the axis and a face.

    The constant is Bilodeau's approximate solution of the regular pyramid
    punch (Bilodeau, J. Appl. Mech. 59, 519, 1992; docs/theory.md section
    13.2), 1.4906 / 2, the value AtomicJ's pyramid model uses (Hermanowicz
    et al., Rev. Sci. Instrum. 85, 063703, 2014). Rico et al. (Phys. Rev. E
    72, 021914, 2005) use 1 / sqrt(2) = 0.7071 for the same tip, which gives
    a modulus 5.4 % higher from the same curve; the cone of the same
    cross-sectional area gives (2 / pi)(2 / sqrt(pi)) = 0.7183, and King's
    correction of flat punches of square section to the circular one
    (factor 1.012; Int. J. Solids Struct. 23, 1657, 1987) 0.727, between
    the two. The choice is a scale error of the reported modulus, not a
    statistical one; it is not included in the uncertainties.

    Parameters
    ----------
    half_angle : float
        alpha [rad], face to axis.
    """

    half_angle: float  # alpha [rad]

    name = "pyramid"
    coefficient = 0.7453  # Bilodeau (1992), 1.4906 / 2

    def shape(self, d):
        return self.coefficient * math.tan(self.half_angle) * np.maximum(d, 0.0) ** 2

    def slope(self, d):
        return 2.0 * self.coefficient * math.tan(self.half_angle) * np.maximum(d, 0.0)

    def geometry(self):
        return {"half_angle": self.half_angle}


def make_law(model: str, *, tip_radius: float | None = None,
             half_angle: float | None = None) -> ContactLaw:
    """The contact law named ``model`` with its tip geometry.

    Raises
    ------
    IdentificationError
        Unknown model, or a geometry it needs missing or not positive.
    """
    from .errors import IdentificationError

    def need(value, what, unit, upper=None):
        if value is None:
            raise IdentificationError(f"the {model} model needs the {what} (--{what.split()[0]}"
                                      f"-{what.split()[1]} in {unit})")
        v = float(value)
        if not math.isfinite(v) or v <= 0 or (upper is not None and v >= upper):
            lim = f" and below {upper:g}" if upper is not None else ""
            raise IdentificationError(f"{what} = {value!r} {unit} must be positive{lim}")
        return v

    if model == "spring":
        return Spring()
    if model in ("hertz", "sneddon-sphere"):
        R = need(tip_radius, "tip radius", "m")
        return Hertz(R) if model == "hertz" else SneddonSphere(R)
    if model in ("cone", "pyramid"):
        a = need(half_angle, "half angle", "rad", upper=math.pi / 2)
        return Cone(a) if model == "cone" else Pyramid(a)
    raise IdentificationError(f"model = {model!r} must be one of {list(MODEL_NAMES)}")
