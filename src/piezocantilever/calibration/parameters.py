"""The parameters a calibration can fit: one registry of parameter objects
(docs/theory.md section 12.1).

Each :class:`CalibrationParameter` says how the fit sees it: its name and SI
unit, the dimensionless theta ~ 1 the optimiser moves, its bounds, how theta
changes a :class:`~piezocantilever.Sensor`, how the physical value is read back,
and how it enters the start-value alignment of
:mod:`piezocantilever.calibration.problem`. Adding a parameter is adding one
entry to :data:`PARAMETERS`; each theta, its bounds and the nuisance
parameters' data-derived scales (:data:`NUISANCE`): docs/theory.md section 12.6.
"""

from __future__ import annotations

import dataclasses
import math
import re
from dataclasses import dataclass
from typing import Callable

from ..errors import CalibrationError
from ..parameters import MAX_TIP_MASS_RATIO, Damping, Sensor
from ..readout.piezoresistor import gauge_factor

__all__ = ["CalibrationParameter", "NuisanceParameter", "PARAMETERS", "NUISANCE",
           "calibration_parameter", "build_sensor"]

_Q = re.compile(r"^q([1-9][0-9]?)$")

# changes to apply to a Sensor in one step: record name -> field -> value
Changes = dict


@dataclass(frozen=True)
class CalibrationParameter:
    """One fittable parameter of the Sensor (docs/theory.md section 12.6).

    ``apply(changes, nominal, theta, n_modes)`` records in ``changes`` what theta
    does to the ``nominal`` Sensor; parameters are applied in registry order, so
    ``offset`` sees the fitted thickness.
    """

    name: str  # its name in ``fit=``
    unit: str  # the SI unit of its physical value
    apply: Callable[[Changes, Sensor, float, int], None]
    value: Callable[[Sensor], float]  # the physical value of a Sensor [unit]
    start: Callable[[Sensor], float] = lambda nominal: 1.0  # theta of the nominal Sensor
    # bounds of theta, from the nominal Sensor and the fitted names
    bounds: Callable[[Sensor, tuple], tuple[float, float]] = \
        lambda nominal, names: (1e-6, math.inf)
    # f_1 ~ theta ** f1_power (to start the fit at a measured peak); None: no simple power
    f1_power: float | None = None
    moves_resonance: bool = False  # it moves the natural frequencies
    scales_signal: bool = False  # V_o ~ theta (to start the fit at a measured sensitivity)
    # its value may be zero: its uncertainty is judged against one theta unit, not the value
    may_be_zero: bool = False


@dataclass(frozen=True)
class NuisanceParameter:
    """A parameter of a data model, not of the Sensor: physical = theta * scale,
    ``scale`` set per fit from the data (:func:`dataclasses.replace`)."""

    name: str
    unit: str
    lower: float
    upper: float
    start: float
    scale: float = 1.0


def _thickness_bounds(nominal: Sensor, names: tuple) -> tuple[float, float]:
    z = nominal.piezoresistor.offset
    if z is not None and "offset" not in names:
        # an explicit offset stays inside the thinner beam
        return max(0.1, 2 * abs(z) / nominal.cantilever.thickness * (1 + 1e-9)), 10.0
    return 0.1, 10.0


def _set(record: str, field: str, value: Callable[[Sensor, float], float]):
    def apply(changes: Changes, nominal: Sensor, theta: float, n_modes: int) -> None:
        changes.setdefault(record, {})[field] = value(nominal, theta)
    return apply


def _apply_offset(changes: Changes, nominal: Sensor, theta: float, n_modes: int) -> None:
    h = changes.get("cantilever", {}).get("thickness", nominal.cantilever.thickness)
    changes.setdefault("piezoresistor", {})["offset"] = math.copysign(theta * h / 2,
                                                                      nominal.offset)


def _apply_gauge(changes: Changes, nominal: Sensor, theta: float, n_modes: int) -> None:
    pr = nominal.piezoresistor
    changes.setdefault("piezoresistor", {}).update(
        pi_longitudinal=pr.pi_longitudinal * theta, pi_transverse=pr.pi_transverse * theta)


PARAMETERS: dict[str, CalibrationParameter] = {p.name: p for p in (
    CalibrationParameter(
        "thickness", "m", _set("cantilever", "thickness",
                               lambda s, t: s.cantilever.thickness * t),
        value=lambda s: s.cantilever.thickness, bounds=_thickness_bounds,
        f1_power=1.0, moves_resonance=True),
    CalibrationParameter(
        "youngs_modulus", "Pa", _set("material", "youngs_modulus",
                                     lambda s, t: s.material.youngs_modulus * t),
        value=lambda s: s.material.youngs_modulus, bounds=lambda s, names: (0.1, 10.0),
        f1_power=0.5, moves_resonance=True),
    CalibrationParameter(
        "gauge", "-", _apply_gauge, value=lambda s: float(gauge_factor(s)),
        scales_signal=True),
    CalibrationParameter(
        "offset", "m", _apply_offset, value=lambda s: s.offset,
        start=lambda s: abs(s.offset) / (s.cantilever.thickness / 2),
        bounds=lambda s, names: (1e-3, 1.0), scales_signal=True),
    CalibrationParameter(
        "tip_mass", "kg", _set("cantilever", "tip_mass",
                               lambda s, t: t * (0.1 * s.beam_mass)),
        value=lambda s: s.cantilever.tip_mass,
        start=lambda s: s.cantilever.tip_mass / (0.1 * s.beam_mass),
        # theta * 0.1 m L over the beam mass of the thinnest beam searched (0.1 h):
        # mu stays within MAX_TIP_MASS_RATIO whatever thickness is fitted with it
        bounds=lambda s, names: (0.0, MAX_TIP_MASS_RATIO), moves_resonance=True,
        may_be_zero=True),
)}

NUISANCE: dict[str, NuisanceParameter] = {p.name: p for p in (
    # the bridge's imbalance v_0 of static data [V]; scale: the largest |V_o|
    NuisanceParameter("voltage_offset", "V", -math.inf, math.inf, 0.0),
    # the white floor of a thermal spectrum [V^2/Hz]; scale: the smallest PSD value
    NuisanceParameter("noise_floor", "V^2/Hz", 1e-6, math.inf, 1.0),
)}


def _quality_factor(i: int) -> CalibrationParameter:
    """Q of mode i (1-based): theta scales its nominal value."""
    def apply(changes: Changes, nominal: Sensor, theta: float, n_modes: int) -> None:
        qs = changes.setdefault("quality_factor", [
            1.0 / (2.0 * z) for z in nominal.damping.zeta(max(n_modes, i))])
        qs[i - 1] = 1.0 / (2.0 * nominal.damping.zeta(i)[i - 1]) * theta

    return CalibrationParameter(
        f"q{i}", "-", apply, value=lambda s: 1.0 / (2.0 * s.damping.zeta(i)[i - 1]))


def calibration_parameter(name: str) -> CalibrationParameter:
    """The registry entry of ``name`` (``q1``, ``q2``, ... built on request)."""
    if name in PARAMETERS:
        return PARAMETERS[name]
    m = _Q.match(name)
    if m:
        return _quality_factor(int(m.group(1)))
    raise CalibrationError(f"cannot fit {name!r}; choose from {', '.join(PARAMETERS)}, "
                           "q1, q2, ...")


def build_sensor(nominal: Sensor, values: dict[str, float], *, n_modes: int) -> Sensor:
    """``nominal`` with each parameter of ``values`` (name -> theta) applied,
    in registry order, as one validated Sensor."""
    order = list(PARAMETERS)
    changes: Changes = {}
    for name in sorted(values, key=lambda n: order.index(n) if n in order else len(order)):
        calibration_parameter(name).apply(changes, nominal, values[name], n_modes)
    qs = changes.pop("quality_factor", None)
    out = dataclasses.replace(nominal, **{
        record: dataclasses.replace(getattr(nominal, record), **fields)
        for record, fields in changes.items()})
    return out if qs is None else dataclasses.replace(out, damping=Damping(tuple(qs)))
