"""Constrained optimisation of a cantilever design over geometry and bias.

Goal ``force-resolution``: the DPM's minimum detectable force over a band
(:func:`piezocantilever.readout.noise.resolution`, ``mdf_dynamic``), searched
again under the static lumped figure for comparison. Variables are
:data:`VARIABLES` (``end`` as the fraction L2 / L), constraints
:data:`CONSTRAINTS` written like ``"f1>=20kHz"``. The two figures, how the
resistor follows the variables, the constraints and the search:
docs/theory.md section 11.9.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.optimize import minimize

from ..beam.modes import mode_set
from ..units import parse_quantity
from ..errors import DesignError, ParameterError, UnitError
from ..io.naming import key
from ..parameters import Sensor, SensorArrays
from ..progress import progress
from ..beam.fluid import fluid_modes
from ..readout.thermal import self_heating
from ..readout.noise import (BOLTZMANN, NoiseModel, ResistorGeometry, bias_power,
                             check_band, resolution)
from ..results import Result

__all__ = ["DesignError", "Constraint", "parse_constraint", "DesignResult",
           "optimize_design", "VARIABLES", "CONSTRAINTS", "GOALS", "evaluate_design"]

GOALS = ("force-resolution",)
VARIABLES = ("thickness", "length", "width", "end", "bias")
CONSTRAINTS = {"f1": "Hz", "power": "W", "stiffness": "N/m", "resistance": "ohm",
               "thickness": "m", "length": "m", "width": "m", "bias": "V",
               "temperature": "K"}  # temperature: the self-heating's max rise (theory 16.6)
_UNITS = {**CONSTRAINTS, "end": "m"}


@dataclass(frozen=True)
class Constraint:
    """``quantity op limit`` with op ``>=`` or ``<=``, limit in SI units."""

    quantity: str
    op: str
    limit: float
    text: str = ""

    def __post_init__(self) -> None:
        if self.quantity not in CONSTRAINTS:
            raise DesignError(f"constraint on {self.quantity!r} is not supported; choose from "
                              f"{', '.join(CONSTRAINTS)}")
        if self.op not in (">=", "<="):
            raise DesignError(f"constraint operator {self.op!r} must be '>=' or '<='")
        if not (math.isfinite(self.limit) and self.limit > 0):
            raise DesignError(f"constraint limit {self.limit!r} must be positive and finite")

    def slack(self, value: float) -> float:
        """Relative slack, >= 0 when satisfied: value / limit - 1 or its negative."""
        r = value / self.limit - 1.0
        return r if self.op == ">=" else -r


_CON = re.compile(r"^\s*([a-z0-9_]+)\s*(>=|<=)\s*(.+?)\s*$")


def parse_constraint(text: str) -> Constraint:
    """``"f1>=20kHz"`` -> Constraint("f1", ">=", 20000.0)."""
    m = _CON.match(text or "")
    if not m:
        raise DesignError(f"constraint {text!r} must read QUANTITY>=VALUE or "
                          "QUANTITY<=VALUE, e.g. 'f1>=20kHz'")
    name, op, value = m.groups()
    if name not in CONSTRAINTS:
        raise DesignError(f"constraint {text!r}: {name!r} is not supported; choose from "
                          f"{', '.join(CONSTRAINTS)}")
    try:
        limit = parse_quantity(value, CONSTRAINTS[name], where=f"constraint {name}", bare="si")
    except UnitError as exc:
        raise DesignError(str(exc)) from None
    return Constraint(quantity=name, op=op, limit=limit, text=text.strip())


def _apply(sensor: Sensor, noise: NoiseModel, geometry, vals: dict):
    """The design with ``vals`` (docs/theory.md section 11.9): the resistor's start moves
    with the length, its end is the fraction ``end`` of it, the offset follows
    the thickness (:meth:`SensorArrays.around`), and the resistance and the
    carrier count follow the resistor's length."""
    c, pr = sensor.cantilever, sensor.piezoresistor
    L = vals.get("length", c.length)
    start, end = pr.start * L / c.length, vals.get("end", pr.end / c.length) * L
    changes = {"length": L, "width": vals.get("width", c.width),
               "thickness": vals.get("thickness", c.thickness), "start": start, "end": end,
               "bias": vals.get("bias", sensor.bridge.bias)}
    design = SensorArrays.around(sensor, {k: np.array([v]) for k, v in changes.items()})
    lp, lp0 = end - start, pr.length
    if geometry is not None:
        R = geometry.resistance(lp)
        N = geometry.carrier_count(lp) if geometry.carrier_concentration is not None \
            else noise.carrier_count
    else:
        R = pr.resistance * lp / lp0
        N = None if noise.carrier_count is None else noise.carrier_count * lp / lp0
    s = design.sensor(0).with_piezoresistor(resistance=R)
    if pr.offset is None:  # the default z = h / 2 stays the default
        s = s.with_piezoresistor(offset=None)
    nm = replace(noise, carrier_count=N) if N is not None else noise
    return s, nm


def evaluate_design(sensor: Sensor, noise: NoiseModel, *, band, points: int = 400) -> dict:
    """The quantities a design is judged by, in SI units.

    ``mdf_dpm`` [N] is the DPM figure (``mdf_dynamic``); ``mdf_lumped`` [N]
    the static lumped one (docs/theory.md section 11.9).
    """
    lo, hi = check_band(sensor, band)
    r = resolution(sensor, noise, band=(lo, hi), points=points)
    if sensor.fluid.is_vacuum:
        w1 = float(mode_set(sensor, 1).omega[0])
        q1 = 1.0 / (2.0 * sensor.damping.zeta(1)[0])
    else:  # the resonance and Q in the medium (theory 16.3)
        fm = fluid_modes(sensor, 1)
        w1 = float(2 * math.pi * fm.fluid_frequency_hz[0])
        q1 = float(fm.quality_factor[0])
    # static lumped figure: all sources but the shaped thermomechanical one,
    # plus white thermomechanical force noise, over the LPM sensitivity
    v2 = sum(r.rms[k] ** 2 for k in ("johnson", "hooge", "amplifier", "base_sensor"))
    tm_force = 4 * BOLTZMANN * noise.temperature * sensor.stiffness / (w1 * q1) * (hi - lo)
    mdf_lumped = math.sqrt(v2 / r.lumped_sensitivity ** 2 + tm_force)
    c = sensor.cantilever
    return {"mdf_dpm": r.mdf_dynamic, "mdf_static": r.mdf_static, "mdf_lumped": mdf_lumped,
            "f1": w1 / (2 * math.pi), "power": bias_power(sensor)["per_arm_w"],
            "stiffness": sensor.stiffness, "resistance": sensor.piezoresistor.resistance,
            "thickness": c.thickness, "length": c.length, "width": c.width,
            "bias": sensor.bridge.bias, "end": sensor.piezoresistor.end,
            "sensitivity": r.sensitivity, "lumped_sensitivity": r.lumped_sensitivity,
            "temperature": self_heating(sensor).max_rise}


@dataclass(frozen=True)
class DesignResult(Result):
    """Outcome of :func:`optimize_design` (SI units throughout).

    ``optimum`` and ``lumped_optimum`` hold :func:`evaluate_design` of the
    best design under the DPM figure and under the static lumped figure;
    ``constraints`` lists each constraint at the DPM optimum (``constraint``
    as written, ``quantity``, ``value`` and ``limit`` in SI ``unit``,
    ``slack``, ``active``), then each search bound the optimum sits on
    (``"upper bound of bias"``); the bound of ``end``, searched as the
    fraction L2 / L, is given in metres at the optimum's length. ``starts``
    gives each start's outcome.
    """

    goal: str
    band: tuple
    vary: tuple
    nominal: dict
    optimum: dict
    lumped_optimum: dict
    constraints: tuple
    starts: tuple
    sensor: Sensor
    feasible: bool

    def to_dict(self) -> dict:
        dpm_of_lumped = self.lumped_optimum["mdf_dpm"]
        return {
            "goal": self.goal, key("band", "Hz"): list(self.band), "vary": list(self.vary),
            "units": self.quantity_units(),
            "nominal": self.nominal, "optimum": self.optimum,
            "lumped_optimum": self.lumped_optimum,
            "dpm_vs_lumped": {
                key("mdf_of_dpm_optimum", "N"): self.optimum["mdf_dpm"],
                key("mdf_of_lumped_optimum_by_dpm", "N"): dpm_of_lumped,
                key("mdf_of_lumped_optimum_as_claimed", "N"): self.lumped_optimum["mdf_lumped"],
                "lumped_design_worse_by": dpm_of_lumped / self.optimum["mdf_dpm"] - 1.0,
                "lumped_claim_optimistic_by": 1.0 - self.lumped_optimum["mdf_lumped"]
                / dpm_of_lumped,
            },
            "constraints": list(self.constraints), "starts": list(self.starts),
            "feasible": self.feasible,
        }

    def quantity_units(self) -> dict:
        """SI unit of each quantity of :func:`evaluate_design` ("" for a fraction)."""
        return {k: _UNITS.get(k, "N" if k.startswith("mdf") else "V/N") for k in self.optimum}

    def columns(self) -> dict:
        """One row per quantity: its unit and its value at the nominal design,
        the DPM optimum and the lumped optimum (SI); the units differ by row, so
        :meth:`column_units` is empty and the ``unit`` column gives them."""
        names, units = list(self.optimum), self.quantity_units()
        return {"quantity": np.array(names), "unit": np.array([units[n] for n in names]),
                **{k: np.array([getattr(self, k)[n] for n in names], float)
                   for k in ("nominal", "optimum", "lumped_optimum")}}

    def plot(self):
        """Minimum detectable forces compared
        (:func:`piezocantilever.plotting.design.plot_design`)."""
        from ..plotting.design import plot_design
        return plot_design(self)


def _current(sensor: Sensor, name: str) -> float:
    """The design's value of a variable (``end`` as the fraction L2 / L)."""
    if name == "end":
        return sensor.piezoresistor.end / sensor.cantilever.length
    return sensor.bridge.bias if name == "bias" else getattr(sensor.cantilever, name)


def _default_bounds(sensor: Sensor, name: str) -> tuple[float, float]:
    if name == "end":
        return max(0.05, (sensor.piezoresistor.start / sensor.cantilever.length) + 0.02), 1.0
    if name == "bias":
        return 0.1, 10.0  # [V]
    v = _current(sensor, name)
    return v / 3, v * 3


def _check_vary(vary) -> tuple:
    """``vary`` as a tuple of distinct names of :data:`VARIABLES`."""
    if isinstance(vary, str):
        vary = [v.strip() for v in vary.split(",") if v.strip()]
    vary = tuple(vary)
    if not vary:
        raise DesignError("nothing to vary: give at least one of " + ", ".join(VARIABLES))
    bad = next((v for v in vary if v not in VARIABLES), None)
    if bad is not None:
        raise DesignError(f"cannot vary {bad!r}; choose from {', '.join(VARIABLES)}")
    if len(set(vary)) != len(vary):
        raise DesignError(f"variable list {list(vary)} names one twice")
    return vary


def _search_box(sensor: Sensor, vary: tuple, bounds) -> tuple[np.ndarray, np.ndarray]:
    """The (low, high) bound of each varied quantity, given or default."""
    bounds = dict(bounds or {})
    extra = next((k for k in bounds if k not in vary), None)
    if extra is not None:
        raise DesignError(f"bounds given for {extra!r}, which is not varied")
    box = [bounds.get(v, _default_bounds(sensor, v)) for v in vary]
    for v, (a, b) in zip(vary, box):
        if not (0 < a < b and math.isfinite(b)):
            raise DesignError(f"bounds of {v!r} = ({a!r}, {b!r}) must satisfy 0 < low < high")
    return np.array([a for a, _ in box], float), np.array([b for _, b in box], float)


@dataclass
class _Search:
    """The SLSQP search of one problem on the unit cube (each variable in log
    scale within its bounds): the designs evaluated so far (shared by both
    figures), the objective and the constraints."""

    sensor: Sensor
    noise: NoiseModel
    geometry: ResistorGeometry | None
    band: tuple
    vary: tuple
    lo: np.ndarray
    hi: np.ndarray
    points: int
    cons: tuple
    _cache: dict = field(default_factory=dict)

    def design(self, u: np.ndarray) -> tuple[Sensor, NoiseModel]:
        vals = dict(zip(self.vary, np.exp(np.log(self.lo) + np.clip(u, 0, 1)
                                          * (np.log(self.hi) - np.log(self.lo)))))
        return _apply(self.sensor, self.noise, self.geometry, vals)

    def evaluate(self, u) -> dict | None:
        """:func:`evaluate_design` at ``u``, or None where the design is invalid."""
        at = tuple(np.round(np.asarray(u, float), 12))
        if at not in self._cache:
            try:
                self._cache[at] = evaluate_design(*self.design(np.asarray(u, float)),
                                                  band=self.band, points=self.points)
            except ParameterError:
                self._cache[at] = None
        return self._cache[at]

    def slacks(self, u) -> np.ndarray:
        e = self.evaluate(u)
        return -np.ones(len(self.cons)) if e is None else np.array(
            [c.slack(e[c.quantity]) for c in self.cons])

    def start_points(self, starts: int, seed: int) -> list[np.ndarray]:
        """The nominal design and ``starts - 1`` seeded random points (the same
        for either figure)."""
        rng = np.random.default_rng(seed)
        x = np.array([_current(self.sensor, v) for v in self.vary], float)
        nominal = np.clip((np.log(x) - np.log(self.lo)) / (np.log(self.hi) - np.log(self.lo)),
                          0, 1)
        return [nominal] + [rng.uniform(0, 1, len(self.vary)) for _ in range(starts - 1)]

    def descend(self, figure: str, u0: np.ndarray) -> dict:
        """One SLSQP search of ``figure`` from ``u0``."""
        def objective(u):
            e = self.evaluate(u)
            return 50.0 if e is None else math.log(e[figure] * 1e12)
        kw = {"constraints": [{"type": "ineq", "fun": self.slacks}]} if self.cons else {}
        res = minimize(objective, u0, method="SLSQP", bounds=[(0, 1)] * len(u0),
                       options={"maxiter": 200, "ftol": 1e-10}, **kw)
        e = self.evaluate(res.x)
        feas = e is not None and all(c.slack(e[c.quantity]) >= -1e-6 for c in self.cons)
        return {"u": res.x, "eval": e, "feasible": bool(feas),
                "objective": None if e is None else e[figure],
                "iterations": int(res.nit), "message": str(res.message)}

    def run(self, figure: str, starts: int, seed: int, bar) -> tuple[dict, list, bool]:
        """Every start under ``figure``: (the best, all runs, whether any is feasible);
        the best feasible run wins, else the best valid one."""
        outs = []
        for k, u0 in enumerate(self.start_points(starts, seed)):
            outs.append({"start": k, **self.descend(figure, u0)})
            bar.update(1)
        good = [o for o in outs if o["feasible"]]
        pool = good or [o for o in outs if o["eval"] is not None]
        return min(pool, key=lambda o: o["objective"]), outs, bool(good)


def _report_rows(prob: _Search, best: dict, length: float) -> list[dict]:
    """Each constraint at the optimum (value, slack, whether active), then the
    search bounds the optimum sits on, as active constraints (``end`` in
    metres at the optimum's length ``length``)."""
    rows = [{"constraint": c.text or f"{c.quantity}{c.op}{c.limit}", "quantity": c.quantity,
             "value": v, "limit": c.limit, "unit": _UNITS[c.quantity], "slack": c.slack(v),
             "active": bool(abs(c.slack(v)) < 1e-3)}
            for c in prob.cons for v in [best["eval"][c.quantity]]]
    for v, a, b, uv in zip(prob.vary, prob.lo, prob.hi, best["u"]):
        if uv < 1e-4 or uv > 1 - 1e-4:
            side, bound = ("lower", float(a)) if uv < 0.5 else ("upper", float(b))
            bound *= length if v == "end" else 1.0  # searched as L2 / L
            rows.append({"constraint": f"{side} bound of {v}", "quantity": v, "value": bound,
                         "limit": bound, "unit": _UNITS[v], "slack": 0.0, "active": True})
    return rows


def optimize_design(sensor: Sensor, noise: NoiseModel, *, band, goal: str = "force-resolution",
                    vary=("thickness", "end", "bias"), constraints=(), bounds=None,
                    geometry: ResistorGeometry | None = None, starts: int = 6, seed: int = 0,
                    points: int = 300) -> DesignResult:
    """Optimise ``vary`` (names of :data:`VARIABLES`, or one comma-separated
    string) of ``sensor`` with readout ``noise`` for ``goal`` over ``band``
    [Hz] under ``constraints`` (:class:`Constraint` or its text); a
    :class:`DesignResult`.

    ``bounds`` maps a variable to its (low, high) in SI units (``end`` as
    the fraction L2 / L); by default a factor 3 either way for the geometry,
    L2/L in [0.05, 1] and bias in [0.1, 10] V. A ``geometry`` makes the
    resistance and carrier count follow the resistor length. Each of the
    ``starts`` (the nominal design and ``starts - 1`` seeded random ones) is
    searched under both figures, counted by a progress bar
    (:func:`piezocantilever.progress.progress`).
    """
    if goal not in GOALS:
        raise DesignError(f"goal = {goal!r} must be one of {list(GOALS)}")
    vary = _check_vary(vary)
    if isinstance(starts, bool) or not isinstance(starts, int) or starts < 1:
        raise DesignError(f"starts = {starts!r} must be an integer >= 1")
    cons = tuple(parse_constraint(c) if isinstance(c, str) else c for c in constraints)
    band = check_band(sensor, band)
    lo, hi = _search_box(sensor, vary, bounds)
    search = _Search(sensor=sensor, noise=noise, geometry=geometry, band=band, vary=vary,
                     lo=lo, hi=hi, points=points, cons=cons)
    # each start is a full SLSQP search, under the DPM figure and the lumped one
    with progress(total=2 * starts, desc="design", unit="start") as bar:
        best, outs, feasible = search.run("mdf_dpm", starts, seed, bar)
        best_l, _, _ = search.run("mdf_lumped", starts, seed, bar)
    sensor_opt, _ = search.design(best["u"])
    nominal = evaluate_design(*_apply(sensor, noise, geometry, {}), band=band, points=points)
    return DesignResult(goal=goal, band=band, vary=vary, nominal=nominal,
                        optimum=best["eval"], lumped_optimum=best_l["eval"],
                        constraints=tuple(_report_rows(search, best,
                                                       sensor_opt.cantilever.length)),
                        starts=tuple(
                            {"start": o["start"], "feasible": o["feasible"],
                             key("mdf_dpm", "N"): o["objective"], "iterations": o["iterations"],
                             "message": o["message"]} for o in outs),
                        sensor=sensor_opt, feasible=feasible)
