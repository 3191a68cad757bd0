"""When the data determine a modulus, and the quality flags of one that is
reported (docs/theory.md section 13.6).

:func:`verdict` applies the rules of section 13.6 (``MIN_CONTACT`` samples
in contact, a rise of ``RISE_LEVELS`` noise levels, a relative standard
error of at most ``MAX_RELATIVE_SD``) and gives the first one a fit breaks
as the reason it is refused. The noise level is the segment's robust one
(:func:`~piezocantilever.characterization.baseline.noise_level`), at least
``NOISE_FLOOR`` of the segment's force span and of its largest force (and
1e-30 N): a record with no noise is judged at the resolution of its numbers.
"""

from __future__ import annotations

import math

import numpy as np

from .baseline import end_rise
from .search import law_over_line

__all__ = ["verdict", "flags_of", "hysteresis", "MIN_CONTACT", "FEW_CONTACT",
           "RISE_LEVELS", "MAX_RELATIVE_SD", "NOISE_FLOOR", "score"]

MIN_CONTACT = 10
FEW_CONTACT = 50
RISE_LEVELS = 5.0
MAX_RELATIVE_SD = 0.2
NOISE_FLOOR = 1e-9
HAUSMAN_Z = 3.0  # the weighting test's threshold [standard errors]
_LIGHT = ("hysteresis", "deep_indentation", "weighting_dependent", "weighting_spans_contact")


def verdict(*, law, M: float, sd_M: float, d: np.ndarray, f: np.ndarray,
            x: np.ndarray, a: np.ndarray, fc: np.ndarray, k: float, sigma: float,
            n_contact: int) -> tuple[str, str] | None:
    """(flag, reason) of the first rule (docs/theory.md section 13.6) the fit breaks, or None.

    ``d``, ``f``, ``x`` and ``a`` are the fitted points' indentations, forces,
    tip positions and advances; ``fc`` the segment's force less the fitted
    offset, far to deepest.
    """
    if n_contact < MIN_CONTACT:
        return "too_few_contact_points", (f"too few points in contact: {n_contact} in the fit "
                                          f"range (at least {MIN_CONTACT} needed)")
    if not M > 0:
        return "no_contact", "no contact reached: the fitted modulus is zero"
    rise = end_rise(fc, sigma)
    if rise < RISE_LEVELS:
        return "no_contact", (f"no contact reached: the deepest samples rise {rise:.3g} "
                              f"standard errors above the fitted baseline, fewer than "
                              f"{RISE_LEVELS:g}")
    gain = law_over_line(law, x, f, a, k, sigma)
    if gain < RISE_LEVELS ** 2:
        return "no_contact", (f"no contact reached: a straight baseline explains the force as "
                              f"well as the law (the law lowers the squared residuals by "
                              f"{gain:.3g} noise variances, fewer than {RISE_LEVELS ** 2:g})")
    f_law = M * law.shape(d)
    levels = float(np.max(f_law)) / sigma
    n_above = int(np.sum(f_law >= sigma))
    if levels < RISE_LEVELS or n_above < MIN_CONTACT:
        return "not_determined", (
            f"modulus not determined: the fitted contact rises {levels:.3g} noise levels "
            f"({sigma:.3g} N) above the baseline, with {n_above} samples at one level or more "
            f"(at least {RISE_LEVELS:g} levels and {MIN_CONTACT} samples needed)")
    rel = sd_M / M if math.isfinite(sd_M) else math.inf
    if not rel <= MAX_RELATIVE_SD:
        return "not_determined", (f"modulus not determined: its relative standard error is "
                                  f"{rel:.3g} (at most {MAX_RELATIVE_SD:g})")
    return None


def flags_of(*, quality: dict, sigma: float, at_bound: bool, n_contact: int, rho1: float,
             n_fit: int, deep: bool, weighting_z: float, depth: float, width: float,
             baseline: tuple | None) -> list:
    """The quality flags of a reported fit (docs/theory.md section 13.6);
    ``baseline`` = (spread, tilt) [N] of the part out of contact, or None."""
    checks = (
        ("short_baseline", baseline is None),
        ("baseline_not_flat", baseline is not None
         and (baseline[0] > 2 * sigma or baseline[1] > RISE_LEVELS * sigma)),
        ("fit_at_bound", at_bound),
        ("too_few_contact_points", n_contact < FEW_CONTACT),
        ("residual_structure", rho1 > 2.0 / math.sqrt(max(n_fit, 1))
         and quality["residual_rms_n"] > 2 * sigma),
        ("deep_indentation", deep),
        ("weighting_dependent", weighting_z > HAUSMAN_Z),
        ("weighting_spans_contact", width > 0 and depth < 3.0 * width))
    return [name for name, hit in checks if hit]


def score(flags) -> float:
    """1 less 0.25 per flag (0.1 for the light ones), at least 0."""
    return max(0.0, 1.0 - sum(0.1 if f in _LIGHT else 0.25 for f in flags))


def hysteresis(d: np.ndarray, f: np.ndarray, law, M: float, d_max: float) -> float | None:
    """|work(approach) - work(retract)| / work(approach) over 0 < d < d_max,
    from the fitted approach law and the retract's indentations ``d`` and
    forces ``f`` (baseline removed), or None."""
    m = (d > 0) & (d < d_max)
    if m.sum() < 10 or d_max <= 0:
        return None
    order = np.argsort(d[m])
    dd, fr = d[m][order], f[m][order]
    w_app = float(M * np.trapezoid(law.shape(dd), dd))
    if w_app <= 0:
        return None
    return abs(w_app - float(np.trapezoid(fr, dd))) / w_app
