"""What an exported estimator or controller runs: every constant with its name,
shape, unit and meaning, taken from the very arrays the Python code runs
(docs/theory.md section 14).

The export never re-derives a filter. It reads the realisation the Python
object steps through, so that the C code, evaluated statement by statement
in the same order, agrees with Python at round-off:

* a linear estimator (``kalman``, ``inverse``, ``lpm``;
  :class:`~piezocantilever.estimation.base.LinearFilterEstimator`) runs in
  its real modal coordinates when they are well-conditioned (a tridiagonal
  recursion: one row [left, diagonal, right, voltage gain, base gain] per
  state, the packed ``MODAL`` form of ``kernels.filters``), else as the
  dense filter; the Kalman filter's prediction step (no measurement update,
  on a missing voltage) is dense, in the same state coordinates (the
  recursion's ``predict`` matrix);
* the ``observer`` path (docs/theory.md sections 6-7) is its three variable-
  structure observers, the complementary filter and the stabilised inverse,
  dense, as ``kernels.observers.paper_run`` runs them;
* the closed loop (docs/theory.md section 8) steps the estimator's own
  recursion, as the loop does (``kernels.loop.run_loop`` steps the
  estimator's :attr:`~piezocantilever.estimation.base.LinearFilterEstimator.recursion`),
  or the observer path; then the desired-motion block, the outer integral, two
  cascaded observers and the MRC-PE or PI law of ``kernels.loop.run_loop``.

Single precision. Every stored coefficient is rounded by a relative u =
2^-24 (float32 unit roundoff), and every product and sum of the step once
more. For a recursion x <- A x + B u, y = C x + D u, write at a frequency
on the unit circle z = e^{j w} h_j = (zI - A)^{-1} B_j (the state's response
to input j) and g = C (zI - A)^{-1} (the output's response to an error
injected into each state). A relative perturbation d of every coefficient
changes the transfer G_j = C h_j + D_j, to first order, by
dG = g dA h_j + g dB_j + dC h_j + dD_j. Each coefficient is rounded
independently, by up to u of itself, and so is each product summed in the
state update and in the output (up to u of the term); independent errors
add in quadrature, so

    |dG_j(z)|^2 ~ 2 u^2 ( sum_rs |g_r|^2 A_rs^2 |h_js|^2 + sum_r |g_r|^2 B_rj^2
                          + sum_r C_r^2 |h_jr|^2 + D_j^2 )

(the worst case, every error of the same sign, adds the magnitudes instead
and is reached only by accident). The error relative to the output's full
scale is taken as

    r = max_j max_w |dG_j| / max_w |G_j|,

the largest over the inputs and over w in [0, pi] (a grid plus the angle of
every pole, where |g| and |h| peak). Near a pole p close to the unit
circle |g| |h| grows like 1 / (1 - |p|)^2 and |G| like 1 / (1 - |p|), so
r ~ u kappa / (1 - |p|): the pole's margin 1 - |p| set against float
epsilon times the condition kappa of the realisation, here in the only
form that does not change when the states are rescaled (a rescaling costs
nothing in floating point) and that weighs each mode by how much the
output sees it. The report gives kappa = r (1 - |p|) / u for the pole
closest to the unit circle.

Single precision is declared not enough when r exceeds ``SINGLE_TOLERANCE``
(1e-4 of full scale, the resolution of a 13-bit converter), that is when
1 - |p| < u kappa / 1e-4. The recursions are the estimator's filter, the
linear parts of the observers (their switching term is exact in any
precision) and the complementary filter; the pure integrators of the
controller (the outer force integral, the PI integrator, the time-delay
form of the MRC-PE law) are bounded by feedback and anti-windup instead and
are left out, as is the Kalman prediction step, which runs only for the
samples of a dropout: the measured error (``verify``) is what counts for
them.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numpy as np

from ..errors import ExportError
from ..parameters import Sensor

__all__ = ["ExportError", "Constant", "Design", "design_estimator", "design_controller",
           "CAUSAL_ESTIMATORS", "SINGLE_TOLERANCE", "single_precision_criterion",
           "rounding_sensitivity", "vso_recursion"]

CAUSAL_ESTIMATORS = ("kalman", "inverse", "lpm", "observer")
_SS = "state r per state c"  # the unit of a state matrix
SINGLE_TOLERANCE = 1e-4  # relative error (of full scale) above which float32 is not enough
FLOAT32_UNIT_ROUNDOFF = 2.0 ** -24


@dataclass(frozen=True)
class Constant:
    """One constant of the exported step.

    ``value`` is a float64 array (0-d for a scalar); ``unit`` its SI unit;
    ``meaning`` one sentence; ``labels`` name the rows of a matrix (states)
    or the entries of a vector, for the comments of the C code.
    """

    name: str
    value: np.ndarray
    unit: str
    meaning: str
    labels: tuple[str, ...] = ()

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(self.value.shape)

    def to_dict(self) -> dict:
        return {"name": self.name, "shape": list(self.shape), "unit": self.unit,
                "meaning": self.meaning, "data": self.value.tolist()}


def _per(base_unit: str) -> str:
    """The unit of an input matrix with columns [voltage, base]."""
    return f"state per V, state per {base_unit}"


def _const(name, value, unit, meaning, labels=()) -> Constant:
    arr = np.array(value, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise ExportError(f"constant {name} ({meaning}) holds a non-finite value: the design "
                          "cannot be exported")
    arr.setflags(write=False)
    return Constant(name=name, value=arr, unit=unit, meaning=meaning, labels=tuple(labels))


@dataclass(frozen=True)
class Design:
    """Everything one export writes: the step's constants and its description.

    Attributes
    ----------
    kind : {"estimator", "controller"}
    estimator : {"kalman", "inverse", "lpm", "observer"}
    controller : {"mrcpe", "pi"} or None
    form : {"modal", "dense", "paper"}
        How the estimator's filter is realised in the step.
    predictor : bool
        A Kalman prediction step runs on a missing voltage sample.
    base_input : {"position", "acceleration"}
        The estimator's base signal (a controller reads the stage position).
    dt : float
        Sample time [s].
    n_states : int
        States of the estimator's filter (0 for none).
    constants : tuple of Constant
        What the C step uses, in the order of the C file.
    extra : tuple of Constant
        Further matrices for the JSON/MAT targets only (all outputs, the
        filter in its own coordinates, the modal basis).
    info : dict
        JSON-ready description: the estimator's notes and info, the hold
        assumptions, the controller, the criterion for single precision.
    sensor : Sensor
    options : dict
        The arguments that made the design (provenance).
    estimator_object, loop : object, dict
        The Python estimator (and, for a controller, the keyword arguments
        of :func:`~piezocantilever.control.simulate_loop`) that produce the
        reference outputs of the test vectors.
    precision_model : list of (str, A, B, C, D)
        The linear recursions the step runs, for the criterion of single
        precision (module docstring).
    """

    kind: str
    estimator: str
    controller: str | None
    form: str
    predictor: bool
    base_input: str
    dt: float
    n_states: int
    constants: tuple[Constant, ...]
    extra: tuple[Constant, ...]
    info: dict
    sensor: Sensor
    options: dict
    estimator_object: object = field(repr=False, default=None)
    loop: dict | None = field(repr=False, default=None)
    precision_model: list | None = field(repr=False, default=None)

    def constant(self, name: str) -> Constant:
        for c in self.constants + self.extra:
            if c.name == name:
                return c
        raise KeyError(name)

    @property
    def rate_hz(self) -> float:
        return 1.0 / self.dt


# ---------------------------------------------------------------------------
# single precision

def rounding_sensitivity(A, B, C, D, *, n_freq: int = 1024) -> dict:
    """r and the worst pole of one recursion (module docstring).

    ``A`` (n, n), ``B`` (n, m), ``C`` (n,) one output row, ``D`` (m,).
    Returns ``relative_error`` r, ``margin`` 1 - |p| and ``pole`` [re, im]
    of the pole closest to the unit circle, ``kappa`` = r margin / u.
    """
    A = np.atleast_2d(np.asarray(A, float))
    B = np.asarray(B, float).reshape(A.shape[0], -1)
    C = np.asarray(C, float).reshape(-1)
    D = np.asarray(D, float).reshape(-1)
    n = A.shape[0]
    lam = np.linalg.eigvals(A)
    w = np.unique(np.concatenate([np.linspace(0.0, math.pi, n_freq),
                                  np.abs(np.angle(lam))]))
    aA2, aB2, aC2, aD2 = A ** 2, B ** 2, C ** 2, D ** 2
    peak_g = np.zeros(B.shape[1])
    peak_d = np.zeros(B.shape[1])
    eye = np.eye(n)
    for wk in w:
        M = np.exp(1j * wk) * eye - A
        try:
            H = np.linalg.solve(M, B)
            g = np.linalg.solve(M.T, C)
        except np.linalg.LinAlgError:  # a pole on the grid: the next point decides
            continue
        G = C @ H + D
        aH2, ag2 = np.abs(H) ** 2, np.abs(g) ** 2
        bound = np.sqrt(2.0 * (ag2 @ (aA2 @ aH2 + aB2) + aC2 @ aH2 + aD2))
        peak_g = np.maximum(peak_g, np.abs(G))
        peak_d = np.maximum(peak_d, bound)
    u = FLOAT32_UNIT_ROUNDOFF
    used = peak_g > 0
    r = float(np.max(u * peak_d[used] / peak_g[used])) if used.any() else 0.0
    i = int(np.argmax(np.abs(lam))) if lam.size else 0
    margin = float(max(1.0 - abs(lam[i]), 0.0)) if lam.size else 1.0
    return {"relative_error": r, "margin": margin,
            "pole": [float(lam[i].real), float(lam[i].imag)] if lam.size else [0.0, 0.0],
            "kappa": r * margin / u}


def single_precision_criterion(recursions, *, tolerance: float = SINGLE_TOLERANCE,
                               integrators: int = 0) -> dict:
    """The expected float32 error of the step (module docstring).

    Parameters
    ----------
    recursions : sequence of (str, A, B, C, D)
        The linear recursions the step runs, each named.
    tolerance : float
        Relative error (of full scale) beyond which single precision is
        declared not enough.
    integrators : int
        Pure integrators bounded by feedback (not in the criterion; reported).

    Returns
    -------
    dict
        ``unit_roundoff`` u, ``expected_relative_error`` r (the largest over
        the recursions), ``worst`` (the recursion that gives it), its
        ``margin`` 1 - |p|, ``pole`` and ``kappa``; ``margin_needed`` u kappa /
        tolerance; ``tolerance``; ``enough`` (r <= tolerance); ``message``;
        ``recursions``: the figures of each.
    """
    u = FLOAT32_UNIT_ROUNDOFF
    per = {name: rounding_sensitivity(A, B, C, D) for name, A, B, C, D in recursions}
    worst = max(per, key=lambda k: per[k]["relative_error"]) if per else None
    w = per[worst] if worst else {"relative_error": 0.0, "margin": 1.0, "pole": [0.0, 0.0],
                                  "kappa": 0.0}
    r = w["relative_error"]
    need = u * w["kappa"] / tolerance
    enough = bool(r <= tolerance)
    where = (f"{worst}: pole |p| = {math.hypot(*w['pole']):.6g}, 1 - |p| = {w['margin']:.3g}, "
             f"kappa = {w['kappa']:.3g}")
    if enough:
        msg = (f"single precision suffices: expected error {r:.2g} of full scale <= "
               f"{tolerance:g} ({where}; 1 - |p| >= u kappa / tol = {need:.3g})")
    else:
        msg = (f"single precision is not enough: expected error {r:.2g} of full scale exceeds "
               f"{tolerance:g} ({where}; 1 - |p| < u kappa / tol = {need:.3g}): export in "
               "double precision")
    out = {"unit_roundoff": u, "expected_relative_error": r, "worst": worst,
           "margin": w["margin"], "pole": w["pole"], "kappa": w["kappa"],
           "margin_needed": need, "tolerance": tolerance, "enough": enough, "message": msg,
           "recursions": per}
    if integrators:
        out["integrators_excluded"] = int(integrators)
    return out


def vso_recursion(k0: float, k2: float, dt: float) -> tuple:
    """The linear part of a variable-structure observer's Euler step
    (estimation.observer), state [q_hat, p], input q, output the derivative
    estimate p + k0 (q - q_hat): (A, B, C, D)."""
    A = np.array([[1 - k0 * dt, dt], [-k2 * dt, 1.0]])
    B = np.array([[k0 * dt], [k2 * dt]])
    return A, B, np.array([-k0, 1.0]), np.array([k0])


# ---------------------------------------------------------------------------
# estimators

def _estimator_units(base_input: str) -> tuple[str, str]:
    return ("m", "base position S") if base_input == "position" else \
        ("m/s^2", "base acceleration S''")


def _modes(m) -> str:
    return "modes " + ", ".join(map(str, m)) if m else "no mode"


def _hold_assumptions(sensor: Sensor, estimator: str, n_modes: int, base_input: str,
                      dt: float, *, in_loop: bool) -> dict:
    """How the exported step takes its inputs between and at the samples
    (docs/theory.md sections 6 and 14)."""
    from ..models.plant import FOH_LIMIT
    out = {"voltage": "V_o sampled at t_k and used at t_k (no delay inside the step)"}
    if estimator == "lpm":
        out["force"] = "LPM inverse with a second-order Butterworth band limit, sampled with a " \
            "zero-order hold (docs/theory.md section 5)"
    else:
        out["force"] = "zero-order hold: the estimate at t_k is the force over [t_k, t_k+1)"
    if estimator == "observer":
        out["base"] = ("measured S'' used as held over the sample" if base_input ==
                       "acceleration" else "S'' from two cascaded variable-structure "
                       "observers on the sampled S (explicit Euler)")
    elif base_input == "position":
        if estimator == "lpm":
            out["base"] = "S'' from the centred second difference of S, one memory state S[k-1]"
        else:
            from ..models import dpm
            f = dpm(sensor, n_modes, form="static-correction").modes.omega / (2 * math.pi)
            slow = [i + 1 for i, fi in enumerate(f) if fi * dt < FOH_LIMIT]
            fast = [i + 1 for i, fi in enumerate(f) if fi * dt >= FOH_LIMIT]
            out["base"] = (f"S piecewise linear (triangle hold) for {_modes(slow)} (below "
                           f"{FOH_LIMIT:g} fs); centred second difference of S, one memory "
                           f"state S[k-1], for {_modes(fast)}")
            out["mode_frequencies_hz"] = [float(x) for x in f]
    else:
        out["base"] = "S'' zero-order held over [t_k, t_k+1)"
    # one rule for the estimator, standalone or in the loop (kernels.filters.step)
    if estimator == "kalman":
        rule = ("a NaN voltage: prediction step (no measurement update); a NaN base: the "
                "last estimate is held, the state untouched")
    else:
        rule = "a NaN voltage or base: the last estimate is held, the state untouched"
    if in_loop:
        rule = ("estimator: " + rule + "; observers and control law: a NaN stage position "
                "is replaced by the last valid one")
    out["missing_samples"] = rule
    return out


def _check_estimator_name(name: str) -> None:
    if name == "offline":
        raise ExportError("estimator 'offline' cannot be exported: it inverts a whole record "
                          "non-causally (each estimate needs later samples), so it has no "
                          f"real-time step; choose one of {list(CAUSAL_ESTIMATORS)}")
    if name not in CAUSAL_ESTIMATORS:
        raise ExportError(f"estimator {name!r} is unknown; choose one of "
                          f"{list(CAUSAL_ESTIMATORS)}")


def _check_rate(rate_hz) -> float:
    if isinstance(rate_hz, bool) or not isinstance(rate_hz, (int, float, np.floating)) \
            or not math.isfinite(rate_hz) or rate_hz <= 0:
        raise ExportError(f"rate = {rate_hz!r} Hz must be a positive finite number")
    return float(rate_hz)


def _jsonable(obj):
    """numpy and complex values as plain JSON; non-finite numbers as None."""
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, (complex, np.complexfloating)):
        return [_jsonable(float(obj.real)), _jsonable(float(obj.imag))]
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(obj) else None
    if obj is None or isinstance(obj, str):
        return obj
    return str(obj)


def _linear_parts(est, prefix: str = "") -> tuple[str, list, list, dict]:
    """The realisation a LinearFilterEstimator's ``update`` runs.

    Returns (form, constants for the step, extra matrices, its precision
    model: the recursion run and its poles with their condition numbers).
    The arrays read here are the very ones ``update`` steps: the packed
    matrices of the estimator's :attr:`recursion`
    (:mod:`piezocantilever.kernels.filters`).
    """
    from ..kernels import filters
    rec = est.recursion
    f = est.discrete_filter()
    n = f.Ad.shape[0]
    bu, bname = _estimator_units(est.base_input)
    names = tuple(getattr(est, "output_names", ("force",)))
    out_units = {"force": "N", "tip_deflection": "m", "force_rate": "N/s"}
    consts, extra = [], []
    states = tuple(f"state {i}" for i in range(n))
    if rec.form == filters.MODAL:
        P = np.asarray(rec.M)
        T = np.asarray(est.state_transform)
        form = "modal"
        consts.append(_const(prefix + "TRI", P[:n, :5], f"1, 1, 1, state per V, state per {bu}",
                             "real modal recursion, one row per state r: x_r <- left x_(r-1) "
                             "(old) + diagonal x_r + right x_(r+1) + voltage gain V + base gain "
                             f"b; columns [left, diagonal, right, per V, per {bu}]", states))
        consts.append(_const(prefix + "C", P[n, :n], "N per unit of state",
                             "force estimate from the states (before their update)", states))
        consts.append(_const(prefix + "D", P[n, n:n + 2], f"N/V, N/{bu}",
                             f"direct force from the voltage and the {bname}",
                             ("voltage", "base")))
        W = np.zeros((n, n))
        for r in range(n):
            W[r, r] = P[r, 1]
            if r > 0:
                W[r, r - 1] = P[r, 0]
            if r < n - 1:
                W[r, r + 1] = P[r, 2]
        run = (W, P[:n, 3:5], P[n, :n], P[n, n:n + 2])
        extra.append(_const(prefix + "T", T, "filter state per modal state",
                            "modal basis: filter state = T @ modal state"))
        Cm = P[n:, :n]
        Dm = P[n:, n:n + 2]
        extra += [_const(prefix + "A_run", W, _SS, "state matrix of the recursion run "
                         "(tridiagonal, modal coordinates)"),
                  _const(prefix + "B_run", P[:n, 3:5], _per(bu),
                         "input matrix of the recursion run (columns voltage, base)"),
                  _const(prefix + "C_run", Cm,
                         ", ".join(out_units.get(o, "1") for o in names) + " per state",
                         "output rows " + ", ".join(names) + " of the recursion run"),
                  _const(prefix + "D_run", Dm, f"output per V, output per {bu}",
                         "direct terms of the outputs " + ", ".join(names))]
    else:
        fA, fB, fC, fD = filters.unpack(np.asarray(rec.M), n)
        form = "dense"
        consts += [_const(prefix + "A", fA, _SS, "state matrix (dense), x <- A x + B u",
                          states),
                   _const(prefix + "B", fB, _per(bu),
                          "input matrix (columns voltage, base)", states),
                   _const(prefix + "C", fC[0], "N per unit of state",
                          "force estimate from the states (before their update)", states),
                   _const(prefix + "D", fD[0], f"N/V, N/{bu}",
                          f"direct force from the voltage and the {bname}",
                          ("voltage", "base"))]
        run = (fA, fB, fC[0], fD[0])
        extra += [_const(prefix + "A_run", fA, _SS, "state matrix of the recursion run"),
                  _const(prefix + "B_run", fB, _per(bu),
                         "input matrix of the recursion run (columns voltage, base)"),
                  _const(prefix + "C_run", fC, "output per state",
                         "output rows " + ", ".join(names) + " of the recursion run"),
                  _const(prefix + "D_run", fD, f"output per V, output per {bu}",
                         "direct terms of the outputs " + ", ".join(names))]
    if rec.predict.shape[0]:
        pA, pB, pC, pD = filters.unpack(np.asarray(rec.predict), n)
        consts += [_const(prefix + "PA", pA, _SS, "prediction step state matrix (no "
                          "measurement update), run on a missing voltage", states),
                   _const(prefix + "PB", pB, _per(bu),
                          "prediction step input matrix (the voltage column is zero)", states),
                   _const(prefix + "PC", pC[0], "N per unit of state",
                          "force estimate of the prediction step", states),
                   _const(prefix + "PD", pD[0], f"N/V, N/{bu}",
                          "direct force of the prediction step (voltage entry zero)",
                          ("voltage", "base"))]
        extra.append(_const(prefix + "PC_run", pC, "output per state",
                            "all output rows of the prediction step"))
        extra.append(_const(prefix + "PD_run", pD, f"output per V, output per {bu}",
                            "all direct terms of the prediction step"))
    extra += [_const(prefix + "A_filter", f.Ad, _SS,
                     "the filter as designed (its own coordinates): state matrix"),
              _const(prefix + "B_filter", f.Bd, _per(bu),
                     "the filter as designed: input matrix (columns voltage, base)"),
              _const(prefix + "C_filter", f.C, "output per state",
                     "the filter as designed: output rows " + ", ".join(names)),
              _const(prefix + "D_filter", f.D, f"output per V, output per {bu}",
                     "the filter as designed: direct terms")]
    return form, consts, extra, [("estimator filter", *run)]


def _paper_parts(est, prefix: str = "") -> tuple[list, list, dict]:
    """The paper path's constants as ``kernels.observers.paper_run`` uses them."""
    from ..kernels.observers import VSO
    par = est._par
    filt = est.inverse_filter
    dt = float(par.dt)
    eps = float(par.eps)
    n = filt.Ad.shape[0]
    states = tuple(f"state {i}" for i in range(n))
    position = bool(par.position)
    gv = VSO(par.v_k0, par.v_k1, par.v_k2)
    ga = VSO(par.s_k0, par.s_k1, par.s_k2)
    gb = VSO(par.r_k0, par.r_k1, par.r_k2)
    c = [_const(prefix + "PDT", dt, "s", "sample time of the paper path's observers and "
                "complementary filter"),
         _const(prefix + "K0V", gv.k0, "1/s", "voltage observer output-injection gain k0"),
         _const(prefix + "K1V", gv.k1, "V/s^2", "voltage observer switching gain k1"),
         _const(prefix + "K2V", gv.k2, "1/s^2", "voltage observer integral gain k2")]
    if position:
        c += [_const(prefix + "K0A", ga.k0, "1/s", "base position observer gain k0 (S -> S')"),
              _const(prefix + "K1A", ga.k1, "m/s^2", "base position observer switching gain "
                     "k1"),
              _const(prefix + "K2A", ga.k2, "1/s^2", "base position observer gain k2"),
              _const(prefix + "K0B", gb.k0, "1/s", "base rate observer gain k0 (S' -> S'')"),
              _const(prefix + "K1B", gb.k1, "m/s^3", "base rate observer switching gain k1"),
              _const(prefix + "K2B", gb.k2, "1/s^2", "base rate observer gain k2")]
    c += [_const(prefix + "EPS_DT", eps * dt, "1", "complementary filter crossover eps "
                 "[rad/s] times dt"),
          _const(prefix + "DENOM", 1.0 + eps * dt, "1", "complementary filter denominator "
                 "1 + eps dt (backward Euler)"),
          _const(prefix + "A", filt.Ad, _SS, "stabilised inverse with band limit: state "
                 "matrix (dense)", states),
          _const(prefix + "B", filt.Bd, _per("m/s^2"), "its input matrix (columns "
                 "complementary voltage V_c, base acceleration S'')", states),
          _const(prefix + "C", filt.C[0], "N per unit of state", "force from the states",
                 states),
          _const(prefix + "D", filt.D[0], "N/V, N/(m/s^2)", "direct force from V_c and S''",
                 ("V_c", "S''"))]
    rec = [("inverse filter", filt.Ad, filt.Bd, filt.C[0], filt.D[0]),
           ("voltage observer", *vso_recursion(gv.k0, gv.k2, dt))]
    if position:
        rec += [("base observer", *vso_recursion(ga.k0, ga.k2, dt)),
                ("base-rate observer", *vso_recursion(gb.k0, gb.k2, dt))]
    den = 1.0 + eps * dt
    rec.append(("complementary filter", np.array([[1.0 / den]]),
                np.array([[dt / den, eps * dt / den]]), np.array([1.0 / den]),
                np.array([dt / den, eps * dt / den])))
    return c, [], rec


def design_estimator(sensor: Sensor, *, estimator: str = "kalman", n_modes: int = 4,
                     rate_hz: float = 100e3, base_input: str = "position",
                     **options) -> Design:
    """The export design of a causal force estimator.

    Parameters
    ----------
    sensor : Sensor
    estimator : {"kalman", "inverse", "lpm", "observer"}
        ``offline`` is refused: it has no causal step.
    n_modes : int
        Modes of the DPM it inverts (ignored by ``lpm``).
    rate_hz : float
        Sample rate [Hz].
    base_input : {"position", "acceleration"}
    **options
        Passed to :func:`~piezocantilever.estimation.make_estimator`
        (``bandwidth_hz``, ...).

    Returns
    -------
    Design

    Examples
    --------
    >>> from piezocantilever import presets
    >>> d = design_estimator(presets.prc400(), estimator="kalman", rate_hz=100e3)
    >>> d.form, d.predictor, d.n_states
    ('modal', True, 10)
    """
    from ..estimation import EstimationError, NyquistWarning, make_estimator
    _check_estimator_name(estimator)
    rate_hz = _check_rate(rate_hz)
    dt = 1.0 / rate_hz
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", NyquistWarning)
        try:
            est = make_estimator(estimator, sensor, dt=dt, n_modes=n_modes,
                                 base_input=base_input, **options)
        except (EstimationError, TypeError) as exc:
            raise ExportError(f"estimator {estimator!r}: {exc}") from None
    notes = [str(w.message) for w in caught]
    info = {"notes": list(est.notes), "estimator_info": _jsonable(getattr(est, "info", {})),
            "warnings": notes,
            "hold_assumptions": _hold_assumptions(sensor, estimator, n_modes, base_input, dt,
                                                  in_loop=False)}
    if estimator == "observer":
        consts, extra, pm = _paper_parts(est)
        form, predictor = "paper", False
        n = est.inverse_filter.Ad.shape[0]
    else:
        form, consts, extra, pm = _linear_parts(est)
        predictor = any(c.name == "PA" for c in consts)
        n = est.discrete_filter().Ad.shape[0]
        info["output_names"] = list(est.output_names)
    info["single_precision"] = single_precision_criterion(pm)
    opts = {"estimator": estimator, "n_modes": int(n_modes), "rate_hz": rate_hz,
            "base_input": base_input, **{k: _jsonable(v) for k, v in options.items()}}
    est.reset()
    return Design(kind="estimator", estimator=estimator, controller=None, form=form,
                  predictor=predictor, base_input=base_input, dt=dt, n_states=int(n),
                  constants=tuple([_const("DT", dt, "s", "sample time")] + consts),
                  extra=tuple(extra), info=info, sensor=sensor, options=opts,
                  estimator_object=est, precision_model=pm)


# ---------------------------------------------------------------------------
# controller

def design_controller(sensor: Sensor, *, controller: str = "mrcpe", sample,
                      estimator: str = "kalman", n_modes: int = 4, rate_hz: float = 100e3,
                      stage=None, surface_position: float = 2e-6, reference=None,
                      estimator_options: dict | None = None,
                      plant_step: float = 1e-6) -> Design:
    """The export design of the whole force controller of the loop
    (docs/theory.md section 8): estimator, desired-motion block with its
    outer integral, the two cascaded observers and the MRC-PE or PI law,
    with the amplifier clip.

    Parameters
    ----------
    sensor : Sensor
    controller : {"mrcpe", "pi"}
        Designed for ``stage`` at ``rate_hz`` as the loop designs it
        (:func:`~piezocantilever.control.make_controller`).
    sample : Sample
        The sample of the test record; its stiffness at 100 nN is the
        assumed k_a unless ``reference`` is given.
    estimator : {"kalman", "inverse", "lpm", "observer"}
        Built as :func:`~piezocantilever.control.simulate_loop` builds it
        (base position input), unless ``estimator_options`` are given.
    n_modes : int
        Modes of the estimator's DPM.
    rate_hz : float
        Controller rate [Hz].
    stage : Stage, optional
        Default :class:`~piezocantilever.control.Stage`.
    surface_position : float
        Surface position along the advance found on approach [m]; the
        state that ``NAME_init`` starts from.
    reference : ForceReference, optional
    estimator_options : dict, optional
        Options of :func:`~piezocantilever.estimation.make_estimator`.
    plant_step : float
        The loop's plant sub-step [s] (``simulate_loop``'s default). The
        loop's controller period is h n_sub with n_sub = ceil(dt / plant_step)
        and h = dt / n_sub, which may differ from 1 / rate in the last bit;
        the observers and the outer integral use it, so the export does too.

    Returns
    -------
    Design
    """
    from ..control import MRCPE, ForceReference, Sample, Stage, make_controller
    from ..control.loop import loop_estimator
    from ..estimation import EstimationError, NyquistWarning, make_estimator
    from ..readout.noise import bridge_johnson_density
    _check_estimator_name(estimator)
    rate_hz = _check_rate(rate_hz)
    dt = 1.0 / rate_hz
    if controller not in ("mrcpe", "pi"):
        raise ExportError(f"controller = {controller!r} must be 'mrcpe' or 'pi'")
    if not isinstance(sample, Sample):
        raise ExportError(f"sample must be a Sample, got {type(sample).__name__}")
    stage = stage or Stage()
    if not math.isfinite(surface_position):
        raise ExportError(f"surface position = {surface_position!r} m must be finite")
    if reference is None:
        reference = ForceReference(assumed_stiffness=sample.nominal_stiffness(100e-9))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            if estimator_options:
                est = make_estimator(estimator, sensor, dt=dt, n_modes=n_modes,
                                     base_input="position", **estimator_options)
            else:
                est = loop_estimator(estimator, sensor, dt=dt, n_modes=n_modes,
                                     voltage_sigma_density=bridge_johnson_density(sensor),
                                     position_rms=stage.sensor.noise_rms)
        except (EstimationError, TypeError) as exc:
            raise ExportError(f"estimator {estimator!r}: {exc}") from None
        ctrl = make_controller(controller, stage, dt=dt)
    notes = [str(w.message) for w in caught if issubclass(w.category, (NyquistWarning,
                                                                       UserWarning))]
    cr = ctrl.record(stage, dt=dt)
    lo_v, hi_v = stage.voltage_limits
    lo_t, hi_t = stage.travel
    u0 = surface_position / stage.gain
    if not (lo_v <= u0 <= hi_v and lo_t <= surface_position <= hi_t):
        raise ExportError(f"surface position {surface_position!r} m is outside the stage's "
                          "reach")
    if estimator == "observer":
        ec, extra, pm = _paper_parts(est)
        form = "paper"
        n = est.inverse_filter.Ad.shape[0]
    else:
        form, ec, extra, pm = _linear_parts(est)
        n = est.discrete_filter().Ad.shape[0]
    predictor = any(c.name == "PA" for c in ec)
    if not (math.isfinite(plant_step) and plant_step > 0):
        raise ExportError(f"plant_step = {plant_step!r} s must be positive")
    n_sub = max(1, int(math.ceil(dt / plant_step - 1e-9)))
    dt_loop = (dt / n_sub) * n_sub
    consts = [_const("DT", dt_loop, "s", "controller period (the loop's h n_sub) of the "
                     "observers and the outer integral")] + ec + [
        _const("K_C", sensor.stiffness, "N/m", "cantilever tip stiffness k = 3 EI / L^3 "
               "(tip deflection w_L = f_hat / k)"),
        _const("K_ASSUMED", reference.assumed_stiffness, "N/m", "assumed sample stiffness "
               "k_a (desired indentation f_d / k_a)"),
        _const("OMEGA_I", reference.integral_rate, "rad/s", "outer force-integral crossover "
               "omega_I"),
        _const("TOL_TRACK", reference.tracking_tolerance, "m", "the outer integral freezes "
               "while |a_meas - a_d| exceeds this"),
        _const("TRAVEL_LO", lo_t, "m", "lower travel limit of the advance (a_d clamp)"),
        _const("TRAVEL_HI", hi_t, "m", "upper travel limit of the advance (a_d clamp)"),
        _const("U_LO", lo_v, "V", "lowest amplifier command"),
        _const("U_HI", hi_v, "V", "highest amplifier command"),
        _const("STAGE_GAIN", stage.gain, "m/V", "stage gain g_s (initial command = position / "
               "g_s)"),
        _const("INITIAL_POSITION", surface_position, "m", "surface position along the advance "
               "at start (NAME_init)")]
    if isinstance(ctrl, MRCPE):
        consts += [
            _const("K0_POS", cr.position.k0, "1/s", "position observer (a -> a') gain k0"),
            _const("K1_POS", cr.position.k1, "m/s^2", "position observer switching gain k1"),
            _const("K2_POS", cr.position.k2, "1/s^2", "position observer gain k2"),
            _const("K0_VEL", cr.velocity.k0, "1/s", "velocity observer (a' -> a'') gain k0"),
            _const("K1_VEL", cr.velocity.k1, "m/s^3", "velocity observer switching gain k1"),
            _const("K2_VEL", cr.velocity.k2, "1/s^2", "velocity observer gain k2"),
            _const("SLOPE", cr.slope, "1/s", "sliding-surface slope lambda"),
            _const("GAIN", cr.gain, "m/s^2", "switching gain K"),
            _const("BOUNDARY", cr.boundary, "m/s", "boundary layer Phi of sat(s / Phi)"),
            _const("B_HAT", cr.b_hat, "m/s^2/V", "input gain b_hat used by the law"),
            _const("DAMP", cr.damp, "1/s", "stage model 2 zeta_s omega_s in f_n"),
            _const("OMEGA_SQ", cr.omega_sq, "1/s^2", "stage model omega_s^2 in f_n")]
        n_int = 2  # the outer integral, the time-delay form of the law
        pm = pm + [("position observer", *vso_recursion(cr.position.k0, cr.position.k2,
                                                        dt_loop)),
                   ("velocity observer", *vso_recursion(cr.velocity.k0, cr.velocity.k2,
                                                        dt_loop))]
        obs = {"position_observer": vars(ctrl.position_observer),
               "velocity_observer": vars(ctrl.velocity_observer)}
    else:
        consts += [_const("KP", cr.kp, "V/m", "PI proportional gain kp"),
                   _const("KI", cr.ki, "V/(m s)", "PI integral gain ki")]
        n_int = 2  # the outer integral, the PI integrator
        from ..control.controllers import pi_observers
        po, vo = pi_observers(dt)
        obs = {"note": "the loop's observers beside a PI only feed its recorded estimates; "
                       "the exported PI step leaves them out",
               "position_observer": vars(po), "velocity_observer": vars(vo)}
    info = {"notes": list(est.notes), "estimator_info": _jsonable(getattr(est, "info", {})),
            "warnings": notes,
            "controller": _jsonable(ctrl.to_dict()), "observers": _jsonable(obs),
            "reference": {"assumed_stiffness_n_per_m": reference.assumed_stiffness,
                          "integral_rate_rad_s": reference.integral_rate,
                          "tracking_tolerance_m": reference.tracking_tolerance},
            "stage": {"resonance_hz": stage.resonance_hz, "damping_ratio": stage.damping_ratio,
                      "gain_m_per_v": stage.gain, "travel_m": list(stage.travel),
                      "voltage_limits_v": list(stage.voltage_limits),
                      "hysteresis": stage.hysteresis is not None},
            "sample": _jsonable(sample.to_dict()),
            "hold_assumptions": _hold_assumptions(sensor, estimator, n_modes, "position", dt,
                                                  in_loop=True),
            "single_precision": single_precision_criterion(pm, integrators=n_int)}
    opts = {"controller": controller, "estimator": estimator, "n_modes": int(n_modes),
            "rate_hz": rate_hz, "surface_position_m": float(surface_position),
            "plant_step_s": float(plant_step),
            "sample": _jsonable(sample.to_dict()),
            "estimator_options": _jsonable(estimator_options or {})}
    from ..control import Surface
    loop = dict(sample=sample, controller=ctrl, estimator=est, stage=stage,
                surface=Surface(position=float(surface_position)), reference=reference,
                rate_hz=rate_hz, estimator_modes=int(n_modes), plant_step=float(plant_step))
    est.reset()
    return Design(kind="controller", estimator=estimator, controller=controller, form=form,
                  predictor=predictor, base_input="position", dt=dt, n_states=int(n),
                  constants=tuple(consts), extra=tuple(extra), info=info, sensor=sensor,
                  options=opts, estimator_object=est, loop=loop, precision_model=pm)
