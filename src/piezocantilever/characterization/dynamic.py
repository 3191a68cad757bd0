"""Kelvin-Voigt identification from a dynamic protocol (docs/theory.md section 13).

f = k_s (x - x0) + c_s x': the record is passed through a state-variable
filter F(s) = w_f^2 / (s^2 + 2 zeta w_f s + w_f^2) (zeta = 1/sqrt(2)),
which gives F f, F x and s F x without differentiating noise (the
state-variable filter method; Young, Automatica 17, 23, 1981); then
F f = k_s F x + c_s (s F x) - k_s x0 is linear in (k_s, c_s, k_s x0). The
points kept are those past the filter's start-up transient with a filtered
force above 3 % of its largest (in contact). Residuals of a filtered record
are correlated over about 1 / (w_f dt) samples; the covariance is inflated
by that count, or by the residuals' integrated autocorrelation time when
it is longer.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.signal

from .errors import IdentificationError
from .records import Curve

__all__ = ["identify_kelvin_voigt"]


def _svf(x: np.ndarray, dt: float, wf: float):
    """(F x, s F x) of the state-variable filter, discretised with a
    first-order hold (the record taken as piecewise linear between samples)."""
    num, den = [wf ** 2], [1.0, math.sqrt(2) * wf, wf ** 2]
    sysF = scipy.signal.cont2discrete((num, den), dt, method="foh")
    sysD = scipy.signal.cont2discrete(([wf ** 2, 0.0], den), dt, method="foh")
    fx = scipy.signal.lfilter(np.ravel(sysF[0]), sysF[1], x - x[0]) + x[0]
    dx = scipy.signal.lfilter(np.ravel(sysD[0]), sysD[1], x - x[0])
    return fx, dx


def identify_kelvin_voigt(curve: Curve, options, *, truth=None, filter_hz: float = 2e3,
                          contact_fraction: float = 0.03):
    """Identify k_s, c_s and x0 of a Kelvin-Voigt sample (module docstring).

    ``curve.t`` must be uniform; the tip deflection is the curve's own
    (dynamic or measured) or f / k.
    """
    from .fit import Identification, _failed, _units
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
    m = np.zeros(f.size, bool)
    m[skip:] = True
    m &= Ff > contact_fraction * np.max(Ff)
    info = {"route": curve.route, "force_estimate": curve.force_estimate,
            "deflection": curve.deflection_kind, "base_sign": curve.base_sign,
            "filter_hz": filter_hz, "source": curve.source}
    if m.sum() < 10:
        return _failed(options, curve, f"too few points in contact: {int(m.sum())} (at least "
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
    from .fit import _autocorr_time
    n_corr = max(1.0, 1.0 / (wf * dt), _autocorr_time(res)[0])
    cov = np.linalg.inv(X.T @ X) * (res @ res / dof) * n_corr
    k, c, kx0 = (float(v) for v in coef)
    x0 = kx0 / k
    units = _units("kelvin-voigt", None, None)
    values = {"stiffness": k, "damping": c, "contact_point": x0, "baseline_offset": 0.0,
              "baseline_slope": 0.0}
    unc = {"stiffness": math.sqrt(cov[0, 0]), "damping": math.sqrt(cov[1, 1]),
           "contact_point": math.sqrt(cov[2, 2]) / abs(k), "baseline_offset": 0.0,
           "baseline_slope": 0.0}
    flags = [] if k > 0 and c >= 0 else ["fit_at_bound"]
    d = Fx[m] - x0
    return Identification(
        model="kelvin-voigt", status="ok", segment="whole record", values=values,
        uncertainties=unc, units=units,
        quality={"score": 1.0 - 0.25 * len(flags), "flags": flags,
                 "residual_rms_n": float(np.sqrt(np.mean(res ** 2))),
                 "uncertainty_inflation": math.sqrt(n_corr)},
        fit_range_m=(float(np.min(d)), float(np.max(d))), n_points=int(y.size),
        indentation=d, force=y, fitted=fitted, residuals=res, info=info,
        truth=dict(truth or {}),
        notes=curve.notes + (f"state-variable filter at {filter_hz:.4g} Hz; uncertainties "
                             f"inflated by {n_corr:.3g} for correlated residuals",))
