"""One config, one sensor: the resolution of a parsed TOML mapping into the
:class:`SensorDescription` every command and the Python API read
(docs/theory.md section 20).

The resolution is a staged pipeline: gather what the file (and its preset)
gives, parse each value against :data:`~piezocantilever.config.schema.SCHEMA`,
report every missing key at once, fill the defaults (and remember which),
derive the resistance from a resistor geometry, and build the records.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, Mapping

from ..errors import ConfigError, ParameterError, UnitError
from ..beam.fluid import FLUIDS, named_fluid
from ..parameters import Bridge, Cantilever, Damping, Fluid, Material, Piezoresistor, Sensor
from ..readout.noise import Amplifier, NoiseModel, NoiseReadout, ResistorGeometry
from ..units import parse_quantity
from ..validation import fmt, integer
from .schema import SCHEMA, TABLES, UNSET, Key, schema_key

__all__ = ["SensorDescription", "describe", "parse_key", "check_range", "check_table"]

_GEOMETRY = ("sheet_resistance", "resistivity", "resistor_width", "junction_depth")


@dataclass(frozen=True)
class SensorDescription:
    """A sensor as one config describes it: the records built from it, every
    value that produced them, and which of those were defaults."""

    sensor: Sensor  # its resistance from the resistor geometry when one is given
    noise: NoiseModel  # the readout noise
    geometry: ResistorGeometry | None  # the resistor's cross-section, when given
    medium: dict  # the [fluid] table's values (name "vacuum" unless given)
    values: dict  # table -> key -> value of every key of the schema, SI (None: unset)
    defaulted: tuple = ()  # "table.key" of each value the schema's default supplied
    source: str = "config"  # a path, or "preset NAME"
    # the [columns] table, NAME = "HEADER" (docs/data-columns.md), taken by every
    # command that reads a file when --columns is not given
    columns: dict = field(default_factory=dict)

    @property
    def readout(self) -> NoiseReadout:
        """The sensor, its noise model and resistor geometry as one record."""
        return NoiseReadout(noise=self.noise, sensor=self.sensor, geometry=self.geometry)

    def to_dict(self) -> dict:
        """The ``config`` echo of a JSON output: the source, every table's values
        (SI units) and the keys that took their default."""
        out: dict[str, Any] = {"source": self.source, **{
            table: {k: (list(v) if isinstance(v, tuple) else v) for k, v in keys.items()}
            for table, keys in self.values.items()}, "defaulted": list(self.defaulted)}
        if self.columns:
            out["columns"] = dict(self.columns)
        return out

    def defaults_line(self) -> str:
        """One line naming every value the schema defaulted, table by table."""
        if not self.defaulted:
            return "defaulted   nothing: every value was given"
        groups: dict[str, list[str]] = {}
        for w in self.defaulted:
            table, name = w.split(".")
            groups.setdefault(table, []).append(
                f"{name} {_shown(self.values[table][name], w)}")
        return "defaulted   " + "; ".join(f"[{t}] " + ", ".join(v) for t, v in groups.items())


def _shown(v, where: str) -> str:
    if v is None:
        return "unset"
    if isinstance(v, (bool, str, int, tuple)):
        return str(v)
    unit = schema_key(*where.split(".")).unit
    return fmt(v, "" if unit in ("number", "number-or-list") else unit)


def check_range(key: Key, value, where: str):
    """``value`` of ``key``, refused outside its bounds (a ConfigError naming ``where``)."""
    if key.bounds is None:
        return value
    (lo, hi), unit = key.bounds, "" if key.unit in ("int", "number") else key.unit
    if value < lo or (value == lo and key.above_lowest):
        raise ConfigError(f"{where} = {fmt(value, unit)} must be "
                          f"{'>' if key.above_lowest else '>='} {fmt(lo, unit)}")
    if value > hi:
        raise ConfigError(f"{where} = {fmt(value, unit)} is above {fmt(hi, unit)}, beyond what "
                          "the model holds")
    return value


def _int_text(text: str, where: str) -> int:
    t = text.strip()
    if not (t.isascii() and t.isdigit() and len(t) <= 12):
        raise ConfigError(f"{where} = {text!r} must be a whole number")
    return int(t)


def parse_key(key: Key, value: Any, *, where: str | None = None, bare: str = "refuse") -> Any:
    """A config value of ``key`` in its SI unit, checked for its kind and bounds. ``bare`` is
    :func:`~piezocantilever.units.parse_quantity`'s rule for a string holding only a number
    ("si" for command-line flags)."""
    where = where or key.where
    kind = key.unit
    if kind in ("string", "bool"):
        if not isinstance(value, str if kind == "string" else bool):
            raise ConfigError(f"{where} = {fmt(value)} must be "
                              + ("a string" if kind == "string" else "true or false"))
        return value
    if kind == "int":
        if isinstance(value, str) and bare == "si":
            value = _int_text(value, where)
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where} = {fmt(value)} must be a whole number")
        return check_range(key, integer(value, where=where, error=ConfigError), where)
    if kind == "number-or-list":
        if isinstance(value, (list, tuple)):
            if len(value) > 10_000:
                raise ConfigError(f"{where} has {len(value)} entries; at most 10000")
            return tuple(parse_quantity(v, "", where=f"{where}[{i}]")
                         for i, v in enumerate(value))
        return parse_quantity(value, "", where=where)
    unit = "" if kind == "number" else kind
    return check_range(key, parse_quantity(value, unit, where=where, bare=bare), where)


# -- the stages ------------------------------------------------------------------------

def _gather(data: Mapping[str, Any], preset_values: Mapping[str, Mapping[str, Any]] | None, *,
            source: str) -> tuple[dict, dict]:
    """Stage 1: the raw values a parsed TOML mapping gives over its preset's (unknown
    tables and keys refused), and who gave each (``config``, ``preset``)."""
    raw = {(t, k): v for t, entries in (preset_values or {}).items() for k, v in entries.items()}
    origin = dict.fromkeys(raw, "preset")
    for table, entries in data.items():
        if table not in TABLES:
            raise ConfigError(f"{source}: unknown table or key {table!r}; expected "
                              f"'preset' or one of [{', '.join(TABLES)}] (or [columns])")
        if not isinstance(entries, Mapping):
            raise ConfigError(f"{source}: {table!r} must be a table")
        names = [k.name for k in TABLES[table]]
        for k, v in entries.items():
            if k not in names:
                raise ConfigError(f"{source}: unknown key {table}.{k}; expected one of "
                                  f"[{', '.join(names)}]")
            raw[table, k], origin[table, k] = v, "config"
    return raw, origin


def _parse(raw: dict, overrides: Mapping[str, Any], labels: Mapping[str, str], origin: dict, *,
           source: str) -> dict:
    """Stage 2: each given value in SI (a flag, ``overrides`` of ``[noise]`` keys, wins;
    ``origin`` then names the flag)."""
    values: dict[tuple[str, str], Any] = {}
    noise_names = [k.name for k in TABLES["noise"]]
    unknown = [k for k in overrides if k not in noise_names]
    if unknown:
        raise ConfigError(f"{source}: unknown noise key {unknown[0]!r}; expected one of "
                          f"[{', '.join(noise_names)}]")
    for key in SCHEMA:
        at = key.table, key.name
        try:
            if key.table == "noise" and key.name in overrides:
                origin[at] = labels.get(key.name, key.where)
                values[at] = parse_key(key, overrides[key.name], where=origin[at], bare="si")
            elif at in raw:
                values[at] = parse_key(key, raw[at])
        except (UnitError, ConfigError) as exc:
            keep = str(exc).startswith(source) and not isinstance(exc, UnitError)
            raise ConfigError(str(exc) if keep else f"{source}: {exc}") from None
    return values


def check_table(table: str, entries: Any, *, source: str) -> dict:
    """``entries`` of one ``[table]`` as a dict, values as written, an unknown key
    or a bad value refused (stages 1 and 2)."""
    raw, origin = _gather({table: entries}, None, source=source)
    _parse(raw, {}, {}, origin, source=source)
    return dict(entries)


def _fill(values: dict, *, source: str) -> tuple[dict, tuple]:
    """Stages 3 and 4: every missing required key in one message; the defaults filled
    (a resistance a resistor geometry derives is not a default)."""
    missing = [k.where for k in SCHEMA if k.required and (k.table, k.name) not in values]
    if missing:
        raise ConfigError(f"{source}: missing key{'s' if len(missing) > 1 else ''} "
                          f"{', '.join(missing)} (give {'them' if len(missing) > 1 else 'it'}, "
                          "or set preset = \"prc400\" to inherit them)")
    derived = {"piezoresistor.resistance"} if any(("noise", g) in values for g in _GEOMETRY) \
        else set()
    full: dict[str, dict[str, Any]] = {t: {} for t in TABLES}
    defaulted = []
    for k in SCHEMA:
        v = values.get((k.table, k.name), k.value)
        full[k.table][k.name] = None if v is UNSET else v
        if (k.table, k.name) not in values and v is not UNSET and k.where not in derived:
            defaulted.append(k.where)
    return full, tuple(defaulted)


def _namer(origin: Mapping, labels: Mapping[str, str]):
    def name(k: str) -> str:
        """A flag that gave the key, or the key (and the flag that could have)."""
        o = origin.get(("noise", k))
        if o not in (None, "config", "preset"):
            return o
        return f"{labels[k]} or noise.{k}" if o is None and k in labels else f"noise.{k}"
    return name


def _check_carriers(nz: dict, name) -> None:
    """The carrier count given once, and present when Hooge noise needs it."""
    if nz["carrier_count"] is not None and nz["doping"] is not None:
        raise ConfigError(f"give {name('carrier_count')} or {name('doping')}, not both")
    if nz["hooge_alpha"] > 0 and nz["carrier_count"] is None and nz["doping"] is None:
        raise ConfigError(f"{name('hooge_alpha')} = {nz['hooge_alpha']:g} needs a carrier "
                          f"count: give {name('carrier_count')}, or {name('doping')} with a "
                          "resistor geometry")


def _geometry(nz: dict, name) -> ResistorGeometry | None:
    """The resistor geometry of ``[noise]``, checked complete and not over-determined."""
    geo = {k: nz[k] for k in _GEOMETRY + ("doping",)}
    if all(v is None for v in geo.values()):
        return None
    sheet = [k for k in ("sheet_resistance", "resistivity") if geo[k] is not None]
    needed = [k for k in ("resistor_width", "junction_depth") if geo[k] is None]
    if needed or not sheet:
        missing = [name(k) for k in needed] + (
            [] if sheet else [f"{name('sheet_resistance')}, or {name('resistivity')}"])
        have = ", ".join(name(k) for k, v in geo.items() if v is not None)
        raise ConfigError(f"a resistor geometry (given: {have}) also needs "
                          + "; and ".join(missing))
    if len(sheet) == 2:
        raise ConfigError(f"give {name('sheet_resistance')} or {name('resistivity')}, "
                          "not both")
    return ResistorGeometry(width=geo["resistor_width"], junction_depth=geo["junction_depth"],
                            **_fields(nz, "noise", ResistorGeometry))


def _resistor(full: dict, origin: Mapping, labels: Mapping[str, str], sensor_length: float, *,
              source: str) -> ResistorGeometry | None:
    """Stage 5: the resistor geometry of ``[noise]``, which sets the resistance; a
    resistance the file gives too must match it."""
    nz, name = full["noise"], _namer(origin, labels)
    with _sourced(source):
        _check_carriers(nz, name)
        geometry = _geometry(nz, name)
    if geometry is None:
        return None
    r_geo = geometry.resistance(sensor_length)
    r_given = full["piezoresistor"]["resistance"]
    if origin.get(("piezoresistor", "resistance")) == "config" \
            and not math.isclose(r_given, r_geo, rel_tol=1e-9):
        sheet = "sheet_resistance" if nz["sheet_resistance"] is not None else "resistivity"
        parts = ", ".join(name(k) for k in (sheet, "resistor_width", "junction_depth", "legs"))
        raise ConfigError(f"{source}: piezoresistor.resistance = {fmt(r_given, 'ohm')} "
                          f"disagrees with the resistor geometry ({parts}), which gives "
                          f"{fmt(r_geo, 'ohm')}; give one of them")
    return geometry


def fluid_from_table(table: Mapping[str, Any], *, temperature: float = 300.0) -> Fluid:
    """The medium of a ``[fluid]`` table (SI values): the named fluid at ``temperature`` [K],
    with each value the table gives in its place. A name that is not one of
    :data:`piezocantilever.beam.fluid.FLUIDS` needs its density and viscosity; no name and
    no values is vacuum."""
    values = {k: v for k, v in table.items() if k != "name"}
    name = table.get("name", "vacuum" if not values else "custom")
    if name in FLUIDS:
        fluid = named_fluid(name, temperature=temperature)
    else:
        missing = [k for k in ("density", "viscosity") if k not in values]
        if missing:
            raise ConfigError(f"fluid.name = {name!r} is not one of {list(FLUIDS)}, so "
                              f"fluid.{missing[0]} must be given")
        fluid = Fluid(name=name, density=values["density"], viscosity=values["viscosity"])
    return dataclasses.replace(fluid, **values)


def _fields(values: dict, table: str, cls) -> dict:
    """The keyword arguments of ``cls`` among the ``[table]`` keys that fill its fields."""
    return {k.field[1]: values[k.name] for k in TABLES[table] if k.field and k.field[0] is cls}


@contextlib.contextmanager
def _sourced(source: str):
    """A record's refusal as a ConfigError naming the config."""
    try:
        yield
    except ParameterError as exc:
        raise ConfigError(f"{source}: {exc}") from None


def _records(full: dict, fluid_table: Mapping[str, Any]) -> Sensor:
    return Sensor(cantilever=Cantilever(**full["cantilever"]),
                  material=Material(**full["material"]),
                  piezoresistor=Piezoresistor(**full["piezoresistor"]),
                  bridge=Bridge(**full["bridge"]),
                  damping=Damping(full["damping"]["quality_factor"]),
                  fluid=fluid_from_table(fluid_table, temperature=full["noise"]["temperature"]))


def _noise_model(nz: dict, sensor: Sensor, geometry: ResistorGeometry | None) -> NoiseModel:
    carriers = nz["carrier_count"]
    if carriers is None and geometry is not None and geometry.carrier_concentration is not None:
        carriers = geometry.carrier_count(sensor.piezoresistor.length)
    return NoiseModel(**{**_fields(nz, "noise", NoiseModel), "carrier_count": carriers,
                         "amplifier": Amplifier(**_fields(nz, "noise", Amplifier))})


def describe(data: Mapping[str, Any], *, preset_values=None, source: str = "config",
             overrides: Mapping[str, Any] | None = None,
             labels: Mapping[str, str] | None = None) -> SensorDescription:
    """The :class:`SensorDescription` of a parsed config (docs/theory.md section 20):
    ``data`` its TOML tables (``preset`` removed) over ``preset_values``, the
    tables of the preset it names; ``source`` names it in messages.
    ``overrides`` (``[noise]`` key -> value; command-line flags, each named by
    ``labels``) win over the file; None values are ignored, and a string
    holding only a number is taken in the key's SI unit.

    Raises
    ------
    ConfigError
        One line: an unknown table or key, a value of the wrong kind,
        dimension or range, every missing key at once, an incomplete or
        over-determined resistor geometry, or a resistance given both
        directly and by a geometry that disagree.
    """
    over = {k: v for k, v in (overrides or {}).items() if v is not None}
    labels = dict(labels or {})
    columns = _columns(data.get("columns", {}), source=source)
    raw, origin = _gather({t: v for t, v in data.items() if t != "columns"}, preset_values,
                          source=source)
    values = _parse(raw, over, labels, origin, source=source)
    full, defaulted = _fill(values, source=source)
    # the medium from the values the file gives (a named fluid fills the others)
    fluid_table = {k: v for (t, k), v in values.items() if t == "fluid"}
    with _sourced(source):
        sensor = _records(full, fluid_table)
    geometry = _resistor(full, origin, labels, sensor.piezoresistor.length, source=source)
    if geometry is not None:
        r = geometry.resistance(sensor.piezoresistor.length)
        sensor = sensor.with_piezoresistor(resistance=r)
        full["piezoresistor"]["resistance"] = r
    with _sourced(source):
        noise = _noise_model(full["noise"], sensor, geometry)
    full["fluid"] = dataclasses.asdict(sensor.fluid)
    return SensorDescription(sensor=sensor, noise=noise, geometry=geometry,
                             medium=dataclasses.asdict(sensor.fluid), values=full,
                             defaulted=defaulted, source=source, columns=columns)


def _columns(table, *, source: str) -> dict:
    """The ``[columns]`` table, NAME = "HEADER" (checked against a command's
    files when one reads them)."""
    if not isinstance(table, Mapping) or not all(
            isinstance(k, str) and isinstance(v, str) and v.strip() for k, v in table.items()):
        raise ConfigError(f"{source}: [columns] must be a table of NAME = \"HEADER\" "
                          f"entries, e.g. voltage = \"deflection signal [mV]\"")
    return {k.strip(): v.strip() for k, v in table.items()}
