"""Physical description of a piezoresistive cantilever sensor, in SI units
(symbols of docs/theory.md section 1): frozen dataclasses validated at
construction, derived quantities included (a geometry whose numbers overflow
or underflow is refused here), changed by :func:`dataclasses.replace` or the
``with_*`` helpers of :class:`Sensor`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

from .errors import ParameterError
from .validation import choice, fmt, nonnegative, number, positive

__all__ = ["Material", "Cantilever", "Piezoresistor", "Bridge", "Damping", "Fluid",
           "Sensor", "SensorArrays", "SensorQuantities", "MAX_TIP_MASS_RATIO",
           "check_tip_mass_ratio", "SWEEP_FIELDS"]


def _optional_number(value, *, where: str, unit: str = ""):
    """None, or :func:`~piezocantilever.validation.number`."""
    return None if value is None else number(value, where=where, unit=unit)


# The rules of the numeric fields, record -> (field, unit, check[, bound,
# message]), read by each record's __post_init__ and elementwise by
# SensorArrays.invalid: ``check`` (a validation helper) on every field, then
# ``bound(value, record)`` (numpy-elementwise) must hold, else
# ``message(value, record)`` is the error.
_RULES = {
    "material": (
        ("youngs_modulus", "Pa", positive), ("density", "kg/m^3", positive),
        ("thermal_conductivity", "W/(m K)", positive),
        ("poisson_ratio", "", number, lambda v, r: (-1.0 < v) & (v < 0.5),
         lambda v, r: f"material.poisson_ratio = {v!r} lies outside (-1, 0.5), the range of "
                      "a stable isotropic solid")),
    "cantilever": (
        ("length", "m", positive), ("width", "m", positive), ("thickness", "m", positive),
        ("tip_mass", "kg", number, lambda v, r: v >= 0,
         lambda v, r: f"cantilever.tip_mass = {v!r} kg must not be negative")),
    "piezoresistor": (
        ("start", "m", number, lambda v, r: v >= 0,
         lambda v, r: f"piezoresistor start L1 = {fmt(v, 'm')} must not be negative"),
        ("end", "m", number, lambda v, r: r.start < v,
         lambda v, r: f"piezoresistor start L1 = {fmt(r.start, 'm')} must lie before its "
                      f"end L2 = {fmt(v, 'm')}"),
        ("pi_longitudinal", "1/Pa", number), ("pi_transverse", "1/Pa", number),
        ("offset", "m", _optional_number, lambda v, r: v is None or v != 0,
         lambda v, r: "piezoresistor.offset = 0 m puts the resistor on the neutral axis, "
                      "where it senses no bending strain"),
        ("resistance", "ohm", positive), ("tcr", "1/K", number)),
    "bridge": (("bias", "V", positive), ("gain", "", positive)),
    "fluid": (
        ("density", "kg/m^3", nonnegative),
        ("viscosity", "Pa s", nonnegative, lambda v, r: (r.density <= 0) | (v > 0),
         lambda v, r: f"fluid.viscosity = {fmt(v, 'Pa s')} must be positive for a fluid of "
                      f"density {fmt(r.density, 'kg/m^3')} (only vacuum, density 0, has none)"),
        ("heat_transfer_coefficient", "W/(m^2 K)", nonnegative)),
}
# the checks beyond finiteness, elementwise
_HOLDS = {positive: lambda v: v > 0, nonnegative: lambda v: v >= 0}


def _check(record: str, obj) -> None:
    """The :data:`_RULES` of ``record`` on the record ``obj``."""
    rules = _RULES[record]
    for name, unit, check, *_ in rules:
        check(getattr(obj, name), where=f"{record}.{name}", unit=unit)
    for name, _, _, *bound in rules:
        if bound and not bound[0](getattr(obj, name), obj):
            raise ParameterError(bound[1](getattr(obj, name), obj))


@dataclass(frozen=True)
class Material:
    """Isotropic elastic beam material."""

    youngs_modulus: float  # Young's modulus E [Pa]
    density: float  # mass density rho [kg/m^3]
    poisson_ratio: float  # Poisson ratio nu [-], in (-1, 0.5)
    # thermal conductivity k [W/(m K)]; bulk silicon at 300 K (Glassbrenner and
    # Slack, Phys. Rev. 134, A1058, 1964); read by the self-heating fin (theory 16.6)
    thermal_conductivity: float = 148.0

    def __post_init__(self) -> None:
        _check("material", self)


@dataclass(frozen=True)
class Cantilever:
    """Rectangular clamped-free beam with a point tip mass."""

    length: float  # beam length L [m]
    width: float  # beam width b [m]
    thickness: float  # beam thickness h [m]
    tip_mass: float = 0.0  # point mass at x = L, m_t [kg]

    def __post_init__(self) -> None:
        _check("cantilever", self)


@dataclass(frozen=True)
class Piezoresistor:
    """The strain-sensing resistor on the beam surface (docs/theory.md section
    4): ``offset`` is the signed distance z from the neutral axis to its
    mid-plane (section 4.4: positive in tension under a positive tip force,
    negative on the compressed face, flipping V_o), None meaning h/2."""

    start: float  # L1, start of the resistor along the beam [m]
    end: float  # L2, end of the resistor along the beam [m]
    pi_longitudinal: float = 71.8e-11  # pi_l [1/Pa]; p-Si <110>, Smith 1954
    pi_transverse: float = -66.3e-11  # pi_t [1/Pa]; p-Si <110>, Smith 1954
    offset: float | None = None  # z from the neutral axis [m]; None -> h/2
    stress_state: str = "narrow"  # "narrow" (uniaxial) or "plate" (plane strain)
    geometric_term: bool = True  # include the (1 + 2 nu) shape change of dR/R
    resistance: float = 800.0  # nominal resistance R [ohm], for Johnson noise
    # temperature coefficient of resistance TCR [1/K]; p-type Si near 1e19 cm^-3
    # (Doll and Pruitt, Piezoresistor Design and Applications, Springer 2013):
    # turns the self-heating into a bridge offset (theory 16.6)
    tcr: float = 1.372e-3

    def __post_init__(self) -> None:
        _check("piezoresistor", self)
        choice(self.stress_state, ("narrow", "plate"), where="piezoresistor.stress_state")
        if not isinstance(self.geometric_term, bool):
            raise ParameterError(
                f"piezoresistor.geometric_term = {self.geometric_term!r} must be true or false")

    @property
    def length(self) -> float:
        """Resistor length L2 - L1 [m]."""
        return self.end - self.start


@dataclass(frozen=True)
class Bridge:
    """Wheatstone bridge and amplifier (docs/theory.md section 4)."""

    bias: float = 2.0  # bridge bias V_b [V]
    active_arms: int = 1  # number of equal active arms: 1, 2 or 4
    gain: float = 1.0  # amplifier gain G_a [-]

    def __post_init__(self) -> None:
        _check("bridge", self)
        if self.active_arms not in (1, 2, 4) or isinstance(self.active_arms, bool):
            raise ParameterError(
                f"bridge.active_arms = {self.active_arms!r} must be 1, 2 or 4")


@dataclass(frozen=True)
class Damping:
    """Modal damping as quality factors Q_i (zeta_i = 1 / (2 Q_i)): one for
    every mode, or one per mode with the last for the modes beyond."""

    quality_factor: float | tuple[float, ...] = 160.0  # Q [-]

    def __post_init__(self) -> None:
        q = self.quality_factor
        if not isinstance(q, (list, tuple)):
            positive(q, where="damping.quality_factor")
            return
        if len(q) == 0:
            raise ParameterError("damping.quality_factor is an empty list")
        object.__setattr__(self, "quality_factor", tuple(float(v) for v in q))
        for i, v in enumerate(self.quality_factor):
            positive(v, where=f"damping.quality_factor[{i}]")

    def zeta(self, n_modes: int) -> "list[float]":
        """Damping ratios zeta_1..zeta_n [-]."""
        q = self.quality_factor
        qs = q if isinstance(q, tuple) else (q,)
        return [1.0 / (2.0 * qs[min(i, len(qs) - 1)]) for i in range(n_modes)]


@dataclass(frozen=True)
class Fluid:
    """The medium around the beam (docs/theory.md section 16): ``density = 0``
    is vacuum, any other density needs a positive viscosity; the named fluids
    are in :mod:`piezocantilever.beam.fluid`."""

    name: str = "vacuum"  # a label; the values below are what the models use
    density: float = 0.0  # fluid density rho_f [kg/m^3]
    viscosity: float = 0.0  # dynamic viscosity eta [Pa s]
    heat_transfer_coefficient: float = 0.0  # convection h_c [W/(m^2 K)]

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ParameterError(f"fluid.name = {self.name!r} must be a non-empty string")
        _check("fluid", self)

    @property
    def is_vacuum(self) -> bool:
        """True when the medium loads the beam with nothing (density 0)."""
        return self.density == 0.0


# Largest tip-mass ratio mu = m_t / (m L) the numerics support. For mu >> 1
# the first eigenvalue is lambda_1 ~ (3 / mu)^(1/4), and the frequency
# equation and the mode shapes (:mod:`piezocantilever.beam.modes`) obtain it
# from differences of O(1) terms whose result is O(lambda^4) ~ 3 / mu, so
# their round-off grows as eps mu; this bound keeps the DPM-1 sensitivity
# within 1e-6 of its exact mu -> infinity limit C_pz D2 (tested). Beyond it
# the beam is a point mass on a massless spring, which the LPM
# (docs/theory.md section 5) describes exactly.
MAX_TIP_MASS_RATIO = 1e12
_MU_LIMIT = MAX_TIP_MASS_RATIO * (1 + 1e-9)  # a ratio computed from m_t = mu m L may round up


def _mu_ok(mu):
    """Elementwise: is the tip-mass ratio within [0, MAX_TIP_MASS_RATIO]?"""
    return np.isfinite(mu) & (mu >= 0) & (mu <= _MU_LIMIT)


def _mu_message(v: float, where: str = "tip-mass ratio mu") -> str:
    if math.isfinite(v) and v > _MU_LIMIT:
        return (f"{where} = m_t / (m L) = {v:.6g} exceeds {MAX_TIP_MASS_RATIO:.0e}: beyond it "
                "the first eigenvalue comes from cancelling terms and the DPM loses its "
                "accuracy (the beam is then a point mass on a massless spring: use the LPM)")
    return f"{where} = {v!r} must be finite and >= 0"


def check_tip_mass_ratio(mu, *, where: str = "tip-mass ratio mu") -> None:
    """Refuse tip-mass ratios outside [0, :data:`MAX_TIP_MASS_RATIO`]; ``mu``
    may be an array (the first bad value is named)."""
    mu = np.asarray(mu, dtype=float)
    bad = ~_mu_ok(mu)
    if np.any(bad):
        raise ParameterError(_mu_message(float(mu[bad].flat[0]) if mu.ndim else float(mu),
                                         where))


class SensorQuantities:
    """The derived quantities of a sensor (docs/theory.md section 1), written
    once for :class:`Sensor` and :class:`SensorArrays` (elementwise on arrays)."""

    @property
    def mass_per_length(self) -> float:
        """m = rho b h [kg/m]."""
        c = self.cantilever
        return self.material.density * c.width * c.thickness

    @property
    def bending_stiffness(self) -> float:
        """EI = E b h^3 / 12 [N m^2]."""
        c = self.cantilever
        return self.material.youngs_modulus * c.width * c.thickness ** 3 / 12.0

    @property
    def stiffness(self) -> float:
        """Static tip stiffness k = 3 EI / L^3 [N/m] (docs/theory.md section 9)."""
        return 3.0 * self.bending_stiffness / self.cantilever.length ** 3

    @property
    def beam_mass(self) -> float:
        """m L [kg]."""
        return self.mass_per_length * self.cantilever.length

    @property
    def tip_mass_ratio(self) -> float:
        """mu = m_t / (m L) [-]."""
        return self.cantilever.tip_mass / self.beam_mass

    @property
    def frequency_scale(self) -> float:
        """sqrt(EI / (m L^4)) [rad/s]; omega_i = lambda_i^2 times this."""
        return (self.bending_stiffness
                / (self.mass_per_length * self.cantilever.length ** 4)) ** 0.5

    @property
    def offset(self) -> float:
        """Resistor offset z from the neutral axis [m] (h/2 when not given)."""
        z = self.piezoresistor.offset
        return self.cantilever.thickness / 2.0 if z is None else z


@dataclass(frozen=True)
class Sensor(SensorQuantities):
    """A complete piezoresistive cantilever sensor (derived quantities:
    :class:`SensorQuantities`).

    Examples
    --------
    >>> from piezocantilever import presets
    >>> s = presets.prc400()
    >>> round(s.stiffness, 3)
    1.415
    """

    cantilever: Cantilever
    material: Material
    piezoresistor: Piezoresistor
    bridge: Bridge = field(default_factory=Bridge)
    damping: Damping = field(default_factory=Damping)  # intrinsic (vacuum) losses
    fluid: Fluid = field(default_factory=Fluid)  # the medium; vacuum by default

    def __post_init__(self) -> None:
        for holds, message in _SENSOR_RULES:
            if not holds(self):
                raise ParameterError(message(self))

    def _with(record: str):
        def copy(self, **changes) -> "Sensor":
            return dataclasses.replace(
                self, **{record: dataclasses.replace(getattr(self, record), **changes)})
        copy.__doc__ = f"Copy with fields of :class:`{record.title()}` changed."
        return copy

    with_cantilever = _with("cantilever")
    with_material = _with("material")
    with_piezoresistor = _with("piezoresistor")
    with_bridge = _with("bridge")
    del _with

    def with_damping(self, quality_factor) -> "Sensor":
        """Copy with other modal quality factors."""
        return dataclasses.replace(self, damping=Damping(quality_factor))

    def with_fluid(self, fluid: Fluid) -> "Sensor":
        """Copy in another medium (:mod:`piezocantilever.beam.fluid` names them)."""
        if not isinstance(fluid, Fluid):
            raise ParameterError(f"fluid = {fluid!r} must be a Fluid")
        return dataclasses.replace(self, fluid=fluid)


def _derived(s, name: str):
    """The derived quantity ``name`` of ``s``, NaN where it overflows or divides by 0."""
    try:
        return getattr(s, name)
    except (ZeroDivisionError, OverflowError):
        return math.nan


def _derived_rule(what: str, name: str, unit: str):
    return (lambda s: np.isfinite(v := _derived(s, name)) & (v > 0),
            lambda s: f"the derived {what} = {fmt(_derived(s, name), unit)} is not a positive "
                      "finite number: the geometry and material numbers overflow or underflow "
                      "(check their units)")


# The rules across records, (holds(sensor), message(sensor)): read by
# Sensor.__post_init__ and, elementwise, by SensorArrays.invalid.
_SENSOR_RULES = (
    (lambda s: s.piezoresistor.end <= s.cantilever.length * (1 + 1e-12),
     lambda s: f"piezoresistor end L2 = {fmt(s.piezoresistor.end, 'm')} lies beyond the beam "
               f"length L = {fmt(s.cantilever.length, 'm')}"),
    _derived_rule("bending stiffness EI", "bending_stiffness", "N m^2"),
    _derived_rule("mass per length m", "mass_per_length", "kg/m"),
    _derived_rule("frequency scale sqrt(EI / (m L^4))", "frequency_scale", "rad/s"),
    _derived_rule("tip stiffness 3 EI / L^3", "stiffness", "N/m"),
    (lambda s: _mu_ok(s.tip_mass_ratio), lambda s: _mu_message(float(s.tip_mass_ratio))),
    (lambda s: s.piezoresistor.offset is None
     or np.abs(s.piezoresistor.offset) <= s.cantilever.thickness / 2 * (1 + 1e-12),
     lambda s: f"piezoresistor.offset = {fmt(s.piezoresistor.offset, 'm')} lies outside the "
               f"beam, whose half thickness is {fmt(s.cantilever.thickness / 2, 'm')}"))


# the numeric fields a design sweep may vary: name -> (record of the Sensor, SI unit)
SWEEP_FIELDS: dict[str, tuple[str, str]] = {
    **{name: ("cantilever", "m") for name in ("length", "width", "thickness")},
    "tip_mass": ("cantilever", "kg"), "start": ("piezoresistor", "m"),
    "end": ("piezoresistor", "m"), "offset": ("piezoresistor", "m"),
    "youngs_modulus": ("material", "Pa"), "density": ("material", "kg/m^3"),
    "poisson_ratio": ("material", ""), "bias": ("bridge", "V"), "gain": ("bridge", "")}
_SWEPT_RECORDS = ("cantilever", "material", "piezoresistor", "bridge")


@dataclass(frozen=True)
class SensorArrays(SensorQuantities):
    """Many designs at once: the Sensor's records with each numeric field of
    :data:`SWEEP_FIELDS` an array of shape (n_designs,), the others the base
    sensor's. The closed forms that take a Sensor (its derived quantities,
    :mod:`piezocantilever.beam.static`, :mod:`piezocantilever.models.piezoresistor`)
    take it too and return arrays of shape (n_designs,). Not validated:
    :meth:`invalid` tells which designs :class:`Sensor` would refuse, and
    :meth:`sensor` builds one of them.
    """

    base: Sensor
    cantilever: Cantilever
    material: Material
    piezoresistor: Piezoresistor
    bridge: Bridge

    @classmethod
    def around(cls, sensor: Sensor, values: Mapping[str, np.ndarray]) -> "SensorArrays":
        """Designs that take ``values`` (name -> (n,) SI array, names of
        :data:`SWEEP_FIELDS`) and ``sensor``'s other fields; the resistor
        offset keeps z / h (a surface resistor stays on the surface) unless given."""
        n = len(next(iter(values.values())))
        out = {name: dict(vars(getattr(sensor, name))) for name in _SWEPT_RECORDS}
        for name, (record, _) in SWEEP_FIELDS.items():
            if name in values:
                v = np.broadcast_to(np.asarray(values[name], dtype=float), (n,))
            elif name == "offset":
                v = sensor.offset / sensor.cantilever.thickness * out["cantilever"]["thickness"]
            else:  # a read-only view: no copy per design
                v = np.broadcast_to(float(out[record][name]), (n,))
            out[record][name] = v
        return cls(base=sensor, **{k: _unvalidated(type(getattr(sensor, k)), v)
                                   for k, v in out.items()})

    @property
    def n_designs(self) -> int:
        return len(self.cantilever.length)

    def value(self, name: str) -> np.ndarray:
        """The (n_designs,) array of a :data:`SWEEP_FIELDS` field."""
        return getattr(getattr(self, SWEEP_FIELDS[name][0]), name)

    def invalid(self) -> np.ndarray:
        """Boolean (n_designs,): True where :class:`Sensor` would refuse the
        design (its rules elementwise; :meth:`sensor` raises its message)."""
        with np.errstate(all="ignore"):
            ok = np.ones(self.n_designs, dtype=bool)
            for record in _SWEPT_RECORDS:
                r = getattr(self, record)
                for name, _, check, *bound in _RULES[record]:
                    v = getattr(r, name)
                    ok &= np.isfinite(v) & _HOLDS.get(check, np.isfinite)(v) \
                        & (bound[0](v, r) if bound else True)
            for holds, _ in _SENSOR_RULES:
                ok &= holds(self)
        return ~ok

    def sensor(self, d: int) -> Sensor:
        """The validated :class:`Sensor` of design ``d``."""
        changes: dict[str, dict[str, float]] = {}
        for name, (record, _) in SWEEP_FIELDS.items():
            changes.setdefault(record, {})[name] = float(self.value(name)[d])
        return dataclasses.replace(
            self.base, **{record: dataclasses.replace(getattr(self.base, record), **fields)
                          for record, fields in changes.items()})


def _unvalidated(cls, fields: Mapping[str, object]):
    """An instance of the record class ``cls`` holding ``fields`` as given,
    without ``__post_init__`` (arrays: :meth:`SensorArrays.invalid` checks them)."""
    obj = object.__new__(cls)
    for k, v in fields.items():
        object.__setattr__(obj, k, v)
    return obj
