"""The search for the contact point (docs/theory.md sections 13.3, 13.6 and 13.11).

For a trial contact point x0 the law's scale M and the offset b0 follow from
weighted linear least squares (variable projection), so the profile over x0
is a set of sums per trial
(:meth:`~piezocantilever.characterization.problem.TipProblem.profile`),
searched on a grid and refined (:func:`profile_fit`; docs/theory.md section
13.11). The contact-point weighting is iterated with the weights held
(:func:`weighted_fit`, docs/theory.md section 13.4).
"""

from __future__ import annotations

import math

import numpy as np

from .baseline import contact_estimate, line_fit
from .problem import TipProblem, contact_weights

__all__ = ["profile_fit", "weighted_fit", "first_contact", "rise_index", "law_over_line"]

_GRID = 200
_PASSES = 6


def profile_fit(prob: TipProblem, lo: float, hi: float, *, n_grid: int = _GRID
                 ) -> tuple[np.ndarray, bool]:
    """The profile's least over x0 in [lo, hi] by the grid, its refinements
    and the parabola's vertex (docs/theory.md section 13.11); (p, at a
    bound). A power law runs these steps compiled (:meth:`TipProblem.least`)."""
    compiled = prob.least(lo, hi, n_grid)
    if compiled is not None:
        return compiled
    grid = np.linspace(lo, hi, n_grid)
    sse, coef = prob.profile(grid)
    for _ in range(2):
        j = int(np.argmin(sse))
        a_, b_ = grid[max(j - 1, 0)], grid[min(j + 1, grid.size - 1)]
        if not b_ > a_:
            break
        fine = np.linspace(a_, b_, 17)
        s2, c2 = prob.profile(fine)
        grid, sse, coef = (np.concatenate(pair) for pair in ((grid, fine), (sse, s2), (coef, c2)))
        order = np.argsort(grid)
        grid, sse, coef = grid[order], sse[order], coef[order]
    j = int(np.argmin(sse))
    x0 = float(grid[j])
    if 0 < j < grid.size - 1:
        # the parabola's vertex through the best and its neighbours
        x1, x2, x3 = grid[j - 1:j + 2]
        y1, y2, y3 = sse[j - 1:j + 2]
        den = (x1 - x2) * (x1 - x3) * (x2 - x3)
        A = (x3 * (y2 - y1) + x2 * (y1 - y3) + x1 * (y3 - y2)) / den if den else 0.0
        if A > 0:
            B = (x3 ** 2 * (y1 - y2) + x2 ** 2 * (y3 - y1) + x1 ** 2 * (y2 - y3)) / den
            xv = float(np.clip(-B / (2 * A), x1, x3))
            sv, cv = prob.profile(xv)
            if sv[0] <= sse[j]:
                x0, coef = xv, cv[[-1]]
                j = -1
    c = coef[j]
    p = np.concatenate([[c[0], x0], c[1:]])
    edge = 1e-6 * (hi - lo)
    return p, bool(x0 <= lo + edge or x0 >= hi - edge or not p[0] > 0)


def weighted_fit(prob: TipProblem, x0: float, width_of, lo: float, hi: float
                 ) -> tuple[np.ndarray, bool, float]:
    """The fit with the contact-point weights held at the previous pass's x0
    (docs/theory.md section 13.4), from the contact estimate ``x0``; ``width_of(depth)``
    gives delta_w for a fit reaching ``depth`` [m]. (p, at a bound, delta_w);
    the first pass searches the whole range, the others near the last x0."""
    x_max = float(np.max(prob.x))
    width = width_of(x_max - x0)
    prob.w = contact_weights(prob.x, x0, width)
    p, at_bound = profile_fit(prob, lo, hi)
    for _ in range(_PASSES):
        width = width_of(x_max - p[1])
        prob.w = contact_weights(prob.x, float(p[1]), width)
        span = 4.0 * width
        q, at_bound = profile_fit(prob, max(lo, p[1] - span), min(hi, p[1] + span), n_grid=24)
        moved = abs(q[1] - p[1])
        p = q
        if moved <= 1e-3 * width:
            break
    edge = 1e-6 * (hi - lo)
    return p, bool(p[1] <= lo + edge or p[1] >= hi - edge or not p[0] > 0), width


def rise_index(fc: np.ndarray, c: int) -> int:
    """The first index at or after ``c`` from which the force ``fc`` (less its
    offset) stays above half its greatest value to the deepest point."""
    above = fc > 0.5 * float(np.max(fc))
    below = np.flatnonzero(~above)
    i = int(below[-1]) + 1 if below.size else 0
    return int(min(max(i, c), fc.size - 1))


def first_contact(law, method: str, f, a, sigma, stiffness) -> int | None:
    """Index of the first contact estimate on the segment, or None.

    ``threshold``: :func:`~piezocantilever.characterization.baseline.contact_estimate`;
    ``piecewise``: the trial contact point of least squared residual of the
    law with an offset and a slope in the advance over a grid of 100 trials.
    """
    c = contact_estimate(f, a, sigma, stiffness=stiffness)
    if c is None or method == "threshold":
        return c
    x = a - (f - np.median(f[:max(3, c // 2)])) / stiffness
    grid = np.linspace(float(np.min(x)), float(x[-1]), 102)[1:-1]
    G = law.shape(x[None, :] - grid[:, None])
    X = np.column_stack([np.ones_like(a), a - a[0]])
    best = None
    for j in range(grid.size):
        A = np.column_stack([G[j], X])
        coef, *_ = np.linalg.lstsq(A, f, rcond=None)
        if coef[0] <= 0:
            continue
        r = f - A @ coef
        s = float(r @ r)
        if best is None or s < best[0]:
            best = (s, grid[j])
    if best is None:
        return c
    return int(np.argmin(np.abs(x - best[1])))


def law_over_line(law, x: np.ndarray, f: np.ndarray, a: np.ndarray, k: float,
                  sigma: float) -> float:
    """How much better the law fits than a straight baseline, in noise
    variances (docs/theory.md section 13.11, *Law against line*)."""
    if not sigma > 0:
        return math.inf
    u = a - a.mean()
    slope, intercept = line_fit(u, f)
    if abs(slope) > 0.1 * k:
        slope = math.copysign(0.1 * k, slope)
        intercept = float(np.mean(f - slope * u))
    r = f - (intercept + slope * u)
    flat = TipProblem(law, x, f, True)
    grid = np.linspace(float(np.min(x)), float(np.max(x)), _GRID // 4)
    return (float(r @ r) - float(np.min(flat.profile(grid)[0]))) / sigma / sigma
