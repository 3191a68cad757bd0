"""Kelvin-Voigt identification from a dynamic protocol (docs/theory.md
sections 13.2, 13.4 and 13.12).

f = k_s (x - x0) + c_s x', identified through a state-variable filter F(s)
applied to force and position, in which the law is linear in (k_s, c_s,
k_s x0) (section 13.2). The points kept, the covariance's inflation for the
filter's correlation and the triangle hold's model error added in
quadrature (:func:`_hold_error`) are docs/theory.md section 13.12.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import IdentificationError
from .problem import autocorr_time
from .records import Curve
from .result import Identification, failed, units_for

__all__ = ["identify_kelvin_voigt"]


def _svf(x: np.ndarray, dt: float, wf: float):
    """(F x, s F x) of the state-variable filter, each (n,): the filter's
    states (y, y') of y'' + sqrt(2) w_f y' + w_f^2 y = w_f^2 x, discretised
    by :meth:`~piezocantilever.models.LinearModel.discretize` with the
    triangle hold (the record taken as piecewise linear between samples,
    docs/theory.md section 10), run from rest on x - x[0]."""
    from ..models.simulate import run_discrete
    from ..models.statespace import LinearModel
    lm = LinearModel(A=np.array([[0.0, 1.0], [-wf ** 2, -math.sqrt(2) * wf]]),
                     B=np.array([[0.0], [wf ** 2]]), C=np.eye(2), D=np.zeros((2, 1)),
                     input_names=("x",), output_names=("Fx", "sFx"),
                     state_names=("y", "y_rate"), name="state-variable filter")
    y, _ = run_discrete(lm.discretize(dt, hold="triangle"), (x - x[0])[None, :])
    return y[0] + x[0], y[1]


def identify_kelvin_voigt(curve: Curve, options, *, truth=None, filter_hz: float = 2e3,
                          contact_fraction: float = 0.03):
    """Identify k_s, c_s and x0 of a Kelvin-Voigt sample (docs/theory.md section 13.12).

    ``curve.t`` must be uniform; the tip deflection is the curve's own
    (dynamic or measured) or f / k.
    """
    if curve.t is None:
        raise IdentificationError(f"{curve.source}: the Kelvin-Voigt model needs uniform "
                                  f"time samples")
    t = curve.t
    dt = float((t[-1] - t[0]) / (t.size - 1))
    f = curve.force
    w = curve.deflection if curve.deflection is not None else f / curve.stiffness
    x = curve.advance - w
    wf = 2 * math.pi * filter_hz
    Ff, _ = _svf(f, dt, wf)
    Fx, sFx = _svf(x, dt, wf)
    skip = int(10.0 / (wf * dt)) + 1  # filter start-up transient
    m = (np.arange(f.size) >= skip) & (Ff > contact_fraction * np.max(Ff))
    info = {"route": curve.route, "force_estimate": curve.force_estimate,
            "deflection": curve.deflection_kind, "base_sign": curve.base_sign,
            "filter_hz": filter_hz, "source": curve.source}
    if m.sum() < 10:
        return failed(options, curve, f"too few points in contact: {int(m.sum())} (at least "
                       f"10 needed)", info=info, flags=["too_few_contact_points"])
    X = np.column_stack([Fx[m], sFx[m], -np.ones(m.sum())])
    y = Ff[m]
    coef, *_ = np.linalg.lstsq(X, y, rcond=None)
    fitted = X @ coef
    res = y - fitted
    dof = max(y.size - 3, 1)
    # the filter correlates the residuals over about 1 / (w_f dt) samples; the
    # residuals' own integrated autocorrelation time (docs/theory.md section
    # 13.4) when it is longer
    n_corr = max(1.0, 1.0 / (wf * dt), autocorr_time(res)[0])
    cov = np.linalg.inv(X.T @ X) * (res @ res / dof) * n_corr
    k, c, kx0 = (float(v) for v in coef)
    x0 = kx0 / k
    # the force estimated through the sampled model's triangle hold
    # (docs/theory.md section 13.4): its gain and phase errors, (omega dt)^2 / 12 each
    omega, eps, sd_model = _hold_error(Fx[m], sFx[m], dt, k, c) \
        if curve.force_estimate == "dynamic" else (math.nan, 0.0, (0.0, 0.0))
    units = units_for("kelvin-voigt", None, None)
    values = {"stiffness": k, "damping": c, "contact_point": x0, "baseline_offset": 0.0,
              "baseline_slope": 0.0}
    unc = {"stiffness": math.hypot(math.sqrt(cov[0, 0]), sd_model[0]),
           "damping": math.hypot(math.sqrt(cov[1, 1]), sd_model[1]),
           "contact_point": math.sqrt(cov[2, 2]) / abs(k), "baseline_offset": 0.0,
           "baseline_slope": 0.0}
    flags = [] if k > 0 and c >= 0 else ["fit_at_bound"]
    d = Fx[m] - x0
    return Identification(
        model="kelvin-voigt", status="ok", segment="whole record", values=values,
        uncertainties=unc, units=units,
        quality={"score": 1.0 - 0.25 * len(flags), "flags": flags,
                 "residual_rms_n": float(np.sqrt(np.mean(res ** 2))),
                 "uncertainty_inflation": math.sqrt(n_corr),
                 "hold_error_relative": eps, "record_frequency_hz": omega / (2 * math.pi),
                 "stiffness_model_sd": sd_model[0], "damping_model_sd": sd_model[1]},
        fit_range_m=(float(np.min(d)), float(np.max(d))), n_points=int(y.size),
        indentation=d, force=y, fitted=fitted, residuals=res, info=info,
        truth=dict(truth or {}),
        notes=curve.notes + (f"state-variable filter at {filter_hz:.4g} Hz; uncertainties "
                             f"inflated by {math.sqrt(n_corr):.3g} (the square root of the {n_corr:.3g} "
                             "correlated residuals per independent one)",)
        + ((f"the force estimate's hold error {eps:.3g} (gain and phase, at the record's "
            f"{omega / (2 * math.pi):.4g} Hz) added to the uncertainties",) if eps else ()))


def _hold_error(Fx: np.ndarray, sFx: np.ndarray, dt: float, k: float, c: float):
    """(omega, eps, (sd_k, sd_c)): the model error of a force estimated
    through a triangle hold, from the fitted points' filtered motion
    (docs/theory.md sections 13.4 and 13.12)."""
    xc = Fx - np.mean(Fx)
    vc = sFx - np.mean(sFx)
    den = float(xc @ xc)
    omega = math.sqrt(float(vc @ vc) / den) if den > 0 else 0.0
    if not omega > 0:
        return 0.0, 0.0, (0.0, 0.0)
    eps = (omega * dt) ** 2 / 12.0
    return omega, eps, (eps * math.hypot(k, omega * c), eps * math.hypot(c, k / omega))
