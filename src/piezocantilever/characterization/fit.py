"""Identification of a contact law from one force curve (docs/theory.md section 13).

The measured force on a segment is modelled as

    f_i = T(t_i, a_i) + b0 + M g(x_i - x0),

with a the stage advance, x = a - w_L the tip position along the advance
(w_L the tip deflection, from the corrected force: w_L = (f - T - b0) / k, or
the dynamic model's or a measured deflection less (T + b0) / k), x0 the
contact point, M g the contact law (:mod:`~piezocantilever.characterization.models`), b0 the force offset
and T the baseline trend (:mod:`~piezocantilever.characterization.baseline`: the sensor's drift in time by
default, estimated from the parts of approach and retract out of contact).

Steps:

1. segments from the stage's turnaround (:mod:`~piezocantilever.characterization.segments`);
2. a first contact estimate (``threshold``, :func:`~piezocantilever.characterization.baseline.contact_estimate`,
   or ``piecewise``: the trial contact point of least squared residual of
   the law with an offset and a slope over a grid of 100 trials), which
   bounds the parts out of contact;
3. the trend T fitted to those parts and removed (fixed from here on);
4. the fit of (M, x0, b0): every law is linear in M and b0, so for a
   trial x0 those follow from (weighted) linear least squares (variable
   projection; Golub and Pereyra, SIAM J. Numer. Anal. 10, 413, 1973). The
   profile is evaluated on a grid of 200 trial contact points over the
   segment (its least is global, not the one nearest a starting guess),
   refined by a bounded scalar search, and all parameters are polished
   together by ``scipy.optimize.least_squares`` with M >= 0;
   ``--baseline-fit separate`` fixes b0 from the part out of contact instead;
5. unless the deflection is measured, the fit with the lever in series
   (below), started from step 4;
6. 1-sigma uncertainties from the covariance of the estimate (below).

The lever in series: where the tip deflection comes from the force
(w_L = f / k, or the dynamic model's response to the estimated force), the
force noise n reaches the tip position x too, as -n / k, and a fit of f
against x has noise in its abscissa. For a sample much stiffer than the
lever the indentation is a small difference of a and w_L, and that noise
is not small against it: the least-squares law then comes out flattened
(errors in variables; a 50 N/m spring probed by a 1.4 N/m lever loses 1 %
of its stiffness). The fit is therefore finished on the model of the two
springs in series, f = M g(d) with M g(d) + k d = k (u - x0) at each
sample's advance u (the measured advance less the dynamic part of the
deflection, which holds little noise): the force is predicted from the
advance, so only the fitted quantity carries the force noise. The residual
of point i is scaled by c_i = 1 + M g'(d_i) / k held at the estimate of
step 4, which to first order makes it the residual of the law in the tip
position: the points weigh as in the fit in x (what established AFM
analyses fit), without the bias. For a soft sample (M g' << k) the two
fits agree. The same fit with c_i = 1 (residuals in the force, equally
weighted, the weights of least variance for a force noise of one level) is
made too: when the law describes the data, both estimate the same M, and
the force-weighted one is reported; when they differ by more than three
standard errors of their difference (Hausman's test, Econometrica 46,
1251, 1978: var(difference) = var(tip-weighted) - var(force-weighted)),
the estimate depends on the weighting, i.e. the law does not hold over the
fitted range, and the tip-position weighting is kept, flagged
``weighting_dependent``. The test takes the variances as for independent
residuals: residuals correlated over many samples are what a misfit
leaves, and the inflation for them (below) would hide it.

Contact-point weighting: the residual of point i is weighted by
w_i = min(|x_i - x0| / delta_w, 1), which fades out the points within
delta_w of the contact point, where surface layers, roughness and the
uncertain contact point make any of the laws a poor description. It is the
weighting of the nanite package's fits (its ``weight_cp``: 1 um in its fit
function, 10 % of the tip radius in the PyJibe interface built on it),
applied with the contact point being fitted. The default delta_w is 10 % of
the tip radius for the spherical laws and 0 (no weighting) for the others;
``contact_weight`` sets it (0 switches it off). Weights that move with the
contact point add a term to the estimating equations whose mean is not
zero; the fit in series removes it by one Gauss-Newton step
(:func:`_series_fit`) where the fit reaches three widths into the sample.

Uncertainties: the covariance of the weighted least-squares estimate,
A^-1 J^T W^2 Sigma W^2 J A^-1 with A = J^T W^2 J, W the weights of the
force residuals (w_i c_i in the fit in series) and Sigma = s^2 I, s^2 the
weighted variance of the force residuals; it is multiplied by the
integrated autocorrelation time tau = 1 + 2 sum rho_k of the residuals
(initial positive sequence; Geyer, Stat. Sci. 7, 473, 1992) when their
lag-1 correlation is significant, so that correlated residuals do not
claim independent points. They include neither the cantilever's
calibration error nor the model error.

Fit range: by default the whole segment, from the baseline to the deepest
indentation, with no averaging or decimation; ``fit_range`` = (lo, hi) in
indentation d = x - x0 relative to the contact point (refitted three times,
as the contact point moves) or, with ``absolute``, in the tip position x.

Quality flags: ``no_contact`` (no contact estimate, a fitted modulus of
zero, the deepest samples less than five standard errors above the fitted
baseline, :func:`~piezocantilever.characterization.baseline.end_rise`, or a law that lowers the squared
residuals of a straight baseline by less than 25 noise variances,
:func:`_law_over_line`: failed),
``too_few_contact_points`` (fewer than 10 fitted points in contact: failed;
fewer than 50: flagged), ``baseline_not_flat`` (the non-contact residuals
spread more than twice the noise, or they tilt by more than 5 noise levels
over the part out of contact), ``fit_at_bound``, ``residual_structure``
(residuals correlated and twice the noise), ``hysteresis`` (the retract
force, at the same indentation, departs from the approach's by more than
20 % of the approach work), ``short_baseline`` (fewer than 10 points out
of contact), ``deep_indentation`` (Hertz beyond d = R / 10),
``weighting_dependent`` (above). The score is 1 less 0.25 for each flag
(``hysteresis``, ``deep_indentation`` and ``weighting_dependent`` 0.1),
at least 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
import scipy.ndimage
import scipy.optimize

from ..io.jsonio import to_jsonable
from ..results import Result
from .baseline import BASELINES, contact_estimate, end_rise, estimate_trend, noise_level
from .errors import IdentificationError
from .models import ContactLaw, Hertz, SneddonSphere, make_law
from .records import Curve
from .segments import Segments, split_segments

__all__ = ["FitOptions", "Identification", "identify_curve", "parse_fit_range",
           "CONTACT_METHODS", "BASELINES", "BASELINE_FITS"]

CONTACT_METHODS = ("threshold", "piecewise")
BASELINE_FITS = ("joint", "separate")
_NOISE_LEVELS = 5.0
_MIN_CONTACT = 10
_FEW_CONTACT = 50
_GRID = 200
_PROFILE_BLOCK = 16  # trials per block of the profile's sums (they stay in cache)
_WEIGHT_FRACTION_OF_RADIUS = 0.1
_HAUSMAN_Z = 3.0  # the weighting test's threshold [standard errors]
_DEBIAS_WIDTHS = 3.0  # the weights' bias is removed beyond this depth in delta_w


@dataclass(frozen=True)
class FitOptions:
    """How to identify a curve.

    Attributes
    ----------
    model : str
        ``spring``, ``kelvin-voigt``, ``hertz``, ``sneddon-sphere``, ``cone``
        or ``pyramid``.
    tip_radius : float, optional
        R [m] (hertz, sneddon-sphere).
    half_angle : float, optional
        alpha [rad] (cone, pyramid).
    poisson : float, optional
        nu, to report E = E* (1 - nu^2).
    segment : {"approach", "retract"}
    fit_range : tuple of float, optional
        (lo, hi) [m] in indentation (module docstring); None: whole segment.
        An end may be None (open).
    absolute_range : bool
        ``fit_range`` in the tip position x instead of d = x - x0.
    contact : {"threshold", "piecewise"}
        The first contact estimate (the contact point is fitted in either case).
    baseline : {"drift", "slope", "offset", "none"}
        What of the non-contact force's trend is removed (:mod:`~piezocantilever.characterization.baseline`).
    baseline_fit : {"joint", "separate"}
        The offset fitted with the law, or fixed from the part out of contact.
    contact_weight : float, optional
        delta_w [m] of the contact-point weighting (module docstring); None:
        10 % of R for hertz and sneddon-sphere, 0 for the others; 0: off.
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
                raise IdentificationError(f"{name} = {v!r} must be one of {list(allowed)}")
        if self.poisson is not None and not (-1.0 < float(self.poisson) <= 0.5):
            raise IdentificationError(f"poisson = {self.poisson!r} must lie in (-1, 0.5]")
        if self.fit_range is not None:
            lo, hi = self.fit_range
            if lo is not None and hi is not None and not lo < hi:
                raise IdentificationError(f"fit range {lo!r}:{hi!r} m must have MIN < MAX")
        if self.contact_weight is not None:
            w = float(self.contact_weight)
            if not (math.isfinite(w) and w >= 0):
                raise IdentificationError(f"contact_weight = {self.contact_weight!r} m must be "
                                          "zero (off) or positive")
        if self.model != "kelvin-voigt":
            make_law(self.model, tip_radius=self.tip_radius, half_angle=self.half_angle)

    def law(self) -> ContactLaw:
        return make_law(self.model, tip_radius=self.tip_radius, half_angle=self.half_angle)

    def weight_width(self) -> float:
        """delta_w [m] of the contact-point weighting (0: none)."""
        if self.contact_weight is not None:
            return float(self.contact_weight)
        law = self.law()
        if isinstance(law, (Hertz, SneddonSphere)):
            return _WEIGHT_FRACTION_OF_RADIUS * law.tip_radius
        return 0.0


def parse_fit_range(text: str) -> tuple[tuple, bool]:
    """``"MIN:MAX"`` [m, or with units: ``"0:2um"``], ``"abs:MIN:MAX"`` for the
    tip position; either end may be empty. Returns ((lo, hi), absolute)."""
    from ..units import parse_quantity
    absolute = text.startswith("abs:")
    body = text[4:] if absolute else text
    parts = body.split(":")
    if len(parts) != 2:
        raise IdentificationError(f"--fit-range {text!r} must read MIN:MAX (or abs:MIN:MAX), "
                                  f"e.g. 0:2e-6 or -0.5um:1.5um")
    vals = []
    for p in parts:
        p = p.strip()
        if not p:
            vals.append(None)
            continue
        try:
            vals.append(float(p))
        except ValueError:
            try:
                vals.append(parse_quantity(p, "m", where="--fit-range"))
            except ValueError as exc:
                raise IdentificationError(str(exc)) from None
    if vals[0] is not None and vals[1] is not None and not vals[0] < vals[1]:
        raise IdentificationError(f"--fit-range {text!r}: MIN must be below MAX")
    return (vals[0], vals[1]), absolute


@dataclass(frozen=True)
class Identification(Result):
    """One curve's identified law, or the reason it could not be identified.

    Attributes
    ----------
    model : str
    status : str
        ``"ok"`` or ``"failed: reason"``.
    segment : str
    values, uncertainties : dict of str -> float or None
        SI: ``reduced_modulus`` E* [Pa] and ``youngs_modulus`` E [Pa] (when
        nu is given), or ``stiffness`` [N/m] (and ``damping`` [N s/m]);
        ``contact_point`` x0 [m]; ``baseline_offset`` b0 [N],
        ``baseline_slope`` b1 [N/m].
    units : dict of str -> str
    quality : dict
        ``score`` in [0, 1], ``flags`` (list of str), and the figures behind them.
    fit_range_m : tuple of float
        Indentation range fitted (lo, hi) [m].
    n_points : int
        Points fitted.
    indentation, force, fitted, residuals : ndarray, shape (n_points,)
        The fitted points: d = x - x0 [m], force less baseline [N], the law's
        force [N], measured minus fitted [N].
    curve : dict of str -> ndarray
        The whole record for figures: ``indentation`` [m] and ``force`` [N]
        (baseline removed), ``baseline`` [N] and ``segment`` labels, each
        shape (n,).
    info : dict
        How it was done: route, force estimate, contact method, baseline,
        base sign, source, position.
    truth : dict
    notes : tuple of str
    """

    model: str
    status: str
    segment: str
    values: dict
    uncertainties: dict
    units: dict
    quality: dict
    fit_range_m: tuple
    n_points: int
    indentation: np.ndarray
    force: np.ndarray
    fitted: np.ndarray
    residuals: np.ndarray
    curve: dict = field(default_factory=dict)
    info: dict = field(default_factory=dict)
    truth: dict = field(default_factory=dict)
    notes: tuple = ()

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @property
    def source(self) -> str:
        return str(self.info.get("source", ""))

    def relative_errors(self) -> dict:
        """(identified - true) / true for each parameter with a true value."""
        return {k: (self.values[k] - v) / v for k, v in self.truth.items()
                if self.values.get(k) is not None and v}

    def title(self) -> str:
        if not self.ok:
            return f"{self.model}: {self.status}"
        parts = []
        for k in ("reduced_modulus", "youngs_modulus", "stiffness", "damping"):
            if self.values.get(k) is not None:
                u = self.uncertainties.get(k)
                parts.append(f"{k} {self.values[k]:.4g} +- {u:.2g} {self.units[k]}"
                             if u is not None else f"{k} {self.values[k]:.4g}")
        return f"{self.model}: " + ", ".join(parts)

    def to_dict(self) -> dict:
        """The JSON object of one curve (strict JSON: non-finite numbers become null;
        :func:`piezocantilever.io.document` adds the version)."""
        out = {"model": self.model, "status": self.status, "segment": self.segment,
               "values": self.values, "uncertainties": self.uncertainties,
               "units": dict(self.units), "quality": self.quality,
               "fit_range_m": list(self.fit_range_m), "n_points": int(self.n_points),
               "method": self.info, "notes": list(self.notes)}
        if self.source:
            out["source"] = self.source
        if self.truth:
            out["truth"] = self.truth
            out["relative_errors"] = self.relative_errors()
        return to_jsonable(out)

    def columns(self) -> dict:
        """The fitted points (fit.csv; the units in :meth:`column_units`)."""
        return {"indentation": self.indentation, "force": self.force, "fitted": self.fitted,
                "residual": self.residuals}

    def column_units(self) -> dict:
        return {"indentation": "m", "force": "N", "fitted": "N", "residual": "N"}

    def plot(self, **options):
        from ..plotting.characterization import plot_identification
        return plot_identification(self)


# ---------------------------------------------------------------------------
def _units(model: str, law: ContactLaw | None, poisson) -> dict:
    u = {"contact_point": "m", "baseline_offset": "N", "baseline_slope": "N/m"}
    if model == "kelvin-voigt":
        u.update(stiffness="N/m", damping="N s/m")
    elif law.parameter == "stiffness":
        u["stiffness"] = "N/m"
    else:
        u["reduced_modulus"] = "Pa"
        if poisson is not None:
            u["youngs_modulus"] = "Pa"
    return u


def _failed(opts: FitOptions, curve: Curve | None, reason: str, *, info=None,
            flags=(), notes=()) -> Identification:
    law = None if opts.model == "kelvin-voigt" else opts.law()
    units = _units(opts.model, law, opts.poisson)
    empty = np.zeros(0)
    return Identification(
        model=opts.model, status=f"failed: {reason}", segment=opts.segment,
        values={k: None for k in units}, uncertainties={k: None for k in units}, units=units,
        quality={"score": 0.0, "flags": list(flags)}, fit_range_m=(None, None), n_points=0,
        indentation=empty, force=empty, fitted=empty, residuals=empty,
        info=dict(info or {}, source=curve.source if curve else ""),
        notes=tuple(notes) + (tuple(curve.notes) if curve else ()))



# ---------------------------------------------------------------------------
def _deflection(curve: Curve, idx, f, base):
    """w_L [m] on the points ``idx``, force ``f`` [N] with baseline ``base`` [N] removed."""
    if curve.deflection is None:
        return (f - base) / curve.stiffness
    if curve.deflection_kind == "measured":
        return curve.deflection[idx]
    return curve.deflection[idx] - base / curve.stiffness


@dataclass
class _Problem:
    """The weighted least-squares problem of one segment (module docstring).

    ``offset``: whether b0 is a fitted parameter (else ``f`` has it removed).
    """

    law: ContactLaw
    x: np.ndarray
    f: np.ndarray
    offset: bool
    width: float  # delta_w [m]; 0: unweighted
    def weights(self, x0s) -> np.ndarray:
        """w (k, n) at the trial contact points ``x0s`` (k,)."""
        x0s = np.atleast_1d(np.asarray(x0s, float))
        if self.width <= 0:
            return np.ones((x0s.size, self.x.size))
        return np.minimum(np.abs(self.x[None, :] - x0s[:, None]) / self.width, 1.0)

    def profile(self, x0s):
        """(sse (k,), coef (k, 1 + offset)) of the weighted linear fit at each trial.

        The sums run over the samples a trial's law or weight reaches
        (x > x0 - delta_w); the others carry w = 1 and g = 0 and enter
        through their totals alone. Trials are taken in ascending blocks,
        each over the samples past its first trial's reach.
        """
        x0s = np.atleast_1d(np.asarray(x0s, float))
        k = x0s.size
        sums = np.empty((6, k))
        g2 = np.empty(k)
        order = np.argsort(x0s, kind="stable")
        x, f = self.x, self.f
        n = x.size
        f2 = f * f
        tot_f, tot_f2 = float(np.sum(f)), float(np.sum(f2))
        reach = max(self.width, 0.0)
        for start in range(0, k, _PROFILE_BLOCK):
            sel = order[start:start + _PROFILE_BLOCK]
            on = x > x0s[sel[0]] - reach
            xs, fs = x[on], f[on]
            n_off = n - xs.size
            f_off = tot_f - float(np.sum(fs))
            f2_off = tot_f2 - float(np.sum(f2[on]))
            D = xs[None, :] - x0s[sel][:, None]
            G = self.law.shape(D)
            if self.width > 0:
                W2 = np.minimum(np.abs(D) / self.width, 1.0) ** 2
            else:
                W2 = np.ones_like(D)
            WG = W2 * G
            # vector products by einsum: BLAS threads only cost time on these
            sums[0, sel] = np.einsum("ij,ij->i", WG, G)
            sums[1, sel] = np.einsum("ij,j->i", WG, fs)
            sums[2, sel] = np.einsum("ij,j->i", W2, f2[on]) + f2_off
            sums[3, sel] = WG.sum(axis=1)
            sums[4, sel] = W2.sum(axis=1) + n_off
            sums[5, sel] = np.einsum("ij,j->i", W2, fs) + f_off
            g2[sel] = np.einsum("ij,ij->i", G, G)
        gs = np.sqrt(g2 / n)
        gs[gs == 0] = 1.0
        a11 = sums[0] / gs ** 2
        r1 = sums[1] / gs
        ff = sums[2]
        if self.offset:
            a12 = sums[3] / gs
            a22 = sums[4]
            r2 = sums[5]
            det = a11 * a22 - a12 ** 2
            det = np.where(det > 1e-12 * (a11 * a22), det, np.nan)
            m = (a22 * r1 - a12 * r2) / det
            b = (a11 * r2 - a12 * r1) / det
            sse = ff - m * r1 - b * r2
            # a negative modulus is no contact law: score it as the offset alone
            b0 = r2 / np.where(a22 > 0, a22, 1.0)
            sse0 = ff - b0 * r2
            bad = ~(m > 0) | ~np.isfinite(sse)
            m = np.where(bad, 0.0, m)
            b = np.where(bad, b0, b)
            sse = np.where(bad, sse0, sse)
            coef = np.column_stack([m / gs, b])
        else:
            m = np.where(a11 > 0, r1 / np.where(a11 > 0, a11, 1.0), 0.0)
            bad = ~(m > 0)
            m = np.where(bad, 0.0, m)
            sse = ff - m * r1
            coef = (m / gs)[:, None]
        return np.maximum(sse, 0.0), coef

    def model(self, p):
        M, x0 = p[0], p[1]
        return M * self.law.shape(self.x - x0) + (p[2] if self.offset else 0.0)

    def residual(self, p):
        return self.point_weights(p) * (self.f - self.model(p))

    def point_weights(self, p) -> np.ndarray:
        """w (n,) at the parameters ``p``."""
        return self.weights(p[1])[0]

    def x_at(self, p) -> np.ndarray:
        """The tip positions x (n,) [m]."""
        return self.x

    def jac_model(self, p):
        """d model / d p, shape (n, n_p)."""
        M, x0 = p[0], p[1]
        d = self.x - x0
        cols = [self.law.shape(d), -M * self.law.slope(d)]
        if self.offset:
            cols.append(np.ones_like(d))
        return np.column_stack(cols)

    def jac_residual(self, p):
        w = self.point_weights(p)
        J = -w[:, None] * self.jac_model(p)
        if self.width > 0:
            d = self.x - p[1]
            dw = np.where(np.abs(d) < self.width, -np.sign(d) / self.width, 0.0)
            J[:, 1] += dw * (self.f - self.model(p))
        return J


@dataclass
class _SeriesProblem:
    """The fit with the lever in series (module docstring): the force
    f_hat = M g(d_hat) predicted at each sample's advance u, d_hat solving
    M g(d_hat) + k d_hat = k (u - x0) for u > x0 (d_hat = u - x0 < 0 out of
    contact), so that the force noise stays in the fitted force alone.

    ``u`` is the advance less the dynamic part of the tip deflection (the
    deflection less the force over k; zero for the static deflection);
    ``f`` the force [N], its offset removed unless ``offset`` (then b0 is
    the third parameter). The residual of point i is
    w_i c_i (f_i - b0 - f_hat_i), with w_i the contact-point weight at the
    predicted indentation and c_i = 1 + M g'(d_hat_i) / k held at the start
    (:meth:`hold_gain`): to first order c_i times the force residual is the
    residual of the law in the tip position, so the points weigh as in the
    fit in the tip position, without the noise of the tip position.
    """

    law: ContactLaw
    u: np.ndarray
    f: np.ndarray
    offset: bool
    width: float  # delta_w [m]; 0: unweighted
    k: float  # the lever's stiffness [N/m]
    gain: np.ndarray | None = None  # c_i held fixed (n,); None: ones
    _d: np.ndarray | None = None  # last indentation, the next solve's start
    _last: tuple | None = None  # ((M, x0), the solve's result): residual and Jacobian share it

    def solve(self, M: float, x0: float):
        """(f_hat, d_hat, dd/dM, dd/dx0), each (n,).

        psi(d) = M g(d) + k d - k h (h = u - x0 > 0) rises with d (psi' >=
        k > 0) and is convex for every law here, so Newton's method,
        clipped to [0, h], converges from any start: a start below the root
        is carried above it by the first step, and from above it descends
        monotonically.
        """
        key = (float(M), float(x0))
        if self._last is not None and self._last[0] == key:
            return self._last[1]
        h = self.u - x0
        hp = np.maximum(h, 0.0)
        d = hp.copy() if self._d is None else np.clip(self._d, 0.0, hp)
        k = self.k
        tol = 1e-13 * float(np.max(hp)) if hp.size else 0.0
        for _ in range(100):
            psi = M * self.law.shape(d) + k * (d - hp)
            step = psi / (M * self.law.slope(d) + k)
            d = np.clip(d - step, 0.0, hp)
            if not float(np.max(np.abs(step))) > tol:
                break
        self._d = d
        g = self.law.shape(d)
        D = M * self.law.slope(d) + k
        inside = h > 0
        dd_dM = np.where(inside, -g / D, 0.0)
        dd_dx0 = np.where(inside, -k / D, -1.0)
        out = (M * g, np.where(inside, d, h), dd_dM, dd_dx0)
        self._last = (key, out)
        return out

    def hold_gain(self, p) -> None:
        """Hold c_i = 1 + M g'(d_hat_i) / k at the parameters ``p``."""
        d = self.solve(p[0], p[1])[1]
        self.gain = 1.0 + p[0] * self.law.slope(d) / self.k

    def _c(self):
        return np.ones_like(self.u) if self.gain is None else self.gain

    def model(self, p):
        return self.solve(p[0], p[1])[0] + (p[2] if self.offset else 0.0)

    def _jac(self, M, d, dd_dM, dd_dx0):
        g, gp = self.law.shape(d), self.law.slope(d)
        cols = [g + M * gp * dd_dM, M * gp * dd_dx0]
        if self.offset:
            cols.append(np.ones_like(d))
        return np.column_stack(cols)

    def jac_model(self, p):
        """d model / d p, shape (n, n_p): df/dM = g k / D, df/dx0 = -M g' k / D
        with D = M g'(d) + k."""
        _, d, dd_dM, dd_dx0 = self.solve(p[0], p[1])
        return self._jac(p[0], d, dd_dM, dd_dx0)

    def _weights(self, d):
        if self.width <= 0:
            return np.ones_like(d)
        return np.minimum(np.abs(d) / self.width, 1.0)

    def _dweights(self, d):
        """dw / dd (n,)."""
        if self.width <= 0:
            return np.zeros_like(d)
        return np.where(np.abs(d) < self.width, np.sign(d) / self.width, 0.0)

    def point_weights(self, p) -> np.ndarray:
        """w_i c_i (n,), the weight of each force residual."""
        return self._weights(self.solve(p[0], p[1])[1]) * self._c()

    def x_at(self, p) -> np.ndarray:
        """The measured tip positions u - (f - b0) / k (n,) [m] at the fitted offset."""
        b = p[2] if self.offset else 0.0
        return self.u - (self.f - b) / self.k

    def residual(self, p):
        fh, d, _, _ = self.solve(p[0], p[1])
        return self._weights(d) * self._c() * (self.f - fh - (p[2] if self.offset else 0.0))

    def jac_residual(self, p):
        fh, d, dd_dM, dd_dx0 = self.solve(p[0], p[1])
        c = self._c()
        J = -(self._weights(d) * c)[:, None] * self._jac(p[0], d, dd_dM, dd_dx0)
        if self.width > 0:
            dw = self._dweights(d) * c * (self.f - fh - (p[2] if self.offset else 0.0))
            J[:, 0] += dw * dd_dM
            J[:, 1] += dw * dd_dx0
        return J

    def weight_bias_step(self, p) -> np.ndarray:
        """The Newton step (n_p,) that removes the mean of the weights' term
        from the estimating equation at ``p`` (:func:`_series_fit`)."""
        fh, d, dd_dM, dd_dx0 = self.solve(p[0], p[1])
        c2 = self._c() ** 2
        w = self._weights(d)
        r = self.f - fh - (p[2] if self.offset else 0.0)
        W = w ** 2 * c2
        s2 = min(float(np.sum(W * r ** 2) / max(float(np.sum(W)), 1e-300)), _noise_var(r))
        J = self._jac(p[0], d, dd_dM, dd_dx0)
        dw = self._dweights(d)
        t = np.zeros(J.shape[1])
        t[0] = float(np.sum(w * dw * c2 * dd_dM)) * s2
        t[1] = float(np.sum(w * dw * c2 * dd_dx0)) * s2
        H = J.T @ (J * W[:, None])
        sc = np.sqrt(np.diag(H))
        sc[sc == 0] = 1.0
        try:
            step = np.linalg.lstsq(H / np.outer(sc, sc), t / sc, rcond=None)[0] / sc
        except np.linalg.LinAlgError:  # pragma: no cover
            return np.zeros_like(t)
        return step


def _noise_var(r: np.ndarray) -> float:
    """The variance of the noise in residuals ``r`` (n,) that may hold a slow
    misfit: that of r less its running mean over m = n / 20 samples (5 to
    51), times m / (m - 1). A misfit that changes little over m samples is
    removed with the mean; noise correlated over a few samples is kept."""
    n = r.size
    m = int(np.clip(n // 20, 5, 51))
    if n < 2 * m:
        return float(np.var(r))
    hp = r - scipy.ndimage.uniform_filter1d(r, m, mode="nearest")
    return float(np.mean(hp[m:-m] ** 2)) * m / (m - 1)


def _series_fit(prob: _SeriesProblem, p0: np.ndarray, lo: float, hi: float, *,
                gains: bool) -> tuple[np.ndarray, bool]:
    """The fit of :class:`_SeriesProblem` from ``p0``, holding the gains c_i of
    ``p0`` (``gains``; else c_i = 1); (p, at a bound).

    The weights w_i move with the contact point, as in the fit in the tip
    position, which keeps it anchored where the law starts to describe the
    data. Their derivative adds to the estimating equation (the gradient of
    the weighted squares) the term sum_i 2 w_i w_i' c_i^2 r_i^2 dd_i/dp,
    whose mean at the true parameters is not zero (E r_i^2 = s^2 whatever
    the weight): left alone, the fit lowers its cost by sliding x0 so that
    noisy points lose weight, which biases the modulus by a fraction of its
    standard error. One Gauss-Newton step removes that mean, with s^2 the
    noise variance of the residuals (:func:`_noise_var`, at most their
    weighted mean square): a misfit of the law is no noise. The correction
    is first order in the share of the weights in the fit; where the fit
    reaches less than three weighting widths into the sample, most points
    in contact carry w < 1, the weights themselves shape the fit, and the
    step is not taken.
    """
    if gains:
        prob.hold_gain(p0)
    p, at_bound = _polish(prob, np.asarray(p0, float), lo, hi)
    d = prob.solve(p[0], p[1])[1]
    if prob.width > 0 and p[0] > 0 and float(np.max(d)) >= _DEBIAS_WIDTHS * prob.width:
        q = p + prob.weight_bias_step(p)
        q[0] = max(q[0], 0.0)
        q[1] = min(max(q[1], lo), hi)
        p = q
    return p, at_bound or not p[0] > 0


def _fit(prob: _Problem, x_rise: float) -> tuple[np.ndarray, bool]:
    """Grid of trial contact points from the segment's start to ``x_rise``,
    a bounded scalar search, then a joint polish; (p, at a bound)."""
    lo, hi = float(np.min(prob.x)), min(float(np.max(prob.x)), float(x_rise))
    grid = np.linspace(lo, hi, _GRID)
    sse, _ = prob.profile(grid)
    j = int(np.argmin(sse))
    a_, b_ = grid[max(j - 1, 0)], grid[min(j + 1, grid.size - 1)]
    res = scipy.optimize.minimize_scalar(lambda c: float(prob.profile(c)[0][0]),
                                         bounds=(a_, b_), method="bounded",
                                         options={"xatol": 1e-7 * (hi - lo) + 1e-15})
    x0 = float(res.x) if res.fun <= sse[j] else float(grid[j])
    _, coef = prob.profile(x0)
    p0 = np.concatenate([[coef[0, 0], x0], coef[0, 1:]])
    if not p0[0] > 0:
        return p0, True
    return _polish(prob, p0, lo, hi)


def _polish(prob, p0: np.ndarray, lo: float, hi: float) -> tuple[np.ndarray, bool]:
    """All parameters (M, x0[, b0]) together by ``scipy.optimize.least_squares``
    from ``p0``, with M >= 0 and lo <= x0 <= hi; (p, at a bound)."""
    scale = np.abs(np.asarray(p0, float))
    scale[1] = max(hi - lo, 1e-12)
    scale[scale == 0] = max(float(np.std(prob.f)), 1e-30)
    nb = p0.size - 2
    lb = np.concatenate([[0.0, lo], np.full(nb, -np.inf)])
    ub = np.concatenate([[np.inf, hi], np.full(nb, np.inf)])
    p0 = np.clip(p0, lb, ub)
    # residuals in units of the force's spread: the tolerances are absolute
    rs = float(np.std(prob.f)) or 1.0
    sol = scipy.optimize.least_squares(
        lambda q: prob.residual(q * scale) / rs, p0 / scale,
        jac=lambda q: prob.jac_residual(q * scale) * (scale / rs),
        bounds=(lb / scale, ub / scale), method="trf", x_scale=1.0,
        xtol=1e-14, ftol=1e-14, gtol=1e-14, max_nfev=200)
    p = sol.x * scale
    if float(np.sum(prob.residual(p) ** 2)) > float(np.sum(prob.residual(p0) ** 2)):
        p = p0  # the polish may not leave the start for a worse point
        at_bound = False
    else:
        at_bound = bool(np.any(sol.active_mask[:2] != 0))
    return p, at_bound or not p[0] > 0


def _covariance(prob, p):
    """(cov, s^2, tau, rho_1, residuals, weights) of the estimate ``p`` (module
    docstring): the raw residuals carry the force noise (with a measured
    deflection, also that of the tip position through the law's slope)."""
    resid = prob.f - prob.model(p)
    J = prob.jac_model(p)
    wts = prob.point_weights(p)
    npar = J.shape[1]
    w2 = wts ** 2
    s2 = float(np.sum(w2 * resid ** 2)) / max(float(np.sum(w2)) - npar, 1.0)
    tau, rho1 = _autocorr_time(resid[wts > 0.5] if np.sum(wts > 0.5) >= 8 else resid)
    try:
        Jw = J * w2[:, None]
        A = J.T @ Jw
        sc = np.sqrt(np.diag(A))
        sc[sc == 0] = 1.0
        Ainv = np.linalg.pinv(A / np.outer(sc, sc)) / np.outer(sc, sc)
        cov = Ainv @ (Jw.T @ Jw) @ Ainv * s2 * tau
    except np.linalg.LinAlgError:  # pragma: no cover
        cov = np.full((npar, npar), np.nan)
    return cov, s2, tau, rho1, resid, wts


def _autocorr_time(r: np.ndarray) -> tuple[float, float]:
    """(tau, rho_1): integrated autocorrelation time of ``r`` (initial
    positive sequence) and its lag-1 correlation."""
    n = r.size
    if n < 8:
        return 1.0, 0.0
    x = r - r.mean()
    m = 1 << int(math.ceil(math.log2(2 * n)))
    spec = np.fft.rfft(x, m)
    ac = np.fft.irfft(spec * np.conj(spec), m)[:n]
    if ac[0] <= 0:
        return 1.0, 0.0
    rho = ac / ac[0]
    rho1 = float(rho[1])
    if rho1 <= 2.0 / math.sqrt(n):
        return 1.0, rho1
    neg = np.flatnonzero(rho[1:] <= 0)
    K = int(neg[0]) if neg.size else n - 1
    tau = 1.0 + 2.0 * float(np.sum(rho[1:K + 1]))
    return float(min(max(tau, 1.0), n / 10.0)), rho1


def identify_curve(curve: Curve, options: FitOptions, *, truth: dict | None = None,
                   raise_on_failure: bool = False) -> Identification:
    """Identify the contact law of one curve (module docstring).

    Parameters
    ----------
    curve : Curve
    options : FitOptions
    truth : dict, optional
        True parameters, reported beside the identified ones.
    raise_on_failure : bool
        Raise :class:`IdentificationError` with the reason instead of
        returning a failed :class:`Identification`.

    Examples
    --------
    >>> import numpy as np
    >>> from piezocantilever.characterization import Curve, FitOptions, identify_curve
    >>> a = np.linspace(0, 3e-6, 2000)                  # stage advance [m]
    >>> d = np.maximum(a - 1e-6, 0)                     # no deflection: stiff lever
    >>> f = 4 / 3 * 2e3 * np.sqrt(5e-6) * d ** 1.5      # E* = 2 kPa, R = 5 um
    >>> c = Curve(source="demo", force=f, advance=a + f / 1e3, stiffness=1e3)
    >>> r = identify_curve(c, FitOptions(model="hertz", tip_radius=5e-6))
    >>> round(r.values["reduced_modulus"])
    2000
    """
    if options.model == "kelvin-voigt":
        from .dynamic import identify_kelvin_voigt
        ident = identify_kelvin_voigt(curve, options, truth=truth)
    else:
        ident = _identify_law(curve, options)
        if truth:
            ident = replace(ident, truth=dict(truth))
    if raise_on_failure and not ident.ok:
        raise IdentificationError(f"{curve.source}: {ident.status[len('failed: '):]}")
    return ident


def _select(x: np.ndarray, x0: float, opts: FitOptions) -> np.ndarray:
    if opts.fit_range is None:
        return np.ones(x.size, bool)
    lo, hi = opts.fit_range
    ref = 0.0 if opts.absolute_range else x0
    keep = np.ones(x.size, bool)
    if lo is not None:
        keep &= x - ref >= lo
    if hi is not None:
        keep &= x - ref <= hi
    return keep


def _ordered(segs: Segments, name: str) -> np.ndarray:
    """The indices of a segment from far to deepest."""
    idx = segs.indices(name)
    return idx[::-1] if name == "retract" else idx


def _identify_law(curve: Curve, opts: FitOptions) -> Identification:
    law = opts.law()
    width = opts.weight_width()
    info = {"route": curve.route, "force_estimate": curve.force_estimate,
            "deflection": curve.deflection_kind, "base_sign": curve.base_sign,
            "contact_method": opts.contact, "baseline": opts.baseline,
            "baseline_fit": opts.baseline_fit, "contact_weight_m": width,
            "cantilever_stiffness_n_per_m": curve.stiffness, "geometry": law.geometry(),
            "poisson": opts.poisson}
    if curve.position is not None:
        info["position_m"] = list(curve.position)
    notes = []
    n_all = curve.n
    t_all = curve.t if curve.t is not None else np.arange(n_all, dtype=float)
    if curve.t is None and opts.baseline == "drift":
        notes.append("no time column: the sample index stands for time in the drift")
    segs = split_segments(curve.advance, curve.segment, source=curve.source)
    info["segmentation"] = segs.method
    idx = _ordered(segs, opts.segment)
    if idx.size < 20:
        return _failed(opts, curve, f"the {opts.segment} segment has {idx.size} points "
                       f"(at least 20 needed)", info=info, flags=["too_few_points"])
    f_raw, a = curve.force[idx], curve.advance[idx]
    # the segment runs from far to its deepest point
    i_deep = int(np.argmax(a))
    idx, f_raw, a = idx[:i_deep + 1], f_raw[:i_deep + 1], a[:i_deep + 1]
    n = idx.size
    sigma = noise_level(f_raw)
    # 2. a first contact estimate bounds the parts out of contact
    c = _first_contact(law, opts, f_raw, a, sigma, curve)
    if c is None:
        return _failed(opts, curve, f"no contact reached: the force does not rise "
                       f"{_NOISE_LEVELS:g} noise levels ({_NOISE_LEVELS * sigma:.3g} N) above "
                       f"the baseline before the deepest point", info=info,
                       flags=["no_contact"], notes=notes)
    a_c = float(a[c])
    a_nc = a_c - 0.1 * max(float(a[-1]) - a_c, 0.0)
    # 3. the trend out of contact, removed from the whole record
    trend = estimate_trend(opts.baseline, f=curve.force, a=curve.advance, t=t_all,
                           approach=segs.indices("approach"), retract=segs.indices("retract"),
                           a_nc=a_nc, t_ref=float(t_all[idx[c]]), a_ref=a_c, sigma=sigma)
    notes.extend(trend.notes)
    T_all = trend(t_all, curve.advance)
    f = f_raw - T_all[idx]
    c2 = contact_estimate(f, a, sigma, stiffness=curve.stiffness)
    if c2 is not None:
        c = c2
    pre = a < a_nc
    b_sep = float(np.median(f[pre])) if pre.sum() >= 3 else float(np.median(f[:max(3, c)]))
    b_init = 0.0 if opts.baseline == "none" else b_sep
    offset = opts.baseline != "none" and opts.baseline_fit == "joint"
    w = _deflection(curve, idx, f, b_init)
    x = a - w
    info["contact_estimate_m"] = float(x[c])
    # the contact point cannot lie past the point from which the force stays
    # above half its rise up to the deepest point
    x_rise = float(x[_rise_index(f - b_init, c)])
    # 4. the fit (with range selection)
    x0 = float(x[c])
    keep = np.ones(n, bool)
    p, at_bound, prob = None, False, None
    for _ in range(3 if opts.fit_range is not None else 1):
        keep = _select(x, x0, opts)
        if keep.sum() < _MIN_CONTACT:
            break
        prob = _Problem(law, x[keep], f[keep] - (0.0 if offset else b_init), offset, width)
        p, at_bound = _fit(prob, x_rise)
        x0 = float(p[1])
    n_contact_fit = int(np.sum(keep & (x > x0))) if p is not None else 0
    if p is None or n_contact_fit < _MIN_CONTACT:
        return _failed(opts, curve, f"too few points in contact: {n_contact_fit} in the fit "
                       f"range (at least {_MIN_CONTACT} needed)", info=info,
                       flags=["too_few_contact_points"], notes=notes)
    M = float(p[0])
    b0 = float(p[2]) if offset else b_init
    rise = end_rise(f - b0, sigma)
    gain = _law_over_line(prob, a[keep], curve.stiffness, sigma) if M > 0 else 0.0
    if not M > 0 or rise < _NOISE_LEVELS or gain < _NOISE_LEVELS ** 2:
        why = ("the fitted modulus is zero" if not M > 0 else
               f"the deepest samples rise {rise:.3g} standard errors above the fitted "
               f"baseline, fewer than {_NOISE_LEVELS:g}" if rise < _NOISE_LEVELS else
               f"a straight baseline explains the force as well as the law (the law "
               f"lowers the squared residuals by {gain:.3g} noise variances, fewer than "
               f"{_NOISE_LEVELS ** 2:g})")
        return _failed(opts, curve, f"no contact reached: {why}", info=info,
                       flags=["no_contact"] + (["fit_at_bound"] if at_bound else []),
                       notes=notes)
    weighting_dependent = False
    if curve.deflection_kind == "measured":
        # the tip position is measured: its noise is not the force's
        x0_rep = x0
    else:
        # the force noise reaches the tip position through w_L: refit with the
        # lever in series, the force predicted at each sample's advance
        # (module docstring), from the tip-position fit, in the coordinates of
        # the fitted offset (it moves the tip position by (b0 - b_init) / k)
        k_c = curve.stiffness
        u = a - (w - (f - b_init) / k_c)
        shift0 = (b0 - b_init) / k_c
        sprob = _SeriesProblem(law, u[keep], prob.f, offset, width, k_c)
        p_start = np.array(p, float)
        p_start[1] = x0 + shift0
        # x0 lies before the advance at which the force has risen (the tip
        # is behind the advance when pressed); below the segment's start it
        # may lie when the record starts in contact
        hi = max(float(u[_rise_index(f - b_init, c)]), p_start[1])
        u0 = float(np.min(u[keep]))
        lo = min(u0 - (hi - u0), p_start[1])
        p_tip, bound_tip = _series_fit(sprob, p_start, lo, hi, gains=True)
        eff = _SeriesProblem(law, u[keep], prob.f, offset, width, k_c, _d=sprob._d)
        p_eff, bound_eff = _series_fit(eff, p_tip, lo, hi, gains=False)
        # a Hausman test of the law (module docstring): both estimates hold
        # when the law describes the data, the force-weighted one with the
        # smaller variance
        # (the variances as for independent residuals: correlated ones are
        # what a misfit of the law leaves, and must not hide it)
        c_tip, c_eff = _covariance(sprob, p_tip), _covariance(eff, p_eff)
        v_tip, v_eff = c_tip[0][0, 0] / c_tip[2], c_eff[0][0, 0] / c_eff[2]
        den = math.sqrt(max(v_tip - v_eff, 0.1 * v_tip)) if v_tip > 0 else 0.0
        z = abs(p_tip[0] - p_eff[0]) / den if den > 0 else 0.0
        info["weighting_test_z"] = float(z)
        if z <= _HAUSMAN_Z:
            prob, p, at_bound = eff, p_eff, bound_eff
            info["weighting"] = "force residuals (the law holds)"
        else:
            prob, p, at_bound = sprob, p_tip, bound_tip
            info["weighting"] = "as the fit in the tip position (the estimate depends on it)"
            weighting_dependent = True
        M, x0_rep = float(p[0]), float(p[1])
        b0 = float(p[2]) if offset else b_init
        x = x + (b0 - b_init) / k_c
    d_fit = prob.x_at(p) - x0_rep
    # 6. covariance
    cov, s2, tau, rho1, resid, wts = _covariance(prob, p)
    fs = prob.f
    w2 = wts ** 2
    nfit = resid.size
    sd = np.sqrt(np.clip(np.diag(cov), 0, None))
    values = {law.parameter: M, "contact_point": x0_rep, "baseline_offset": b0,
              "baseline_slope": trend.slope}
    unc = {law.parameter: float(sd[0]), "contact_point": float(sd[1]),
           "baseline_offset": float(sd[2]) if offset else None,
           "baseline_slope": trend.slope_sd if trend.slope else None}
    if law.parameter == "reduced_modulus" and opts.poisson is not None:
        nu2 = 1.0 - float(opts.poisson) ** 2
        values["youngs_modulus"] = M * nu2
        unc["youngs_modulus"] = float(sd[0]) * nu2
    units = _units(opts.model, law, opts.poisson)
    values = {k: values.get(k) for k in units}
    unc = {k: unc.get(k) for k in units}
    info["trend"] = trend.to_dict()
    # quality
    flags = []
    fc = f - b0
    out = x < x0_rep - 0.1 * max(float(np.max(x)) - x0_rep, 0.0)
    quality = {"noise_n": sigma, "residual_rms_n": float(np.sqrt(np.mean(resid ** 2))),
               "weighted_residual_rms_n": float(np.sqrt(np.sum(w2 * resid ** 2)
                                                        / max(np.sum(w2), 1e-300))),
               "residual_lag1_correlation": rho1, "uncertainty_inflation": math.sqrt(tau),
               "n_contact": n_contact_fit, "n_baseline": int(np.sum(out & keep))}
    if out.sum() >= 10:
        rb = fc[out]
        line = np.polyfit(a[out] - a_c, rb, 1)
        tilt = abs(float(line[0])) * float(np.ptp(a[out]))
        spread = float(np.std(rb - np.polyval(line, a[out] - a_c)))
        quality["baseline_spread_n"] = spread
        quality["baseline_tilt_n"] = tilt
        if spread > 2 * sigma or tilt > _NOISE_LEVELS * sigma:
            flags.append("baseline_not_flat")
    else:
        flags.append("short_baseline")
    if at_bound:
        flags.append("fit_at_bound")
    if n_contact_fit < _FEW_CONTACT:
        flags.append("too_few_contact_points")
    if rho1 > 2.0 / math.sqrt(nfit) and quality["residual_rms_n"] > 2 * sigma:
        flags.append("residual_structure")
    if isinstance(law, Hertz) and float(np.max(d_fit)) > 0.1 * law.tip_radius:
        flags.append("deep_indentation")
    if weighting_dependent:
        flags.append("weighting_dependent")
    base_rec = T_all + b0
    hyst = _hysteresis(curve, segs, law, M, x0_rep, base=base_rec, d_max=float(np.max(d_fit)))
    if hyst is not None:
        quality["hysteresis"] = hyst
        if hyst > 0.2:
            flags.append("hysteresis")
    penalty = sum(0.1 if fl in ("hysteresis", "deep_indentation", "weighting_dependent")
                  else 0.25 for fl in flags)
    quality["score"] = max(0.0, 1.0 - penalty)
    quality["flags"] = flags
    fitted = prob.model(p) - (b0 if offset else 0.0)
    f_meas = fs - (b0 if offset else 0.0)
    w_rec = _deflection(curve, np.arange(n_all), curve.force, base_rec)
    info["n_fit_points"] = nfit
    # the fitted law over the fitted range, for figures
    d_law = np.linspace(min(float(np.min(d_fit)), 0.0), float(np.max(d_fit)), 300)
    return Identification(
        model=opts.model, status="ok", segment=opts.segment, values=values,
        uncertainties=unc, units=units, quality=quality,
        fit_range_m=(float(np.min(d_fit)), float(np.max(d_fit))), n_points=nfit,
        indentation=d_fit, force=f_meas, fitted=fitted, residuals=f_meas - fitted,
        curve={"indentation": curve.advance - w_rec - x0_rep, "force": curve.force - base_rec,
               "baseline": base_rec, "segment": segs.labels(n_all),
               "in_fit": np.isin(np.arange(n_all), idx[keep]),
               "law_indentation": d_law, "law_force": law.force(d_law, M)},
        info=dict(info, source=curve.source), notes=tuple(notes) + tuple(curve.notes))


def _law_over_line(prob: _Problem, a: np.ndarray, k: float, sigma: float) -> float:
    """How much better the law fits than a straight baseline, in noise variances:
    (SSE of a line in the advance - SSE of the law with an offset, unweighted,
    least over its contact point) / sigma^2.

    The line's slope is held within a tenth of the lever's stiffness k, as
    that of a baseline (:func:`~piezocantilever.characterization.baseline.contact_estimate`); the law's contact
    point is the best of 50 over the fitted range. A force that rises no more
    sharply than a drift or a tilt would is no contact.
    """
    if not sigma > 0:
        return math.inf
    f = prob.f
    X = np.column_stack([np.ones_like(a), a - a.mean()])
    coef, *_ = np.linalg.lstsq(X, f, rcond=None)
    if abs(coef[1]) > 0.1 * k:
        s1 = math.copysign(0.1 * k, coef[1])
        coef = np.array([float(np.mean(f - s1 * (a - a.mean()))), s1])
    r = f - X @ coef
    sse_line = float(r @ r)
    flat = _Problem(prob.law, prob.x, f, True, 0.0)
    grid = np.linspace(float(np.min(prob.x)), float(np.max(prob.x)), _GRID // 4)
    sse_law = float(np.min(flat.profile(grid)[0]))
    return (sse_line - sse_law) / sigma ** 2


def _rise_index(fc: np.ndarray, c: int) -> int:
    """The first index at or after ``c`` from which the force ``fc`` (less its
    offset) stays above half its greatest value to the deepest point."""
    above = fc > 0.5 * float(np.max(fc))
    below = np.flatnonzero(~above)
    i = int(below[-1]) + 1 if below.size else 0
    return int(min(max(i, c), fc.size - 1))


def _first_contact(law, opts: FitOptions, f, a, sigma, curve) -> int | None:
    """Index of the first contact estimate on the segment, or None."""
    c = contact_estimate(f, a, sigma, stiffness=curve.stiffness)
    if c is None or opts.contact == "threshold":
        return c
    # piecewise: the law with an offset and a slope in the advance, over a grid
    x = a - (f - np.median(f[:max(3, c // 2)])) / curve.stiffness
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


def _hysteresis(curve: Curve, segs: Segments, law, M, x0, *, base, d_max):
    """|work(approach) - work(retract)| / work(approach) over 0 < d < d_max,
    from the fitted approach law and the measured retract, or None."""
    ridx = segs.indices("retract")
    if ridx.size < 20 or d_max <= 0:
        return None
    f = curve.force[ridx] - base[ridx]
    x = curve.advance[ridx] - _deflection(curve, ridx, curve.force[ridx], base[ridx])
    d = x - x0
    m = (d > 0) & (d < d_max)
    if m.sum() < 10:
        return None
    order = np.argsort(d[m])
    dd, fr = d[m][order], f[m][order]
    w_app = float(M * np.trapezoid(law.shape(dd), dd))
    w_ret = float(np.trapezoid(fr, dd))
    if w_app <= 0:
        return None
    return abs(w_app - w_ret) / w_app
