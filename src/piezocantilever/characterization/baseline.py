"""The force baseline of a curve and a first contact estimate (docs/theory.md
sections 13.3 and 13.9).

The model of the non-contact force (offsets per segment, a drift in time, a
term in the advance, a drag near the wall), its robust fit, what each
``baseline`` option removes, and the first contact estimate with its
end-rise test (:func:`contact_estimate`, :func:`end_rise`) are specified in
docs/theory.md section 13.9; the trend's uncertainty enters the covariance
as section 13.4 says.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.ndimage

from ..kernels import indentation, regression

__all__ = ["noise_level", "robust_lstsq", "inverse", "line_fit", "Trend", "contact_estimate",
           "end_rise", "estimate_trend", "BASELINES"]

BASELINES = ("drift", "slope", "offset", "none")
_HUBER = 1.345  # Huber's tuning constant: 95 % efficiency at the normal distribution
_NOISE_LEVELS = 5.0
_MIN_POINTS = 10  # out of contact, per segment
_SLOPE_SIGNIFICANCE = 2.0  # standard errors for a slope to be removed
_DRAG_SIGNIFICANCE = 5.0  # standard errors for the drag term to be kept
_SEGMENT_SIGNIFICANCE = 3.0  # standard errors of each segment's drag-like term
_MAX_BLOCKS = 2000  # block means per segment in the fit of the trend


def noise_level(f: np.ndarray) -> float:
    """Robust white-noise level of a record [its unit]: 1.4826 MAD of the first
    differences / sqrt(2) (the differences remove any slow trend)."""
    f = np.asarray(f, float)
    if f.size < 3:
        return 0.0
    d = np.diff(f)
    mad = _median(np.abs(d - _median(d)))
    return 1.4826 * mad / math.sqrt(2.0) if mad > 0 else float(np.std(d) / math.sqrt(2.0))


def _median(x: np.ndarray) -> float:
    """np.median of a 1-d array, by one partition where it is finite (numpy's
    median also seeks NaN, which costs several times the partition)."""
    n = x.size
    if not n or not np.isfinite(x).all():
        return float(np.median(x))
    k = n // 2
    if n % 2:
        return float(np.partition(x, k)[k])
    part = np.partition(x, (k - 1, k))
    return float(0.5 * (part[k - 1] + part[k]))


def robust_lstsq(X: np.ndarray, y: np.ndarray, *, scale: float | None = None,
                 covariance: bool = True) -> tuple[np.ndarray, np.ndarray | None]:
    """Huber regression of ``y`` (n,) on the columns of ``X`` (n, p)
    (docs/theory.md section 13.9; :func:`~piezocantilever.kernels.regression.huber_irls`)
    at the residual ``scale`` (default: the 1.4826 MAD of each pass's
    residuals), at most 30 passes; (coef (p,), its covariance (p, p) or None without
    ``covariance``), the covariance the sandwich A^-1 B A^-1, A = X^T W X,
    B = X^T W diag(r^2) W X at the final Huber weights W and residuals r.
    """
    X = np.asarray(X, float)
    y = np.asarray(y, float)
    n, p = X.shape
    colscale = np.sqrt(np.einsum("ij,ij->j", X, X) / n)
    colscale[colscale == 0] = 1.0
    # the columns as rows: every product below runs along contiguous memory
    XsT = np.ascontiguousarray((X / colscale).T)
    # singular normal equations (NaN data: the readers refuse them) give NaN
    coef, _, _, A, B = regression.huber_irls(XsT, y, float(scale) if scale else 0.0, _HUBER,
                                             30, covariance)
    if not covariance:
        return coef / colscale, None
    Ai = inverse(A)
    cov = Ai @ B @ Ai * n / max(n - p, 1)
    return coef / colscale, cov / np.outer(colscale, colscale)


def inverse(A: np.ndarray) -> np.ndarray:
    """A^-1 of a small symmetric positive semidefinite matrix: by Cholesky,
    or the pseudo-inverse where ``A`` is singular or nearly so (NaN where
    that fails)."""
    Ai, ok = regression.spd_inverse(np.ascontiguousarray(A, float))
    if ok:
        return Ai
    try:
        return np.linalg.pinv(A)
    except np.linalg.LinAlgError:  # pragma: no cover - NaN entries
        return np.full(A.shape, np.nan)


def _hinge(f: np.ndarray, a: np.ndarray, max_slope: float) -> int:
    """Index of the hinge of least squared residual: f = b0 + b1 (a - a_0) +
    c max(a - a_h, 0)^1.5 with c > 0 and |b1| <= ``max_slope``, over 100
    trial hinges a_h at the segment's samples (0 when no trial fits;
    :func:`~piezocantilever.kernels.indentation.hinge_index`). A long
    segment is fitted through block means of at most 2000 blocks."""
    m = max(1, int(math.ceil(f.size / 2000)))
    if m > 1:
        c = _hinge(_block_means(f, m), _block_means(a, m), max_slope)
        return min(f.size - 1, c * m + m // 2)
    cand = np.unique(np.linspace(0, f.size - 3, 100).astype(int))
    j = indentation.hinge_index(np.ascontiguousarray(a, float), np.ascontiguousarray(f, float),
                                cand, float(max_slope))
    return int(cand[j]) if j >= 0 else 0


def end_rise(fc: np.ndarray, sigma: float) -> float:
    """The rise of the deepest samples of ``fc`` (a force less its baseline) in
    standard errors: the largest over k = 1, 3, 10, 30 of
    mean(fc[-k:]) / (sigma / sqrt(k)) (0 when ``sigma`` is 0 and nothing rises)."""
    tail = np.cumsum(fc[:-31:-1])  # the sums of the last k samples, k = 1 .. 30
    best = 0.0
    for k in (1, 3, 10, 30):
        if k > fc.size:
            break
        m = float(tail[k - 1]) / k
        if sigma > 0:
            best = max(best, m / (sigma / math.sqrt(k)))
        elif m > 0:
            return math.inf
    return best


def contact_estimate(f: np.ndarray, a: np.ndarray, sigma: float, *,
                     stiffness: float) -> int | None:
    """Index of the first contact estimate (docs/theory.md section 13.9) on a segment of
    forces ``f`` [N] and advances ``a`` [m], far to deepest, with noise level
    ``sigma`` [N], or None when the force does not rise; ``stiffness`` is
    the lever's k [N/m], which bounds a baseline's slope.
    """
    max_slope = 0.1 * stiffness
    n = f.size
    if n < 5:
        return None
    m = int(np.clip(n // 200, 1, 25))
    fs = scipy.ndimage.uniform_filter1d(f, m, mode="nearest") if m > 1 else f
    end = n - 1 - m // 2  # the last mean that holds no held edge value
    c = _hinge(f, a, max_slope)
    for _ in range(2):
        stop = max(3, int(0.9 * c))
        # a long baseline through block means of at most 2000 blocks
        mb = max(1, int(math.ceil(stop / _MAX_BLOCKS)))
        ab, fb = _block_means(a[:stop], mb), _block_means(f[:stop], mb)
        scale = sigma / math.sqrt(mb) if sigma > 0 else None
        X = np.column_stack([np.ones(ab.size), ab - a[0]])[:, :2 if stop >= 10 else 1]
        b, _ = robust_lstsq(X, fb, scale=scale, covariance=False)
        if b.size > 1 and abs(b[1]) > max_slope:
            b, _ = robust_lstsq(X[:, :1], fb, scale=scale, covariance=False)
        line = b[0] + (b[1] * (a - a[0]) if b.size > 1 else 0.0)
        if end_rise(f - line, sigma) < _NOISE_LEVELS:
            return None
        r = fs - line
        below = np.flatnonzero(r[:end + 1] <= 0.0)
        c_new = int(below[-1]) if below.size else 0
        if c_new == c:
            break
        c = max(c_new, 1)
    return c


@dataclass(frozen=True)
class Trend:
    """The baseline trend removed before the fit (docs/theory.md section 13.9)."""

    form: str  # the ``baseline`` option
    drift: float = 0.0  # b_t [N/s] removed (0 when not)
    slope: float = 0.0  # b_x [N/m] removed (0 when not)
    drift_fitted: float = math.nan  # b_t as estimated [N/s] (nan when not estimated)
    slope_fitted: float = math.nan  # b_x as estimated [N/m] (nan when not estimated)
    drift_sd: float = math.nan  # standard error of drift_fitted [N/s]
    slope_sd: float = math.nan  # standard error of slope_fitted [N/m]
    t_ref: float = 0.0  # t_c [s]
    a_ref: float = 0.0  # a_c [m]
    drag_height: float | None = None  # h_eff [m] of the drag term when one was fitted
    notes: tuple = field(default_factory=tuple)

    def __call__(self, t: np.ndarray, a: np.ndarray) -> np.ndarray:
        """The removed trend [N] at times ``t`` [s] and advances ``a`` [m]."""
        return self.drift * (np.asarray(t, float) - self.t_ref) + \
            self.slope * (np.asarray(a, float) - self.a_ref)

    def to_dict(self) -> dict:
        return {"form": self.form, "drift_n_per_s": self.drift, "slope_n_per_m": self.slope,
                "reference_time_s": self.t_ref, "reference_advance_m": self.a_ref,
                "drift_fitted_n_per_s": self.drift_fitted,
                "drift_fitted_sd_n_per_s": self.drift_sd,
                "slope_fitted_n_per_m": self.slope_fitted,
                "slope_fitted_sd_n_per_m": self.slope_sd, "drag_height_m": self.drag_height}


def _block_means(v: np.ndarray, m: int) -> np.ndarray:
    """Means of consecutive blocks of ``m`` samples (the last block may be shorter)."""
    if m <= 1:
        return np.asarray(v, float)
    return regression.block_means(np.ascontiguousarray(v, float), int(m))


def line_fit(x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """(slope, intercept) of the least-squares line through (x, y), in closed
    form about the means; slope 0 when ``x`` does not vary."""
    xm, ym = float(np.mean(x)), float(np.mean(y))
    dx = x - xm
    sxx = float(dx @ dx)
    slope = float(dx @ (y - ym)) / sxx if sxx > 0 else 0.0
    return slope, ym - slope * xm


def _segment_speed(t: np.ndarray, a: np.ndarray) -> float:
    """Least-squares slope da/dt of one ramp [m/s]."""
    return line_fit(t, a)[0] if np.ptp(t) > 0 else 0.0


def _fit_out_of_contact(X: np.ndarray, y: np.ndarray, speed: np.ndarray, on_app: np.ndarray,
                        h: np.ndarray, sigma: float):
    """Huber fit of ``y`` on ``X``, with the drag column ``speed / (h + h_eff)``
    added when the data show a drag, by the tests of docs/theory.md section
    13.9. Returns (coef, cov, h_eff or None)."""
    scale = sigma if sigma > 0 else None
    coef, cov = robust_lstsq(X, y, scale=scale)
    span = float(np.max(h)) if h.size else 0.0
    if not span > 0 or not np.any(speed[on_app]) or not np.any(speed[~on_app]):
        return coef, cov, None

    h_effs = span * np.geomspace(3e-3, 3.0, 16)
    losses, solved = regression.drag_losses(
        np.ascontiguousarray(X, float), np.ascontiguousarray(y, float), on_app, h, span,
        h_effs, scale or 0.0, _HUBER, 3, 3.0 * sigma if sigma > 0 else 0.0)
    best = min(((s, h_eff) for h_eff, s, ok in zip(h_effs, losses, solved) if ok),
               key=lambda b: b[0], default=None)
    if best is None:  # pragma: no cover - singular normal equations at every height
        return coef, cov, None
    h_eff = best[1]
    q = span / (h + h_eff)
    c, cv = robust_lstsq(np.column_stack([X, q * on_app, q * ~on_app]), y, scale=scale)
    sd = np.sqrt(np.maximum(np.diag(cv)[-2:], 1e-300))
    per_speed = c[-2:] / np.array([np.mean(speed[on_app]), np.mean(speed[~on_app])])
    if not (np.all(np.abs(c[-2:]) >= _SEGMENT_SIGNIFICANCE * sd)
            and np.sign(per_speed[0]) == np.sign(per_speed[1])):
        return coef, cov, None
    Xd = np.column_stack([X, speed * span / (h + h_eff)])
    c, cv = robust_lstsq(Xd, y, scale=scale)
    if abs(c[-1]) < _DRAG_SIGNIFICANCE * math.sqrt(max(cv[-1, -1], 1e-300)):
        return coef, cov, None
    return c[:-1], cv[:-1, :-1], float(h_eff)


def estimate_trend(form: str, *, f: np.ndarray, a: np.ndarray, t: np.ndarray,
                   approach: np.ndarray, retract: np.ndarray, a_nc: float, t_ref: float,
                   a_ref: float, sigma: float, a_nc_retract: float | None = None) -> Trend:
    """Fit the non-contact force (docs/theory.md section 13.9) and return what ``form`` removes.

    ``f``, ``a``, ``t`` are the whole record's force [N], advance [m] and
    time [s]; ``approach``, ``retract`` the indices of the two segments, out
    of contact below the advance ``a_nc`` [m] (``a_nc_retract`` on the
    retract, default ``a_nc``: adhesion holds the tip on the surface past
    the contact point as the stage recedes); ``t_ref``, ``a_ref`` t_c [s]
    and a_c [m]; ``sigma`` the noise level [N].
    """
    if form in ("offset", "none"):
        return Trend(form=form, t_ref=t_ref, a_ref=a_ref)
    app = approach[a[approach] < a_nc]
    ret = retract[a[retract] < (a_nc if a_nc_retract is None else a_nc_retract)]
    if app.size < _MIN_POINTS:
        return Trend(form=form, t_ref=t_ref, a_ref=a_ref, notes=(
            f"baseline: {app.size} approach points out of contact, too few for a slope; "
            "only an offset is fitted",))
    both = ret.size >= _MIN_POINTS and np.ptp(t[ret]) > 0 and np.ptp(a[ret]) > 0
    fit = (_both_segments if both else _one_segment)(f, a, t, app, ret, t_ref, a_ref, sigma,
                                                     form)
    bt, st, bx, sx = fit["slopes"]
    notes = list(fit["notes"])
    drift = slope = 0.0
    if abs(bt) >= _SLOPE_SIGNIFICANCE * st:
        drift = bt
    elif form == "drift" or not both:
        notes.append(f"baseline: drift {bt:.3g} N/s within {_SLOPE_SIGNIFICANCE:g} standard "
                     f"errors ({st:.2g} N/s) of zero: not removed")
    if form == "slope" and both:
        if abs(bx) >= _SLOPE_SIGNIFICANCE * sx:
            slope = bx
        if not drift and not slope:
            notes.append("baseline: neither slope is determined beyond "
                         f"{_SLOPE_SIGNIFICANCE:g} standard errors: not removed")
    return Trend(form=form, drift=drift, slope=slope, drift_fitted=bt, slope_fitted=bx,
                 drift_sd=st, slope_sd=sx, t_ref=t_ref, a_ref=a_ref, drag_height=fit["drag"],
                 notes=tuple(notes))


def _both_segments(f, a, t, app, ret, t_ref, a_ref, sigma, form) -> dict:
    """The non-contact fit over approach and retract (docs/theory.md section 13.9)."""
    # block means of m samples: the trend is smooth, and its fit then costs
    # the same for any record length (the noise of a mean is sigma / sqrt(m))
    m = max(1, int(math.ceil(max(app.size, ret.size) / _MAX_BLOCKS)))
    fb_a, tb_a, ab_a = (_block_means(v[app], m) for v in (f, t, a))
    fb_r, tb_r, ab_r = (_block_means(v[ret], m) for v in (f, t, a))
    na, nr = fb_a.size, fb_r.size
    X = np.column_stack([np.r_[np.ones(na), np.zeros(nr)], np.r_[np.zeros(na), np.ones(nr)],
                         np.r_[tb_a, tb_r] - t_ref, np.r_[ab_a, ab_r] - a_ref])
    speed = np.r_[np.full(na, _segment_speed(t[app], a[app])),
                  np.full(nr, _segment_speed(t[ret], a[ret]))]
    on_app = np.r_[np.ones(na, bool), np.zeros(nr, bool)]
    coef, cov, h_eff = _fit_out_of_contact(
        X, np.r_[fb_a, fb_r], speed / max(float(np.max(np.abs(speed))), 1e-300), on_app,
        np.maximum(a_ref - np.r_[ab_a, ab_r], 0.0), sigma / math.sqrt(m))
    sd = [float(math.sqrt(max(cov[i, i], 0.0))) for i in (2, 3)]
    notes = [] if h_eff is None else [
        f"baseline: viscous drag on the lever fitted beside the drift (effective height "
        f"{h_eff:.3g} m); it is not removed"]
    return {"slopes": (float(coef[2]), sd[0], float(coef[3]), sd[1]), "drag": h_eff,
            "notes": notes}


def _one_segment(f, a, t, app, ret, t_ref, a_ref, sigma, form) -> dict:
    """One segment: time and advance rise together, the slope is one number."""
    X = np.column_stack([np.ones(app.size), t[app] - t_ref])
    coef, cov = robust_lstsq(X, f[app], scale=sigma if sigma > 0 else None)
    bt, st = float(coef[1]), float(math.sqrt(max(cov[1, 1], 0.0)))
    v = _segment_speed(t[app], a[app])
    bx, sx = (bt / v, st / abs(v)) if v else (math.nan, math.nan)
    note = ("baseline: no retract out of contact; the approach's slope is one term, "
            + ("taken as drift" if form == "drift" else "removed as a slope"))
    return {"slopes": (bt, st, bx, sx), "drag": None, "notes": [note]}
