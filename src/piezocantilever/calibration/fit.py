"""Fitting the parameters that are never known well to measured data
(docs/theory.md section 12: the models, their log residuals, the Gamma bias
of averaged periodograms, the weights, the covariance and the
identifiability screen).

The parameters that can be fitted (``fit=``) are those of the registry
:data:`piezocantilever.calibration.parameters.PARAMETERS` (thickness,
youngs_modulus, offset, gauge, tip_mass) and the modal quality factors q1,
q2, ...; the problem (data, parameter map, aligned start) is built by
:mod:`piezocantilever.calibration.problem`.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import least_squares
from scipy.special import digamma

from ..errors import CalibrationError
from ..parameters import Sensor
from ..progress import progress
from ..readout.piezoresistor import static_sensitivity
from .data import FRFData, StaticData, ThermalData
from .parameters import calibration_parameter
from .problem import Problem, build_problem
from .result import CalibrationResult, FittedParameter, frf_model, thermal_model

__all__ = ["CalibrationError", "FittedParameter", "CalibrationResult", "calibrate"]


def calibrate(sensor: Sensor, *, static: StaticData | None = None,
              frf: FRFData | None = None, thermal: ThermalData | None = None,
              fit=("thickness", "offset"), temperature: float = 300.0,
              n_modes: int | None = None, rank_tol: float = 1e-6) -> CalibrationResult:
    """Fit ``fit`` parameters of ``sensor`` to any combination of data sets.

    Parameters
    ----------
    sensor : Sensor
        The nominal cantilever; parameters not fitted keep its values.
    static, frf, thermal : StaticData, FRFData, ThermalData, optional
        At least one data set.
    fit : sequence of str or comma-separated str
        Names from the module docstring.
    temperature : float
        Temperature [K] of the thermal spectrum.
    n_modes : int, optional
        Modes of the DPM; default: every mode up to 1.5 times the highest
        measured frequency, plus two.
    rank_tol : float
        Relative singular value below which a direction is not identifiable.

    Returns
    -------
    CalibrationResult

    Notes
    -----
    A progress bar (:func:`piezocantilever.progress.progress`) counts the
    model evaluations while the fit runs.
    """
    problem = build_problem(sensor, static=static, frf=frf, thermal=thermal, fit=fit,
                            temperature=temperature, n_modes=n_modes, rank_tol=rank_tol)
    # the work is in the model evaluations (each least-squares step and each column
    # of a Jacobian is one): a bar counts them, as their number is not known ahead
    with progress(desc="calibrate", unit="evaluation") as bar:
        state = _Fit(problem, bar)
        state.screen_start()
        state.fit_free()
    return state.report()


class _Fit:
    """Stage 2 of :func:`calibrate`: the residuals of every data set and each
    set's noise level, the free and the held parameters (and why each is held)
    and the current point ``x`` (theta of every name of the problem)."""

    def __init__(self, pb: Problem, bar) -> None:
        self.pb, self.bar = pb, bar
        static, k = pb.static, None if pb.thermal is None else pb.thermal.averages
        given = static is not None and static.sigma is not None  # kept, not estimated
        self.sig = {"static": static.sigma if given else 1e-3 * pb.vscale, "frf": 0.01,
                    "thermal": 0.1}
        self.estimate = {"static": not given, "frf": True, "thermal": True}
        self.log_bias = 0.0 if k is None else float(digamma(k) - math.log(k))
        self.free, self.x = list(pb.names), pb.theta.copy()
        self.held, self.reasons, self.partners_of = {}, {}, {}
        self.result = None

    @property
    def idx(self) -> list:
        """The positions of the free parameters among the problem's names."""
        return [self.pb.names.index(n) for n in self.free]

    def raw(self, th) -> dict:
        """The unweighted residuals of each data set at ``th`` (the free thetas)."""
        pb = self.pb
        full = dict(self.held)
        full.update(zip(self.free, th))
        s = pb.mp.sensor(np.array([full[n] for n in pb.names]))
        out = {}
        if pb.static is not None:
            v0 = full.get("voltage_offset", 0.0) * pb.vscale
            out["static"] = static_sensitivity(s) * pb.static.force + v0 - pb.static.voltage
        if pb.frf is not None:
            r = frf_model(s, pb.frf, pb.n_modes) / pb.frf.response
            out["frf"] = np.concatenate([np.log(np.abs(r)), np.angle(r)])
        if pb.thermal is not None:
            fl = full.get("noise_floor", 1.0) * pb.floor0
            out["thermal"] = np.log(thermal_model(s, pb.thermal, pb.n_modes, pb.temperature,
                                                   fl) / pb.thermal.psd) + self.log_bias
        return out

    def weighted(self, th) -> np.ndarray:
        self.bar.update(1)
        return np.concatenate([r / self.sig[k] for k, r in self.raw(th).items()])

    def jacobian(self, th) -> np.ndarray:
        return jacobian(self.weighted, th, self.pb.lb[self.idx], self.pb.ub[self.idx])

    def reweight(self, th, *, dof: bool) -> None:
        """Each estimated noise level from its own residuals (with the degrees of
        freedom the fit took, when ``dof``)."""
        rk = self.raw(th)
        m_tot = sum(r.size for r in rk.values())
        for k, r in rk.items():
            if self.estimate[k]:
                n = max(r.size - len(self.free) * r.size / m_tot, 1.0) if dof else r.size
                self.sig[k] = max(float(np.sqrt(np.sum(r ** 2) / n)), 1e-300)

    def hold(self, name: str, reason: str, partners=None) -> bool:
        """Hold ``name`` at its nominal value; True while physical parameters stay free."""
        pb = self.pb
        if partners is not None:
            self.partners_of[name] = partners
        self.reasons[name] = reason
        self.held[name] = float(pb.theta_nominal[pb.names.index(name)])
        self.free.remove(name)
        return bool([n for n in self.free if n not in pb.nuis])

    def screen_start(self) -> None:
        """Hold what the data barely see at the starting point (else noise moves it)."""
        while True:
            x = self.x[self.idx]
            found = screen(self.jacobian(x), x, self.free, self.pb.nuis, self.pb.rank_tol)
            if found is None or not self.hold(*found):
                return

    def least_squares(self, x0, **kw):
        idx = self.idx
        return least_squares(self.weighted, x0, bounds=(self.pb.lb[idx], self.pb.ub[idx]),
                             method="trf", **kw)

    def fit_free(self) -> None:
        """Fit, re-weight, refit; hold the least identifiable parameter and repeat
        until every free one is determined (docs/theory.md section 12.5)."""
        pb, tight = self.pb, dict(xtol=1e-12, ftol=1e-12, gtol=1e-12)
        for _attempt in range(len(pb.names) + 1):
            if not [n for n in self.free if n not in pb.nuis]:
                break
            idx = self.idx
            for dof, scale in ((False, {"x_scale": 1.0}), (True, {})):  # fit, re-weight, refit
                res = self.least_squares(self.x[idx], max_nfev=400 * len(idx), **scale, **tight)
                self.x[idx] = res.x
                self.reweight(res.x, dof=dof)
            J = self.jacobian(res.x)
            verdict = screen(J, res.x, self.free, pb.nuis, pb.rank_tol)
            if verdict is None:
                self.result = (res, J, np.linalg.inv(J.T @ J))
                return
            if not self.hold(*verdict):
                break
        if self.result is None:  # nothing left to fit
            n = len(self.free)
            res = self.least_squares(self.x[self.idx]) if self.free else None
            self.result = (res, np.zeros((0, n)), np.full((n, n), np.nan))

    def report(self) -> CalibrationResult:
        """Stage 3: the physical values, their covariance and the result."""
        pb, (res, _, cov) = self.pb, self.result
        free, held, names, nuis, idx = self.free, self.held, pb.names, pb.nuis, self.idx
        final = np.array(self.x)
        for n, v in held.items():
            final[names.index(n)] = v
        if res is not None:
            final[idx] = res.x
        # physical covariance: T cov T^T, T = d physical / d theta (free columns)
        T = jacobian(lambda t: pb.mp.physical(_with(final, idx, t)), final[idx], pb.lb[idx],
                     pb.ub[idx])
        pcov = T @ cov @ T.T
        pval = pb.mp.physical(final)
        pstd = np.sqrt(np.clip(np.diag(pcov), 0, None))
        fidx = [free.index(n) for n in free if n not in nuis]
        sub = pcov[np.ix_(fidx, fidx)]
        d = np.sqrt(np.clip(np.diag(sub), 1e-300, None))
        data = {k: v for k, v in (("static", pb.static), ("frf", pb.frf),
                                  ("thermal", pb.thermal)) if v is not None}
        return CalibrationResult(
            parameters=tuple(self.parameters(final, pval, pstd)),
            correlation=sub / np.outer(d, d),
            correlation_names=tuple(n for n in free if n not in nuis),
            nuisance={n: (float(pval[names.index(n)]), float(pstd[free.index(n)]))
                      for n in nuis if n in free},
            residuals=self.raw(final[idx]) if free else {},
            sigma={k: float(np.mean(self.sig[k])) for k in data}, sensor=pb.mp.sensor(final),
            nominal_sensor=pb.mp.nominal, n_modes=pb.n_modes, temperature=pb.temperature,
            success=bool(res is not None and res.success),
            message="no parameter could be determined from these data" if res is None
            else str(res.message), data=data, notes=tuple(pb.notes))

    def parameters(self, final, pval, pstd) -> list:
        """One :class:`FittedParameter` per asked-for parameter, held ones included."""
        pb = self.pb
        nominal_phys = pb.mp.physical(pb.theta_nominal)
        confounded_with_held = {n: [h for h in self.held if n in self.partners_of.get(h, ())]
                                for n in self.free}
        params = []
        for n in pb.phys:
            i = pb.names.index(n)
            unit = calibration_parameter(n).unit
            if n in self.held:
                params.append(FittedParameter(n, unit, float(nominal_phys[i]), None, None,
                                              False, self.reasons[n] + "; held at its nominal "
                                              "value"))
                continue
            note = ""
            if confounded_with_held.get(n):
                note = ("determined only given " + ", ".join(confounded_with_held[n])
                        + " at the nominal value")
            if _at_bound(final[i], pb.lb[i]) or _at_bound(final[i], pb.ub[i]):
                note = (note + "; " if note else "") + "at its bound: uncertainty not meaningful"
            params.append(FittedParameter(n, unit, float(nominal_phys[i]), float(pval[i]),
                                          float(pstd[self.free.index(n)]), True, note))
        return params


def _at_bound(value: float, bound: float) -> bool:
    return bool(np.isfinite(bound) and abs(value - bound) < 1e-9 * max(1.0, abs(bound)))


def _with(base: np.ndarray, idx, t) -> np.ndarray:
    out = np.array(base, float)
    out[idx] = t
    return out


# -- which parameters the data determine: numerical Jacobians and the identifiability
# screen (docs/theory.md section 12.5)
def jacobian(fun, x, lb, ub, step: float = 1e-6) -> np.ndarray:
    """Central differences, one-sided at a bound; shape (n_residuals, n_params)."""
    x = np.asarray(x, float)
    J = np.empty((np.asarray(fun(x)).size, x.size))
    for j in range(x.size):
        h = step * max(1.0, abs(x[j]))
        up, dn = x.copy(), x.copy()
        up[j] = x[j] + h if x[j] + h <= ub[j] else x[j]
        dn[j] = x[j] - h if x[j] - h >= lb[j] else x[j]
        J[:, j] = (np.asarray(fun(up)) - np.asarray(fun(dn))) / (up[j] - dn[j])
    return J


def screen(J, theta, free, nuisance, tol):
    """(name, reason, partners) of a parameter to hold, judged from J, or None."""
    drop = unidentifiable(J, free, nuisance, tol)
    if drop is not None:
        n, partners = drop
        return n, "not identifiable from these data" + (
            f": confounded with {', '.join(partners)}" if partners
            else ": the data do not depend on it"), partners
    # vague: the uncertainty exceeds the value (one theta unit for a parameter that
    # may be zero, a tip mass)
    std = np.sqrt(np.diag(np.linalg.inv(J.T @ J)))
    weak = [(n, sd / max(abs(t), 1e-300)) for n, t, sd in zip(free, theta, std)
            if n not in nuisance and sd > (max(abs(t), 1.0)
                                           if calibration_parameter(n).may_be_zero else abs(t))]
    if weak:
        n, rel = weak[-1]
        return n, (f"not determined by these data: its relative uncertainty {rel:.3g} "
                   "exceeds 1"), []
    return None


def unidentifiable(J: np.ndarray, free: list, nuisance: tuple, tol: float):
    """(name to hold, names confounded with it) for the weakest direction, or None."""
    if J.shape[1] == 0:
        return None
    norms = np.linalg.norm(J, axis=0)
    scale = max(float(norms.max()), 1e-300)
    dead = [n for n, c in zip(free, norms) if c <= tol * scale and n not in nuisance]
    if dead:
        return dead[-1], []
    Js = J / np.where(norms > 0, norms, 1.0)
    _, s, vt = np.linalg.svd(Js, full_matrices=False)
    if s[-1] > tol * s[0]:
        return None
    v = np.abs(vt[-1]) / np.abs(vt[-1]).max()
    support = [n for n, c in zip(free, v) if c > 0.2]
    phys = [n for n in support if n not in nuisance] or support
    bad = phys[-1]
    return bad, [n for n in support if n != bad]
