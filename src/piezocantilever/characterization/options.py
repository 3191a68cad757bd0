"""How to identify a curve: the options of the fit (docs/theory.md section 13)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..contact import ContactLaw, make_law
from ..errors import IdentificationError, shown
from .baseline import BASELINES

__all__ = ["FitOptions", "parse_fit_range", "CONTACT_METHODS", "BASELINE_FITS", "BASELINES",
           "WEIGHT_FRACTION_OF_DEPTH"]

CONTACT_METHODS = ("threshold", "piecewise")
BASELINE_FITS = ("joint", "separate")
# the default contact-point weighting: this fraction of the fitted indentation
# depth (docs/theory.md section 13.6)
WEIGHT_FRACTION_OF_DEPTH = 0.1


@dataclass(frozen=True)
class FitOptions:
    """How to identify a curve.

    Attributes
    ----------
    model : str
        ``spring``, ``kelvin-voigt``, ``hertz``, ``sneddon-sphere``, ``cone``
        or ``pyramid``.
    tip_radius, half_angle : float, optional
        R [m] (hertz, sneddon-sphere); alpha [rad] (cone, pyramid).
    poisson : float, optional
        nu, to report E = E* (1 - nu^2).
    segment : {"approach", "retract"}
    fit_range : tuple of float, optional
        (lo, hi) [m] in indentation (:mod:`~piezocantilever.characterization.fit`);
        None: whole segment. An end may be None (open).
    absolute_range : bool
        ``fit_range`` in the tip position x instead of d = x - x0.
    contact : {"threshold", "piecewise"}
        The first contact estimate (the contact point is fitted in either case).
    baseline : {"drift", "slope", "offset", "none"}
        What of the non-contact force's trend is removed
        (:mod:`~piezocantilever.characterization.baseline`).
    baseline_fit : {"joint", "separate"}
        The offset fitted with the law, or fixed from the part out of contact.
    contact_weight : float, optional
        delta_w [m] of the contact-point weighting; None: a tenth of the
        fitted indentation depth for every law (docs/theory.md section
        13.6); 0: off.
    """

    model: str = "hertz"
    tip_radius: float | None = None
    half_angle: float | None = None
    poisson: float | None = None
    segment: str = "approach"
    fit_range: tuple | None = None
    absolute_range: bool = False
    contact: str = "threshold"
    baseline: str = "drift"
    baseline_fit: str = "joint"
    contact_weight: float | None = None

    def __post_init__(self):
        for name, allowed in (("segment", ("approach", "retract")),
                              ("contact", CONTACT_METHODS), ("baseline", BASELINES),
                              ("baseline_fit", BASELINE_FITS)):
            v = getattr(self, name)
            if v not in allowed:
                raise IdentificationError(f"{name} = {shown(v)} must be one of {list(allowed)}")
        if self.poisson is not None and not (-1.0 < float(self.poisson) <= 0.5):
            raise IdentificationError(f"poisson = {shown(self.poisson)} must lie in (-1, 0.5]")
        if self.fit_range is not None:
            lo, hi = self.fit_range
            if lo is not None and hi is not None and not lo < hi:
                raise IdentificationError(f"fit range {shown(lo)}:{shown(hi)} m must have "
                                          f"MIN < MAX")
        if self.contact_weight is not None:
            w = float(self.contact_weight)
            if not (math.isfinite(w) and w >= 0):
                raise IdentificationError(f"contact_weight = {shown(self.contact_weight)} m "
                                          "must be zero (off) or positive")
        if self.model != "kelvin-voigt":
            self.law()

    def law(self) -> ContactLaw:
        return make_law(self.model, error=IdentificationError, tip_radius=self.tip_radius,
                        half_angle=self.half_angle)

    def weight_width(self, depth: float) -> float:
        """delta_w [m] of the contact-point weighting (0: none) for a fit that
        reaches the indentation ``depth`` [m] (docs/theory.md section 13.6)."""
        if self.contact_weight is not None:
            return float(self.contact_weight)
        return WEIGHT_FRACTION_OF_DEPTH * max(float(depth), 0.0)


def parse_fit_range(text: str) -> tuple[tuple, bool]:
    """``"MIN:MAX"`` [m, or with units: ``"0:2um"``], ``"abs:MIN:MAX"`` for the
    tip position; either end may be empty. Returns ((lo, hi), absolute)."""
    from ..units import parse_quantity
    absolute = text.startswith("abs:")
    parts = (text[4:] if absolute else text).split(":")
    if len(parts) != 2:
        raise IdentificationError(f"--fit-range {shown(text)} must read MIN:MAX (or "
                                  f"abs:MIN:MAX), e.g. 0:2e-6 or -0.5um:1.5um")

    def end(p: str):
        try:
            return float(p) if p.strip() else None
        except ValueError:
            pass
        try:
            return parse_quantity(p.strip(), "m", where="--fit-range")
        except ValueError as exc:
            raise IdentificationError(str(exc)) from None
    vals = [end(p) for p in parts]
    if vals[0] is not None and vals[1] is not None and not vals[0] < vals[1]:
        raise IdentificationError(f"--fit-range {shown(text)}: MIN must be below MAX")
    return (vals[0], vals[1]), absolute
