"""What an exported estimator or controller runs: every constant with its name,
shape, unit and meaning, taken from the very arrays the Python code runs
(docs/theory.md section 14).

The export never re-derives a filter. It reads the realisation the Python
object steps through (section 14.1), so that the C code, evaluated statement
by statement in the same order, agrees with Python at round-off: a linear
estimator's packed recursion (:func:`linear_parts`), the paper's observer
path (:func:`paper_parts`), and, for the closed loop, the estimator's own
recursion as ``kernels.loop.run_loop`` steps it. The criterion of single
precision over these recursions is in :mod:`.precision`; the designs that
assemble them, in :mod:`.designs`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import ExportError
from ..kernels import filters
from ..models import dpm
from ..models.plant import FOH_LIMIT
from ..parameters import Sensor
from .precision import vso_recursion

__all__ = ["ExportError", "Constant", "Design", "CAUSAL_ESTIMATORS", "const", "linear_parts",
           "paper_parts", "hold_assumptions", "check_estimator_name",
           "structural_zeros"]

CAUSAL_ESTIMATORS = ("kalman", "inverse", "lpm", "observer")
_SS = "state r per state c"  # the unit of a state matrix


@dataclass(frozen=True)
class Constant:
    """One constant of the exported step."""

    name: str
    value: np.ndarray  # float64, 0-d for a scalar
    unit: str  # its SI unit
    meaning: str  # one sentence
    labels: tuple[str, ...] = ()  # the rows of a matrix (states) or the entries of a
    # vector, for the comments of the C code

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(self.value.shape)

    def to_dict(self) -> dict:
        return {"name": self.name, "shape": list(self.shape), "unit": self.unit,
                "meaning": self.meaning, "data": self.value.tolist()}


def _per(base_unit: str) -> str:
    """The unit of an input matrix with columns [voltage, base]."""
    return f"state per V, state per {base_unit}"


def const(name, value, unit, meaning, labels=()) -> Constant:
    arr = np.array(value, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise ExportError(f"constant {name} ({meaning}) holds a non-finite value: the design "
                          "cannot be exported")
    arr.setflags(write=False)
    return Constant(name=name, value=arr, unit=unit, meaning=meaning, labels=tuple(labels))


@dataclass(frozen=True)
class Design:
    """Everything one export writes: the step's constants and its description."""

    kind: str  # "estimator" or "controller"
    estimator: str  # "kalman", "inverse", "lpm" or "observer"
    controller: str | None  # "mrcpe", "pi", or None for an estimator
    form: str  # how the estimator's filter is realised in the step: "modal", "dense", "paper"
    predictor: bool  # a Kalman prediction step runs on a missing voltage sample
    base_input: str  # the estimator's base signal, "position" or "acceleration" (a
    # controller reads the stage position)
    dt: float  # sample time [s]
    n_states: int  # states of the estimator's filter (0 for none)
    constants: tuple[Constant, ...]  # what the C step uses, in the order of the C file
    extra: tuple[Constant, ...]  # further matrices for the JSON/MAT targets only (all
    # outputs, the filter in its own coordinates, the modal basis)
    info: dict  # JSON-ready description: the estimator's notes and info, the hold
    # assumptions, the controller, the criterion for single precision
    sensor: Sensor
    options: dict  # the arguments that made the design (provenance)
    # the Python estimator (and, for a controller, the keyword arguments of
    # control.simulate_loop) that produce the reference outputs of the test vectors
    estimator_object: object = field(repr=False, default=None)
    loop: dict | None = field(repr=False, default=None)

    def constant(self, name: str) -> Constant:
        for c in self.constants + self.extra:
            if c.name == name:
                return c
        raise KeyError(name)

    @property
    def rate_hz(self) -> float:
        """The sample rate [Hz] as the design was given it (not 1 / dt, which
        need not round back to it)."""
        return float(self.options.get("rate_hz", 1.0 / self.dt))


# ---------------------------------------------------------------------------
# estimators

def _modes(m) -> str:
    return "modes " + ", ".join(map(str, m)) if m else "no mode"


def hold_assumptions(sensor: Sensor, estimator: str, n_modes: int, base_input: str,
                     dt: float, *, in_loop: bool) -> dict:
    """How the exported step takes its inputs between and at the samples
    (docs/theory.md sections 6 and 14)."""
    out = {"voltage": "V_o sampled at t_k and used at t_k (no delay inside the step)",
           "force": "LPM inverse with a second-order Butterworth band limit, sampled with a "
           "zero-order hold (docs/theory.md section 5)" if estimator == "lpm" else
           "zero-order hold: the estimate at t_k is the force over [t_k, t_k+1)"}
    if estimator == "observer":
        out["base"] = ("measured S'' used as held over the sample" if base_input ==
                       "acceleration" else "S'' from two cascaded variable-structure "
                       "observers on the sampled S (explicit Euler)")
    elif base_input != "position":
        out["base"] = "S'' zero-order held over [t_k, t_k+1)"
    elif estimator == "lpm":
        out["base"] = "S'' from the centred second difference of S, one memory state S[k-1]"
    else:
        f = dpm(sensor, n_modes, form="static-correction").modes.omega / (2 * math.pi)
        slow = [i + 1 for i, fi in enumerate(f) if fi * dt < FOH_LIMIT]
        fast = [i + 1 for i, fi in enumerate(f) if fi * dt >= FOH_LIMIT]
        out["base"] = (f"S piecewise linear (triangle hold) for {_modes(slow)} (below "
                       f"{FOH_LIMIT:g} fs); centred second difference of S, one memory "
                       f"state S[k-1], for {_modes(fast)}")
        out["mode_frequencies_hz"] = [float(x) for x in f]
    # one rule for the estimator, standalone or in the loop (kernels.filters.step)
    rule = ("a NaN voltage: prediction step (no measurement update); a NaN base: the last "
            "estimate is held, the state untouched" if estimator == "kalman" else
            "a NaN voltage or base: the last estimate is held, the state untouched")
    if in_loop:
        rule = ("estimator: " + rule + "; controller: a NaN stage position or a non-finite "
                "demand holds the command, nothing integrates, the observers wait (safe "
                "state, flagged in safe_hold; docs/theory.md section 14.3)")
    out["missing_samples"] = rule
    return out


def check_estimator_name(name: str) -> None:
    if name == "offline":
        raise ExportError("estimator 'offline' cannot be exported: it inverts a whole record "
                          "non-causally (each estimate needs later samples), so it has no "
                          f"real-time step; choose one of {list(CAUSAL_ESTIMATORS)}")
    if name not in CAUSAL_ESTIMATORS:
        raise ExportError(f"estimator {name!r} is unknown; choose one of "
                          f"{list(CAUSAL_ESTIMATORS)}")


ROUND_OFF = 8 * np.finfo(float).eps  # relative size of a structural zero's residue


def structural_zeros(a, groups=None) -> np.ndarray:
    """``a`` with the round-off residues of its structure's zeros set to exact
    zeros (docs/theory.md section 14.7), so the step never multiplies them.

    An entry is a residue when it is at most ``ROUND_OFF`` times the largest
    magnitude of its group: the whole array, or the columns listed in each
    of ``groups`` (docs/theory.md section 14.10).
    """
    out = np.array(a, dtype=float)
    for g in [slice(None)] if groups is None or out.ndim < 2 else groups:
        block = out[..., g]
        block[np.abs(block) <= ROUND_OFF * np.max(np.abs(block), initial=0.0)] = 0.0
        out[..., g] = block
    return out


def random_walk_split(A, B) -> dict | None:
    """The prediction step x <- A x + B u with its random-walk pole (an
    eigenvalue 1 of ``A``) split off as an exact integrator z <- z + g u,
    g = w B, and the rest A_r = A - v w, B_r = B - v g (docs/theory.md
    section 14.7; v, w the right and left eigenvectors of the pole, w v = 1).

    Returns None (the dense step is kept) unless A has exactly one eigenvalue
    within 1e-9 of 1 with a well-conditioned eigenvector (an integrated random
    walk, a double pole, keeps the dense form).
    """
    lam, V = np.linalg.eig(A)
    near = np.flatnonzero(np.abs(lam - 1.0) < 1e-9)
    if near.size != 1 or np.linalg.cond(V) > 1e8:
        return None
    i = int(near[0])
    v = structural_zeros(np.real(V[:, i]))
    w = structural_zeros(np.real(np.linalg.inv(V)[i]))
    g = w @ B
    g[np.abs(g) <= ROUND_OFF * (np.abs(w) @ np.abs(B))] = 0.0  # a residue of the sum
    return {"A": structural_zeros(A - np.outer(v, w)), "B": structural_zeros(B - np.outer(v, g),
                                                                           [[0], [1]]),
            "v": v, "w": w, "g": g}


def _prediction_constants(pA, pB, pC, pD, bu, states) -> list:
    """The constants of the Kalman prediction step (the ``P*`` tables): the
    dense step, or its split with the random walk as an exact integrator."""
    pC0 = structural_zeros(pC[0])
    split = random_walk_split(pA, pB)
    what = "dense" if split is None else "without its random-walk pole (split as PV z)"
    pA = structural_zeros(pA) if split is None else split["A"]
    pB = structural_zeros(pB, [[0], [1]]) if split is None else split["B"]
    out = [const("PA", pA, _SS, f"prediction step state matrix ({what}; no measurement "
                 "update), run on a missing voltage", states),
           const("PB", pB, _per(bu), "prediction step input matrix (the voltage column is "
                 "zero)", states),
           const("PC", pC0, "N per unit of state", "force estimate of the prediction step",
                 states),
           const("PD", pD[0], f"N/V, N/{bu}", "direct force of the prediction step (voltage "
                 "entry zero)", ("voltage", "base"))]
    if split is not None:
        out += [const("PV", split["v"], "state per unit of z", "random-walk eigenvector v: "
                      "the state is x_r + v z during a prediction", states),
                const("PW", split["w"], "z per unit of state", "its left eigenvector w "
                      "(w v = 1): z = w x when a prediction starts", states),
                const("PCV", float(pC0 @ split["v"]), "N per unit of z",
                      "force of the integrator z"),
                const("PG", float(split["g"][1]), f"z per {bu}",
                      "base input of the integrator z (z <- z + PG b)")]
    return out


_OUT_UNITS = {"force": "N", "tip_deflection": "m", "force_rate": "N/s"}


def _four(prefix: str, mats, what: str, units, meanings) -> list:
    """Four constants ``prefix`` A, B, C, D of one recursion (JSON and MAT only)."""
    return [const(f"{x}_{prefix}", m, u, f"{what}{t}")
            for x, m, u, t in zip("ABCD", mats, units, meanings)]


def linear_parts(est) -> tuple[str, list, list, list]:
    """The realisation a LinearFilterEstimator's ``update`` runs.

    Returns (form, constants for the step, extra matrices, its precision
    model: the recursion run). The arrays read here are the very ones
    ``update`` steps: the packed matrices of the estimator's
    :attr:`recursion` (:mod:`piezocantilever.kernels.filters`), with the
    round-off residues of their structural zeros set to zero
    (:func:`structural_zeros`) and the prediction step's random walk split off
    (:func:`random_walk_split`).
    """
    rec, f = est.recursion, est.discrete_filter()
    n = f.Ad.shape[0]
    bu, bname = ("m", "base position S") if est.base_input == "position" else \
        ("m/s^2", "base acceleration S''")
    names = tuple(getattr(est, "output_names", ("force",)))
    outs = ", ".join(names)
    states = tuple(f"state {i}" for i in range(n))
    M = np.asarray(rec.M)
    per_u = (f"output per V, output per {bu}",)
    if rec.form == filters.MODAL:
        form = "modal"
        A = np.diag(M[:n, 1]) + np.diag(M[1:n, 0], -1) + np.diag(M[:n - 1, 2], 1)
        B, C, D = M[:n, 3:5], M[n:, :n], M[n:, n:n + 2]
        consts = [const("TRI", structural_zeros(M[:n, :5], [[0, 1, 2], [3], [4]]),
                        f"1, 1, 1, state per V, state per {bu}",
                        "real modal recursion, one row per state r: x_r <- left x_(r-1) "
                        "(old) + diagonal x_r + right x_(r+1) + voltage gain V + base gain b; "
                        f"columns [left, diagonal, right, per V, per {bu}]", states)]
        extra = [const("T", np.asarray(est.state_transform), "filter state per modal state",
                       "modal basis: filter state = T @ modal state")]
        c_unit, a_what = ", ".join(_OUT_UNITS.get(o, "1") for o in names) + " per state", \
            " (tridiagonal, modal coordinates)"
    else:
        form = "dense"
        A, B, C, D = filters.unpack(M, n)
        A, B = structural_zeros(A), structural_zeros(B, [[0], [1]])
        consts = [const("A", A, _SS, "state matrix (dense), x <- A x + B u", states),
                  const("B", B, _per(bu), "input matrix (columns voltage, base)", states)]
        extra, c_unit, a_what = [], "output per state", ""
    consts += [const("C", structural_zeros(C[0]), "N per unit of state",
                     "force estimate from the states (before their update)", states),
               const("D", D[0], f"N/V, N/{bu}", f"direct force from the voltage and the "
                     f"{bname}", ("voltage", "base"))]
    extra += _four("run", (A, B, C, D), "", (_SS, _per(bu), c_unit) + per_u,
                   ("state matrix of the recursion run" + a_what,
                    "input matrix of the recursion run (columns voltage, base)",
                    f"output rows {outs} of the recursion run", f"direct terms of the outputs "
                    f"{outs}"))
    if rec.predict.shape[0]:
        pA, pB, pC, pD = filters.unpack(np.asarray(rec.predict), n)
        consts += _prediction_constants(pA, pB, pC, pD, bu, states)
        extra += [const("PC_run", pC, "output per state", "all output rows of the prediction "
                        "step"),
                  const("PD_run", pD, per_u[0], "all direct terms of the prediction step")]
    extra += _four("filter", (f.Ad, f.Bd, f.C, f.D), "the filter as designed",
                   (_SS, _per(bu), "output per state") + per_u,
                   (" (its own coordinates): state matrix",
                    ": input matrix (columns voltage, base)", f": output rows {outs}",
                    ": direct terms"))
    return form, consts, extra, [("estimator filter", A, B, C[0], D[0])]


def paper_parts(est) -> tuple[str, list, list, list]:
    """The paper path's constants as ``kernels.observers.paper_run`` uses them:
    ("paper", constants, no extra matrices, its precision model)."""
    par, filt = est.paper_path, est.inverse_filter
    dt, eps = float(par.dt), float(par.eps)
    states = tuple(f"state {i}" for i in range(filt.Ad.shape[0]))
    c = [const("PDT", dt, "s", "sample time of the paper path's observers and "
               "complementary filter"),
         const("K0V", par.v_k0, "1/s", "voltage observer output-injection gain k0"),
         const("K1V", par.v_k1, "V/s^2", "voltage observer switching gain k1"),
         const("K2V", par.v_k2, "1/s^2", "voltage observer integral gain k2")]
    rec = [("inverse filter", filt.Ad, filt.Bd, filt.C[0], filt.D[0]),
           ("voltage observer", *vso_recursion(par.v_k0, par.v_k2, dt))]
    if par.position:
        c += [const("K0A", par.s_k0, "1/s", "base position observer gain k0 (S -> S')"),
              const("K1A", par.s_k1, "m/s^2", "base position observer switching gain k1"),
              const("K2A", par.s_k2, "1/s^2", "base position observer gain k2"),
              const("K0B", par.r_k0, "1/s", "base rate observer gain k0 (S' -> S'')"),
              const("K1B", par.r_k1, "m/s^3", "base rate observer switching gain k1"),
              const("K2B", par.r_k2, "1/s^2", "base rate observer gain k2")]
        rec += [("base observer", *vso_recursion(par.s_k0, par.s_k2, dt)),
                ("base-rate observer", *vso_recursion(par.r_k0, par.r_k2, dt))]
    den = 1.0 + eps * dt
    c += [const("EPS_DT", eps * dt, "1", "complementary filter crossover eps [rad/s] times "
                "dt"),
          const("DENOM", den, "1", "complementary filter denominator 1 + eps dt (backward "
                "Euler)"),
          const("A", filt.Ad, _SS, "stabilised inverse with band limit: state matrix "
                "(dense)", states),
          const("B", filt.Bd, _per("m/s^2"), "its input matrix (columns complementary "
                "voltage V_c, base acceleration S'')", states),
          const("C", filt.C[0], "N per unit of state", "force from the states", states),
          const("D", filt.D[0], "N/V, N/(m/s^2)", "direct force from V_c and S''",
                ("V_c", "S''"))]
    rec.append(("complementary filter", np.array([[1.0 / den]]),
                np.array([[dt / den, eps * dt / den]]), np.array([1.0 / den]),
                np.array([dt / den, eps * dt / den])))
    return "paper", c, [], rec
