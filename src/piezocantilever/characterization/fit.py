"""Identification of a contact law from one force curve (docs/theory.md section 13).

The model of the force on a segment and the pipeline, one stage per
function (:func:`_segment`, :func:`_baseline`, :func:`_fit`,
:func:`~piezocantilever.characterization.quality.verdict`, :func:`_report`),
are docs/theory.md section 13.11; the contact laws are
:mod:`piezocantilever.contact`, the trend
:mod:`~piezocantilever.characterization.baseline`, the contact search
:mod:`~piezocantilever.characterization.search`, the lever in series
:class:`~piezocantilever.characterization.problem.SeriesProblem` (section
13.1). The contact-point weighting (the nanite package's ``weight_cp``),
its default width and its Hausman test are sections 13.4 and 13.6 (flags
``weighting_dependent`` and ``weighting_spans_contact``; the width used is
``method.contact_weight_m``); the fit range and the ``hysteresis`` flag are
section 13.11, the other quality flags section 13.6
(:func:`~piezocantilever.characterization.quality.flags_of`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..contact import Hertz
from ..errors import IdentificationError
from .baseline import contact_estimate, estimate_trend, line_fit, noise_level
from .options import FitOptions
from .problem import (SeriesProblem, TipProblem, contact_weights, covariance, polish,
                      sensitivity)
from .quality import NOISE_FLOOR, RISE_LEVELS, flags_of, hysteresis, score, verdict
from .records import Curve
from .result import Identification, failed, units_for
from .search import first_contact, profile_fit, rise_index, weighted_fit
from .segments import Segments, split_segments

__all__ = ["identify_curve"]

# the retract is out of contact this many contact depths before the contact
# estimate (adhesion holds the tip on the surface past it)
_RETRACT_MARGIN = 0.2


@dataclass
class _Segment:
    """Stage 1: the fitted segment, far to deepest."""

    segs: Segments
    idx: np.ndarray  # indices into the record
    f_raw: np.ndarray  # [N]
    a: np.ndarray  # advance [m]
    sigma: float  # noise level [N]
    t_all: np.ndarray  # time of the whole record [s] (or sample index)


@dataclass
class _Base:
    """Stage 2: the segment with its trend removed."""

    f: np.ndarray  # force less trend [N]
    x: np.ndarray  # tip position [m]
    w: np.ndarray  # tip deflection [m]
    c: int  # contact estimate
    a_c: float  # advance there [m]
    b_init: float  # offset out of contact [N]
    offset: bool  # b0 fitted
    x_rise: float
    trend: object
    T_all: np.ndarray  # the removed trend over the record [N]


@dataclass
class _Fit:
    """Stage 3: the estimate."""

    prob: object
    p: np.ndarray
    at_bound: bool
    keep: np.ndarray
    x0: float  # reported contact point [m]
    b0: float
    x: np.ndarray  # tip positions at the fitted offset [m]
    width: float
    weighting_z: float
    n_contact: int


def identify_curve(curve: Curve, options: FitOptions, *, truth: dict | None = None,
                   raise_on_failure: bool = False) -> Identification:
    """Identify the contact law of one curve (docs/theory.md section 13.11); ``truth``
    (true parameters) is reported beside the identified ones, and
    ``raise_on_failure`` raises :class:`IdentificationError` with the reason
    instead of returning a failed :class:`Identification`.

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


def _identify_law(curve: Curve, opts: FitOptions) -> Identification:
    law = opts.law()
    info = {"route": curve.route, "force_estimate": curve.force_estimate,
            "deflection": curve.deflection_kind, "base_sign": curve.base_sign,
            "contact_method": opts.contact, "baseline": opts.baseline,
            "baseline_fit": opts.baseline_fit, "cantilever_stiffness_n_per_m": curve.stiffness,
            "geometry": law.geometry(), "poisson": opts.poisson}
    if curve.position is not None:
        info["position_m"] = list(curve.position)
    notes = []
    seg = _segment(curve, opts, info, notes)
    if isinstance(seg, Identification):
        return seg
    base = _baseline(curve, opts, law, seg, info, notes)
    if isinstance(base, Identification):
        return base
    fit = _fit(curve, opts, law, seg, base, info)
    if isinstance(fit, Identification):
        return replace(fit, notes=tuple(notes) + fit.notes)
    return _report(curve, opts, law, seg, base, fit, info, notes)


def _segment(curve: Curve, opts: FitOptions, info: dict, notes: list):
    """Stage 1 (docs/theory.md section 13.11): a :class:`_Segment` or a failed result."""
    t_all = curve.t if curve.t is not None else np.arange(curve.n, dtype=float)
    if curve.t is None and opts.baseline == "drift":
        notes.append("no time column: the sample index stands for time in the drift")
    segs = split_segments(curve.advance, curve.segment, source=curve.source)
    info["segmentation"] = segs.method
    idx = segs.indices(opts.segment)
    idx = idx[::-1] if opts.segment == "retract" else idx
    if idx.size < 20:
        return failed(opts, curve, f"the {opts.segment} segment has {idx.size} points "
                      f"(at least 20 needed)", info=info, flags=["too_few_points"])
    # the segment runs from far to its deepest point
    i_deep = int(np.argmax(curve.advance[idx]))
    idx = idx[:i_deep + 1]
    f_raw = curve.force[idx]
    span = float(np.ptp(f_raw)) if f_raw.size else 0.0
    # the noise's standard deviation (its white level times the estimate's scale)
    sigma = max(noise_level(f_raw) * curve.noise_scale, NOISE_FLOOR * span,
                NOISE_FLOOR * float(np.max(np.abs(f_raw))), 1e-30)
    info["noise_n"] = sigma
    return _Segment(segs=segs, idx=idx, f_raw=f_raw, a=curve.advance[idx], sigma=sigma,
                    t_all=t_all)


def _baseline(curve: Curve, opts: FitOptions, law, seg: _Segment, info: dict, notes: list):
    """Stage 2 (docs/theory.md section 13.11): a :class:`_Base` or a failed result."""
    f_raw, a, sigma = seg.f_raw, seg.a, seg.sigma
    c = first_contact(law, opts.contact, f_raw, a, sigma, curve.stiffness)
    if c is None:
        return failed(opts, curve, f"no contact reached: the force does not rise "
                      f"{RISE_LEVELS:g} noise levels ({RISE_LEVELS * sigma:.3g} N) above "
                      f"the baseline before the deepest point", info=info,
                      flags=["no_contact"], notes=notes)
    a_c = float(a[c])
    a_nc = a_c - 0.1 * max(float(a[-1]) - a_c, 0.0)
    approach, retract = seg.segs.indices("approach"), seg.segs.indices("retract")
    if seg.segs.has_dwell:
        # no drift is carried across a dwell: the segment's own trend
        own = approach if opts.segment == "approach" else retract
        approach, retract = own, np.zeros(0, int)
        notes.append("baseline: a dwell separates approach and retract; the trend is fitted "
                     f"on the {opts.segment} alone and not carried across the dwell")
    trend = estimate_trend(opts.baseline, f=curve.force, a=curve.advance, t=seg.t_all,
                           approach=approach, retract=retract, a_nc=a_nc,
                           t_ref=float(seg.t_all[seg.idx[c]]), a_ref=a_c, sigma=sigma,
                           a_nc_retract=a_c - _RETRACT_MARGIN * max(float(a[-1]) - a_c, 0.0))
    notes.extend(trend.notes)
    T_all = trend(seg.t_all, curve.advance)
    if seg.segs.has_dwell:
        # shown over the record, held at the fitted segment's last value elsewhere
        lo, hi = getattr(seg.segs, opts.segment)
        T_all[:lo] = T_all[lo]
        T_all[hi:] = T_all[hi - 1]
    f = f_raw - T_all[seg.idx]
    c2 = contact_estimate(f, a, sigma, stiffness=curve.stiffness)
    c = c if c2 is None else c2
    pre = a < a_nc
    b_sep = float(np.median(f[pre])) if pre.sum() >= 3 else float(np.median(f[:max(3, c)]))
    b_init = 0.0 if opts.baseline == "none" else b_sep
    w = deflection(curve, seg.idx, f, b_init)
    x = a - w
    info["contact_estimate_m"] = float(x[c])
    # the contact point cannot lie past the point from which the force stays
    # above half its rise up to the deepest point
    x_rise = float(x[rise_index(f - b_init, c)])
    return _Base(f=f, x=x, w=w, c=c, a_c=a_c, b_init=b_init,
                 offset=opts.baseline != "none" and opts.baseline_fit == "joint",
                 x_rise=x_rise, trend=trend, T_all=T_all)


def _select(x: np.ndarray, x0: float, opts: FitOptions) -> np.ndarray:
    lo, hi = opts.fit_range or (None, None)
    d = x - (0.0 if opts.absolute_range else x0)
    return (d >= (-np.inf if lo is None else lo)) & (d <= (np.inf if hi is None else hi))


def _weighting_z(prob: TipProblem, p: np.ndarray, width: float, lo: float, hi: float):
    """Hausman's z of the weighted estimate ``p`` against the unweighted fit
    near it (docs/theory.md section 13.6), in the stated uncertainties (correlated
    residuals inflate both)."""
    if not (width > 0 and p[0] > 0):
        return 0.0
    cov_w = covariance(prob, p)
    flat = prob.unweighted()
    span = 4.0 * width
    pu, _ = profile_fit(flat, max(lo, p[1] - span), min(hi, p[1] + span), n_grid=24)
    cov_u = covariance(flat, pu)
    v_w, v_u = cov_w.cov[0, 0], cov_u.cov[0, 0]
    den = np.sqrt(max(v_w - v_u, 0.1 * v_w)) if v_w > 0 else 0.0
    return float(abs(p[0] - pu[0]) / den) if den > 0 else 0.0


def _tip_fit(opts: FitOptions, law, base: _Base):
    """The fit in the tip position over the fit range: (prob, p, at_bound,
    keep, width, z) or None when too few points are left."""
    x, x0 = base.x, float(base.x[base.c])
    f = base.f - (0.0 if base.offset else base.b_init)
    res = None
    for _ in range(3 if opts.fit_range is not None else 1):
        keep = _select(x, x0, opts)
        if keep.sum() < 10:
            break
        prob = TipProblem(law, x[keep], f[keep], base.offset)
        lo, hi = float(np.min(prob.x)), min(float(np.max(prob.x)), base.x_rise)
        p, at_bound, width = weighted_fit(prob, min(max(x0, lo), hi), opts.weight_width,
                                          lo, hi)
        z = _weighting_z(prob, p, width, lo, hi)
        x0 = float(p[1])
        res = (prob, p, at_bound, keep, width, z)
    return res


def _fit(curve: Curve, opts: FitOptions, law, seg: _Segment, base: _Base, info: dict):
    """Stage 3 (docs/theory.md section 13.11): a :class:`_Fit` or a failed result."""
    tip = _tip_fit(opts, law, base)
    n_in = int(np.sum(tip[3] & (base.x > tip[1][1]))) if tip is not None else 0
    if tip is None or n_in < 10:
        return failed(opts, curve, f"too few points in contact: {n_in} in the fit range "
                      f"(at least 10 needed)", info=info, flags=["too_few_contact_points"])
    prob, p, at_bound, keep, width, z = tip
    info["contact_weight_m"], info["weighting_test_z"] = width, z
    b0 = float(p[2]) if base.offset else base.b_init
    fit = _Fit(prob=prob, p=p, at_bound=at_bound, keep=keep, x0=float(p[1]), b0=b0, x=base.x,
               width=width, weighting_z=z, n_contact=n_in)
    if curve.deflection_kind == "measured" or not p[0] > 0:
        return fit  # the tip position is measured: its noise is not the force's
    # the lever in series, in the coordinates of the fitted offset (it moves
    # the tip position by (b0 - b_init) / k)
    k_c = curve.stiffness
    f = base.f - (0.0 if base.offset else base.b_init)
    u = seg.a - (base.w - (base.f - base.b_init) / k_c)
    sprob = SeriesProblem(law, u[keep], f[keep], base.offset, k_c)
    p_s = np.array(p, float)
    p_s[1] = p[1] + (b0 - base.b_init) / k_c
    # x0 lies before the advance at which the force has risen; below the
    # segment's start it may lie when the record starts in contact
    hi = max(float(u[rise_index(base.f - base.b_init, base.c)]), p_s[1])
    u0 = float(np.min(u[keep]))
    lo = min(u0 - (hi - u0), p_s[1])
    for _ in range(4):
        sprob.w = contact_weights(sprob.indentation(p_s), 0.0, width)
        q, at_bound = polish(sprob, p_s, lo, hi)
        moved = abs(q[1] - p_s[1])
        p_s = q
        if width <= 0 or moved <= 1e-2 * width:
            break
    b0 = float(p_s[2]) if base.offset else base.b_init
    return replace(fit, prob=sprob, p=p_s, at_bound=at_bound, x0=float(p_s[1]), b0=b0,
                   x=base.x + (b0 - base.b_init) / k_c,
                   n_contact=int(np.sum(sprob.indentation(p_s) > 0)))


def deflection(curve: Curve, idx, f, base):
    """w_L [m] on the points ``idx``, force ``f`` [N] with baseline ``base`` [N] removed."""
    if curve.deflection is None:
        return (f - base) / curve.stiffness
    if curve.deflection_kind == "measured":
        return curve.deflection[idx]
    return curve.deflection[idx] - base / curve.stiffness


def _values(opts: FitOptions, law, fit: _Fit, sd: np.ndarray, trend) -> tuple[dict, dict]:
    M = float(fit.p[0])
    values = {law.parameter: M, "contact_point": fit.x0, "baseline_offset": fit.b0,
              "baseline_slope": trend.slope}
    unc = {law.parameter: float(sd[0]), "contact_point": float(sd[1]),
           "baseline_offset": float(sd[2]) if sd.size > 2 else None,
           "baseline_slope": trend.slope_sd if trend.slope else None}
    if law.parameter == "reduced_modulus" and opts.poisson is not None:
        nu2 = 1.0 - float(opts.poisson) ** 2
        values["youngs_modulus"] = M * nu2
        unc["youngs_modulus"] = float(sd[0]) * nu2
    units = units_for(opts.model, law, opts.poisson)
    return {k: values.get(k) for k in units}, {k: unc.get(k) for k in units}


def _baseline_shape(fc, x, a, x0, a_c, keep):
    """(spread, tilt) [N] of the force out of contact, or None with too few points."""
    out = x < x0 - 0.1 * max(float(np.max(x)) - x0, 0.0)
    if out.sum() < 10:
        return None, int(np.sum(out & keep))
    slope, intercept = line_fit(a[out] - a_c, fc[out])
    tilt = abs(slope) * float(np.ptp(a[out]))
    spread = float(np.std(fc[out] - (slope * (a[out] - a_c) + intercept)))
    return (spread, tilt), int(np.sum(out & keep))


def _retract_hysteresis(curve, seg, law, fit, base_rec, d_max):
    if seg.segs.has_dwell:
        return None
    ridx = seg.segs.indices("retract")
    if ridx.size < 20:
        return None
    f = curve.force[ridx] - base_rec[ridx]
    d = curve.advance[ridx] - deflection(curve, ridx, curve.force[ridx], base_rec[ridx]) - fit.x0
    return hysteresis(d, f, law, float(fit.p[0]), d_max)


def _trend_sd(cv, seg: _Segment, base: _Base, fit: _Fit) -> np.ndarray:
    """The standard errors (n_p,) with those of the removed trend's slopes
    added (:func:`~piezocantilever.characterization.problem.sensitivity`):
    the trend is fixed before the fit, and its error moves the estimate."""
    cov = cv.cov.copy()
    tr = base.trend
    t = seg.t_all[seg.idx][fit.keep] - tr.t_ref
    a = seg.a[fit.keep] - tr.a_ref
    for slope, sd, v in ((tr.drift, tr.drift_sd, t), (tr.slope, tr.slope_sd, a)):
        if slope and np.isfinite(sd):
            g = sensitivity(fit.prob, fit.p, -v)
            cov += np.outer(g, g) * sd ** 2
    return np.sqrt(np.clip(np.diag(cov), 0.0, None))


def _report(curve, opts, law, seg: _Segment, base: _Base, fit: _Fit, info, notes):
    """Stage 5 (docs/theory.md section 13.11): the rule of 13.6, uncertainties, flags, result."""
    cv = covariance(fit.prob, fit.p)
    d_fit = fit.prob.x_at(fit.p) - fit.x0
    fc_fit = fit.prob.f - (fit.b0 if base.offset else 0.0)
    fc = base.f - fit.b0
    sd = _trend_sd(cv, seg, base, fit)
    deny = verdict(law=law, M=float(fit.p[0]), sd_M=float(sd[0]), d=d_fit, f=fc_fit,
                   x=fit.prob.x_at(fit.p), a=seg.a[fit.keep], fc=fc, k=curve.stiffness,
                   sigma=seg.sigma, n_contact=fit.n_contact)
    if deny is not None:
        flags = [deny[0]] + (["fit_at_bound"] if fit.at_bound else [])
        return failed(opts, curve, deny[1], info=info, flags=flags, notes=notes)
    values, unc = _values(opts, law, fit, sd, base.trend)
    info["trend"] = base.trend.to_dict()
    resid, w2 = cv.residuals, cv.weights ** 2
    shape, n_base = _baseline_shape(fc, fit.x, seg.a, fit.x0, base.a_c, fit.keep)
    quality = {"noise_n": seg.sigma, "residual_rms_n": float(np.sqrt(np.mean(resid ** 2))),
               "weighted_residual_rms_n": float(np.sqrt(np.sum(w2 * resid ** 2)
                                                        / max(np.sum(w2), 1e-300))),
               "residual_lag1_correlation": cv.rho1, "uncertainty_inflation": cv.tau ** 0.5,
               "n_contact": fit.n_contact, "n_baseline": n_base,
               "relative_uncertainty": float(sd[0] / fit.p[0]),
               "rise_noise_levels": float(np.max(law.force(d_fit, fit.p[0]))) / seg.sigma}
    if shape is not None:
        quality["baseline_spread_n"], quality["baseline_tilt_n"] = shape
    d_max = float(np.max(d_fit))
    flags = flags_of(quality=quality, sigma=seg.sigma, at_bound=fit.at_bound,
                     n_contact=fit.n_contact, rho1=cv.rho1, n_fit=resid.size,
                     deep=isinstance(law, Hertz) and d_max > 0.1 * law.tip_radius,
                     weighting_z=fit.weighting_z, depth=d_max, width=fit.width,
                     baseline=shape)
    base_rec = base.T_all + fit.b0
    hyst = _retract_hysteresis(curve, seg, law, fit, base_rec, d_max)
    if hyst is not None:
        quality["hysteresis"] = hyst
        if hyst > 0.2:
            flags.append("hysteresis")
    quality["score"], quality["flags"] = score(flags), flags
    off = fit.b0 if base.offset else 0.0
    fitted, f_meas = fit.prob.model(fit.p) - off, fit.prob.f - off
    w_rec = deflection(curve, np.arange(curve.n), curve.force, base_rec)
    info["n_fit_points"] = int(resid.size)
    in_fit = np.zeros(curve.n, bool)
    in_fit[seg.idx[fit.keep]] = True
    d_law = np.linspace(min(float(np.min(d_fit)), 0.0), d_max, 300)
    return Identification(
        model=opts.model, status="ok", segment=opts.segment, values=values,
        uncertainties=unc, units=units_for(opts.model, law, opts.poisson), quality=quality,
        fit_range_m=(float(np.min(d_fit)), d_max), n_points=int(resid.size),
        indentation=d_fit, force=f_meas, fitted=fitted, residuals=f_meas - fitted,
        curve={"indentation": curve.advance - w_rec - fit.x0, "force": curve.force - base_rec,
               "baseline": base_rec, "segment": seg.segs.labels(curve.n),
               "in_fit": in_fit,
               "law_indentation": d_law, "law_force": law.force(d_law, fit.p[0])},
        info=dict(info, source=curve.source), notes=tuple(notes) + tuple(curve.notes))
