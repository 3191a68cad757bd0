"""Fitting the parameters that are never known well to measured data.

Parameters that can be fitted (``fit=``) are those of the registry
:data:`piezocantilever.calibration.parameters.PARAMETERS` (thickness,
youngs_modulus, offset, gauge, tip_mass) and the modal quality factors q1,
q2, ... (docs/theory.md section 12).

Models (docs/theory.md sections 3-4 and :mod:`piezocantilever.readout.noise`):

static
    V_o = G_f(0) F + v_0 with G_f(0) = C_pz D2, exact in the static limit;
    v_0 (the bridge's imbalance) is a nuisance parameter.
frf
    G_S(f) (V_o per S'') or the relative tip deflection per S'', from the
    DPM-n with its static residual; the noise is taken as proportional to
    the magnitude of G, so the residuals are ln(abs(G_model / G_meas)) and
    the phase of G_model / G_meas.
thermal
    S_V(f) = thermomechanical PSD (fluctuation-dissipation per mode, at the
    given temperature) + a white floor (Johnson and amplifier noise: a
    nuisance parameter); residual ln(S_model / S_meas). An average of K
    periodograms is S times a Gamma(K, 1/K) variable X, and
    E[ln X] = psi(K) - ln K (psi the digamma function), so when K is given
    the log data are shifted by that bias, else a bias of about 1/(2K) in
    ln S remains.

Each data set's noise level sigma_k is estimated from its own residuals
(unless ``StaticData.sigma`` gives it), so that data sets of different units
weigh by their scatter. scipy.optimize.least_squares minimises the weighted
residuals; the covariance is (J^T J)^-1 of the weighted Jacobian J at the
solution (taken by central differences), mapped to physical units by the
Jacobian of the parameter map, and correlations follow from it.

Identifiability: the data cannot determine a direction of parameter space
along which the singular value of the scaled Jacobian vanishes (relative
to the largest, below ``rank_tol``); e.g. static data alone fix only
z / h^3, not z and h apart. The last-named parameter in such a direction is
held at its nominal value and reported as not identifiable (with the
parameters it is confounded with), and the fit is repeated. A parameter whose
relative uncertainty exceeds 1 is likewise reported as not determined, not as
a number. The parameters that remain are fitted conditionally on the held ones.

Before fitting, the resonance is aligned: a peak in the FRF or thermal data
sets the starting thickness (or E) so that f_1 matches it, and its
half-power width the starting Q_1. Without this, a resonance off by more than
a few widths traps any local least-squares method.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares
from scipy.special import digamma

from ..beam.fluid import fluid_modes
from ..errors import CalibrationError
from ..parameters import Sensor
from ..progress import progress
from ..readout.piezoresistor import static_sensitivity
from .data import FRFData, StaticData, ThermalData
from .result import (RESIDUAL_UNITS, CalibrationResult, FittedParameter,  # noqa: F401
                     frf_model, thermal_model)
from .identify import jacobian, screen, unidentifiable, vague
from .parameters import NUISANCE, PARAMETERS, build_sensor, calibration_parameter

__all__ = ["CalibrationError", "FittedParameter", "CalibrationResult", "calibrate",
           "PARAMETER_UNITS"]

# name -> SI unit of the registered parameters (q_i are dimensionless)
PARAMETER_UNITS = {name: p.unit for name, p in PARAMETERS.items()}


# -- the parameter map ----------------------------------------------------------
@dataclass(frozen=True)
class _Map:
    """theta (dimensionless, ~1) <-> Sensor and physical values, through the
    registry of :mod:`piezocantilever.calibration.parameters`."""

    nominal: Sensor
    names: tuple  # nuisance names then physical names
    n_damping: int
    nuisance: dict  # name -> NuisanceParameter (with its scale)

    def _entry(self, name: str):
        return self.nuisance[name] if name in self.nuisance else calibration_parameter(name)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        lo, hi = [], []
        for n in self.names:
            e = self._entry(n)
            a, b = (e.lower, e.upper) if n in self.nuisance else e.bounds(self.nominal,
                                                                          self.names)
            lo.append(a)
            hi.append(b)
        return np.array(lo, float), np.array(hi, float)

    def theta0(self) -> np.ndarray:
        return np.array([self.nuisance[n].start if n in self.nuisance
                         else calibration_parameter(n).start(self.nominal)
                         for n in self.names], float)

    def sensor(self, theta, held: dict | None = None) -> Sensor:
        v = {n: t for n, t in zip(self.names, theta) if n not in self.nuisance}
        if held:
            v.update({n: t for n, t in held.items() if n not in self.nuisance})
        return build_sensor(self.nominal, v, n_modes=self.n_damping)

    def physical(self, theta, held: dict | None = None) -> np.ndarray:
        s = self.sensor(theta, held)
        return np.array([t * self.nuisance[n].scale if n in self.nuisance
                         else calibration_parameter(n).value(s)
                         for n, t in zip(self.names, theta)], float)


def _check_fit_names(fit) -> tuple[str, ...]:
    if isinstance(fit, str):
        fit = [f.strip() for f in fit.split(",") if f.strip()]
    names = tuple(fit)
    if not names:
        raise CalibrationError("nothing to fit: give at least one parameter")
    for n in names:
        calibration_parameter(n)
    if len(set(names)) != len(names):
        raise CalibrationError(f"parameter list {list(names)} names one twice")
    return names


def _peak(freq, y) -> tuple[float, float] | None:
    """Peak frequency and half-power width of an interior resonance, or None.

    The data are smoothed over 5 points and the median taken as the floor
    (a resonance is narrow against the measured span), so that a thermal peak
    only a few times above the electrical floor is still found; the width is
    that of the excess over the floor.
    """
    y = np.asarray(y, float)
    if y.size < 7:
        return None
    ys = np.convolve(y, np.ones(5) / 5, mode="same")
    ys[:2], ys[-2:] = y[:2], y[-2:]
    base = float(np.median(ys))
    ex = ys - base
    k = int(np.argmax(ex))
    if k < 2 or k > y.size - 3 or ex[k] < 0.5 * base:
        return None
    half = ex[k] / 2
    lo = k
    while lo > 0 and ex[lo] > half:
        lo -= 1
    hi = k
    while hi < y.size - 1 and ex[hi] > half:
        hi += 1
    if ex[lo] > half or ex[hi] > half:
        return float(freq[k]), float("nan")
    return float(freq[k]), float(freq[hi] - freq[lo])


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
    problem = _problem(sensor, static=static, frf=frf, thermal=thermal, fit=fit,
                       temperature=temperature, n_modes=n_modes, rank_tol=rank_tol)
    model = _Residuals(problem)
    # the work is in the model evaluations (each least-squares step and each column
    # of a Jacobian is one): a bar counts them, as their number is not known ahead
    with progress(desc="calibrate", unit="evaluation") as bar:
        model.bar = bar
        state = _FitState(free=list(problem.names), x=problem.theta.copy())
        _screen_start(problem, model, state)
        _fit_free(problem, model, state)
    return _report(problem, model, state)


@dataclass
class _Problem:
    """Stage 1 of :func:`calibrate`: the data, the parameter map and the aligned start."""

    sensor: Sensor
    static: StaticData | None
    frf: FRFData | None
    thermal: ThermalData | None
    phys: tuple
    nuis: tuple
    names: tuple
    mp: _Map
    lb: np.ndarray
    ub: np.ndarray
    theta_nominal: np.ndarray
    theta: np.ndarray
    n_modes: int
    temperature: float
    rank_tol: float
    vscale: float
    floor0: float
    notes: list


def _problem(sensor, *, static, frf, thermal, fit, temperature, n_modes, rank_tol) -> _Problem:
    if static is None and frf is None and thermal is None:
        raise CalibrationError("no data: give static, frf or thermal data (or several)")
    if not (math.isfinite(temperature) and temperature > 0):
        raise CalibrationError(f"temperature = {temperature!r} K must be positive")
    phys = _check_fit_names(fit)
    qmax = max([int(n[1:]) for n in phys if n not in PARAMETERS] or [1])
    n_modes = _modes(sensor, n_modes, qmax, frf, thermal)
    nuis = (("voltage_offset",) if static is not None else ()) + (
        ("noise_floor",) if thermal is not None else ())
    vscale = float(np.max(np.abs(static.voltage))) if static is not None else 1.0
    floor0 = float(np.min(thermal.psd)) if thermal is not None else 1.0
    scales = {"voltage_offset": vscale, "noise_floor": floor0}
    names = nuis + phys
    mp = _Map(nominal=sensor, names=names, n_damping=max(n_modes, qmax),
              nuisance={n: dataclasses.replace(NUISANCE[n], scale=scales[n]) for n in nuis})
    lb, ub = mp.bounds()
    theta_nominal = np.clip(mp.theta0(), lb, ub)
    theta, aligned = _align(mp, theta_nominal.copy(), static, frf, thermal, n_modes)
    notes = []
    if not aligned and any(calibration_parameter(n).moves_resonance for n in phys) \
            and (frf is not None or thermal is not None):
        notes.append("no resonance peak found in the FRF or thermal data to start f_1 from: "
                     "if the nominal f_1 is off by more than a few peak widths the fit may "
                     "have stopped in a local minimum")
    return _Problem(sensor=sensor, static=static, frf=frf, thermal=thermal, phys=phys,
                    nuis=nuis, names=names, mp=mp, lb=lb, ub=ub, theta_nominal=theta_nominal,
                    theta=np.clip(theta, lb, ub), n_modes=n_modes, temperature=temperature,
                    rank_tol=rank_tol, vscale=vscale, floor0=floor0, notes=notes)


def _modes(sensor, n_modes, qmax: int, frf, thermal) -> int:
    """The DPM's modes: given, or every mode up to 1.5 times the highest measured
    frequency, plus two (at least 3, and enough for the highest q_i fitted)."""
    if n_modes is None:
        fmax = max([d.freq.max() for d in (frf, thermal) if d is not None] or [0.0])
        fi = fluid_modes(sensor, 30).fluid_frequency_hz  # the resonances in the medium
        n_modes = int(min(30, max(3, qmax + 1, np.sum(fi <= 1.5 * fmax) + 2)))
    if n_modes < qmax:
        raise CalibrationError(f"n_modes = {n_modes} cannot carry q{qmax}")
    return n_modes


class _Residuals:
    """The residuals of every data set (module docstring) and each set's noise level."""

    def __init__(self, pb: _Problem) -> None:
        self.pb = pb
        self.bar = None
        static, thermal = pb.static, pb.thermal
        self.sig = {"static": None if static is None else (
            static.sigma if static.sigma is not None else 1e-3 * pb.vscale),
            "frf": 0.01, "thermal": 0.1}
        self.estimate = {"static": static is not None and static.sigma is None, "frf": True,
                         "thermal": True}
        self.log_bias = 0.0
        if thermal is not None and thermal.averages is not None:
            self.log_bias = float(digamma(thermal.averages) - math.log(thermal.averages))

    def raw(self, th, free, held) -> dict:
        pb = self.pb
        full = dict(held)
        full.update(zip(free, th))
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

    def weighted(self, th, free, held) -> np.ndarray:
        self.bar.update(1)
        return np.concatenate([r / self.sig[k] for k, r in self.raw(th, free, held).items()])

    def jacobian(self, th, free, held) -> np.ndarray:
        idx = [self.pb.names.index(n) for n in free]
        return jacobian(lambda t: self.weighted(t, free, held), th, self.pb.lb[idx],
                        self.pb.ub[idx])

    def reweight(self, th, free, held, *, dof: bool) -> None:
        """Each estimated noise level from its own residuals (with the degrees of
        freedom the fit took, when ``dof``)."""
        rk = self.raw(th, free, held)
        m_tot = sum(r.size for r in rk.values())
        for k, r in rk.items():
            if self.estimate[k]:
                n = max(r.size - len(free) * r.size / m_tot, 1.0) if dof else r.size
                self.sig[k] = max(float(np.sqrt(np.sum(r ** 2) / n)), 1e-300)


@dataclass
class _FitState:
    """Stage 2: the free and the held parameters, why each is held, the current point."""

    free: list
    x: np.ndarray
    held: dict = field(default_factory=dict)
    reasons: dict = field(default_factory=dict)
    partners_of: dict = field(default_factory=dict)
    result: tuple | None = None

    def hold(self, pb: _Problem, name: str, reason: str, partners=None) -> bool:
        """Hold ``name`` at its nominal value; True while physical parameters stay free."""
        if partners is not None:
            self.partners_of[name] = partners
        self.reasons[name] = reason
        self.held[name] = float(pb.theta_nominal[pb.names.index(name)])
        self.free.remove(name)
        return bool([n for n in self.free if n not in pb.nuis])


def _screen_start(pb: _Problem, model: _Residuals, st: _FitState) -> None:
    """Hold what the data barely see at the starting point (else noise moves it)."""
    while True:
        idx = [pb.names.index(n) for n in st.free]
        J0 = model.jacobian(st.x[idx], st.free, st.held)
        found = screen(J0, st.x[idx], st.free, pb.nuis, pb.rank_tol)
        if found is None:
            return
        n_bad, partners, why = found
        if not st.hold(pb, n_bad, why, partners):
            return


def _least_squares(pb: _Problem, model: _Residuals, st: _FitState, x0, **kw):
    idx = [pb.names.index(n) for n in st.free]
    return least_squares(model.weighted, x0, args=(st.free, st.held),
                         bounds=(pb.lb[idx], pb.ub[idx]), method="trf", **kw)


def _fit_free(pb: _Problem, model: _Residuals, st: _FitState) -> None:
    """Fit, re-weight, refit; hold the least identifiable parameter and repeat
    until every free one is determined (module docstring)."""
    tight = dict(xtol=1e-12, ftol=1e-12, gtol=1e-12)
    for _attempt in range(len(pb.names) + 1):
        if not [n for n in st.free if n not in pb.nuis]:
            break
        idx = [pb.names.index(n) for n in st.free]
        res = _least_squares(pb, model, st, st.x[idx], x_scale=1.0, max_nfev=400 * len(idx),
                             **tight)
        st.x[idx] = res.x
        model.reweight(res.x, st.free, st.held, dof=False)
        res = _least_squares(pb, model, st, res.x, max_nfev=400 * len(idx), **tight)
        st.x[idx] = res.x
        model.reweight(res.x, st.free, st.held, dof=True)
        J = model.jacobian(res.x, st.free, st.held)
        verdict = _judge(pb, J, res.x, st.free)
        if verdict is None:
            cov = np.linalg.inv(J.T @ J)
            st.result = (res, J, cov)
            return
        if not st.hold(pb, *verdict):
            break
    if st.result is None:  # nothing left to fit
        idx = [pb.names.index(n) for n in st.free]
        res = _least_squares(pb, model, st, st.x[idx]) if st.free else None
        st.result = (res, np.zeros((0, len(st.free))),
                     np.full((len(st.free), len(st.free)), np.nan))


def _judge(pb: _Problem, J, theta, free):
    """None when every free parameter is determined, else (name, reason, partners)
    of the one to hold."""
    drop = unidentifiable(J, free, pb.nuis, pb.rank_tol)
    if drop is not None:
        n_bad, partners = drop
        return n_bad, ("not identifiable from these data" + (
            f": confounded with {', '.join(partners)}" if partners else
            ": the data do not depend on it")), partners
    std = np.sqrt(np.diag(np.linalg.inv(J.T @ J)))
    vague_ones = [n for n, t, sd in zip(free, theta, std) if vague(n, t, sd, pb.nuis)]
    if not vague_ones:
        return None
    n_bad = vague_ones[-1]
    i = free.index(n_bad)
    return n_bad, (f"not determined by these data: its relative uncertainty "
                   f"{std[i] / abs(theta[i]):.3g} exceeds 1"), None


def _report(pb: _Problem, model: _Residuals, st: _FitState) -> CalibrationResult:
    """Stage 3: the physical values, their covariance and the result."""
    res, J, cov = st.result
    free, held, names, nuis = st.free, st.held, pb.names, pb.nuis
    idx = [names.index(n) for n in free]
    final = np.array(st.x)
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
    params = _parameters(pb, st, final, pval, pstd)
    fidx = [free.index(n) for n in free if n not in nuis]
    sub = pcov[np.ix_(fidx, fidx)]
    d = np.sqrt(np.clip(np.diag(sub), 1e-300, None))
    nuisance = {n: (float(pval[names.index(n)]), float(pstd[free.index(n)]))
                for n in nuis if n in free}
    residuals = model.raw(final[idx], free, held) if free else {}
    data = {k: v for k, v in (("static", pb.static), ("frf", pb.frf), ("thermal", pb.thermal))
            if v is not None}
    sigmas = {k: float(np.mean(model.sig[k])) for k in model.sig if k in data}
    return CalibrationResult(
        parameters=tuple(params), correlation=sub / np.outer(d, d),
        correlation_names=tuple(n for n in free if n not in nuis), nuisance=nuisance,
        residuals=residuals, sigma=sigmas, sensor=pb.mp.sensor(final),
        nominal_sensor=pb.sensor, n_modes=pb.n_modes, temperature=pb.temperature,
        success=bool(res is not None and res.success),
        message="no parameter could be determined from these data" if res is None
        else str(res.message), data=data, notes=tuple(pb.notes))


def _parameters(pb: _Problem, st: _FitState, final, pval, pstd) -> list:
    """One :class:`FittedParameter` per asked-for parameter, held ones included."""
    names, lb, ub = pb.names, pb.lb, pb.ub
    nominal_phys = pb.mp.physical(pb.theta_nominal)
    confounded_with_held = {n: [h for h in st.held if n in st.partners_of.get(h, ())]
                            for n in st.free}
    params = []
    for n in pb.phys:
        i = names.index(n)
        unit = calibration_parameter(n).unit
        if n in st.held:
            params.append(FittedParameter(n, unit, float(nominal_phys[i]), None, None, False,
                                          st.reasons[n] + "; held at its nominal value"))
            continue
        note = ""
        if confounded_with_held.get(n):
            note = ("determined only given " + ", ".join(confounded_with_held[n])
                    + " at the nominal value")
        if _at_bound(final[i], lb[i]) or _at_bound(final[i], ub[i]):
            note = (note + "; " if note else "") + "at its bound: uncertainty not meaningful"
        params.append(FittedParameter(n, unit, float(nominal_phys[i]), float(pval[i]),
                                      float(pstd[st.free.index(n)]), True, note))
    return params


def _at_bound(value: float, bound: float) -> bool:
    return bool(np.isfinite(bound) and abs(value - bound) < 1e-9 * max(1.0, abs(bound)))


def _with(base: np.ndarray, idx, t) -> np.ndarray:
    out = np.array(base, float)
    out[idx] = t
    return out


def _align(mp: _Map, theta, static, frf, thermal, n_modes) -> tuple[np.ndarray, bool]:
    """Starting values: f_1 and Q_1 from a measured peak, the sensitivity from
    the static slope or the low-frequency FRF (module docstring); and whether a
    peak was found."""
    aligned = _align_resonance(mp, theta, frf, thermal)
    _align_amplitude(mp, theta, static, frf, n_modes)
    return theta, aligned


def _align_resonance(mp: _Map, theta, frf, thermal) -> bool:
    """Move the first parameter f_1 depends on (and Q_1) to the measured peak."""
    names = list(mp.names)
    peak = None
    if frf is not None:
        peak = _peak(frf.freq, np.abs(frf.response) ** 2)
    if peak is None and thermal is not None:
        peak = _peak(thermal.freq, thermal.psd)
    if peak is None:
        return False
    # the first fitted parameter, in registry order, with f_1 ~ theta^p; in a fluid
    # Sader's f_R (docs/theory.md section 16.3) is no power of it: a few such steps
    tuner = next((p for n, p in PARAMETERS.items() if n in names and p.f1_power), None)
    for _ in range(0 if tuner is None else 1 if mp.nominal.fluid.is_vacuum else 4):
        ratio = peak[0] / fluid_modes(mp.sensor(theta), 1).fluid_frequency_hz[0]
        theta[names.index(tuner.name)] *= ratio ** (1.0 / tuner.f1_power)
    if "q1" in names and math.isfinite(peak[1]) and peak[1] > 0:
        fm = fluid_modes(mp.sensor(theta), 1)
        q_data = float(np.clip(peak[0] / peak[1], 0.5, 1e5))
        # the fluid's loss adds to the intrinsic one, 1/Q = 1/Q_fluid + 1/Q_int
        inverse = 1.0 / q_data - 1.0 / fm.fluid_quality_factor[0]
        if inverse > 0:
            theta[names.index("q1")] *= 1.0 / (inverse * fm.intrinsic_quality_factor[0])
    return True


def _align_amplitude(mp: _Map, theta, static, frf, n_modes) -> None:
    """Scale the first parameter V_o is proportional to, to the measured level."""
    names = list(mp.names)
    amp = next((n for n, p in PARAMETERS.items() if n in names and p.scales_signal), None)
    if amp is None:
        return
    s = mp.sensor(theta)
    factor = None
    if static is not None:
        slope = np.polyfit(static.force, static.voltage, 1)[0]
        factor = slope / static_sensitivity(s)
    elif frf is not None:
        factor = abs(frf.response[0]) / abs(frf_model(s, frf, n_modes)[0])
    if factor is not None and math.isfinite(factor) and factor > 0:
        i = names.index(amp)
        upper = PARAMETERS[amp].bounds(mp.nominal, mp.names)[1]
        theta[i] = min(theta[i] * factor, upper)
