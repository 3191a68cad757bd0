"""Reading and writing sensor descriptions as TOML.

Values are SI numbers or strings with units (``"400 um"``, ``"169 GPa"``),
read by the project's bounded quantity parser (:mod:`piezocantilever.units`)
and checked for their dimension. Unknown tables or keys are an error, so a
typo never silently falls back to a default. Presets are the TOML files in
``config/presets/``, found there by name.
"""

from __future__ import annotations

import dataclasses
import os
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any, Mapping

from ..errors import ConfigError, ParameterError, UnitError
from ..limits import MAX_MODES
from ..beam.fluid import FLUIDS, named_fluid
from ..parameters import Bridge, Cantilever, Damping, Fluid, Material, Piezoresistor, Sensor
from ..readout.noise import (Amplifier, NoiseModel, NoiseReadout, ResistorGeometry,
                             with_resistor_geometry)
from ..units import parse_quantity
from ..validation import fmt, integer

try:  # Python >= 3.11
    import tomllib
except ModuleNotFoundError:  # pragma: no cover
    import tomli as tomllib

__all__ = ["ConfigError", "load_config", "load_config_text", "load_preset",
           "sensor_from_dict", "sensor_to_dict", "write_config", "parse_value",
           "load_noise_table", "load_noise_model", "load_readout", "noise_readout",
           "NOISE_KEYS", "NOISE_DEFAULTS", "NOISE_RANGES", "noise_range", "PRESETS",
           "fluid_from_table"]



def _discover_presets() -> tuple[str, ...]:
    """Names of the TOML files in ``config/presets/`` (a new file there is a new preset)."""
    folder = resources.files(__package__).joinpath("presets")
    return tuple(sorted(f.name[:-5] for f in folder.iterdir() if f.name.endswith(".toml")))


PRESETS = _discover_presets()
_MAX_CONFIG_BYTES = 1 << 20


# (table, key) -> (SI unit, or a kind: "number", "string", "bool", "int",
# "number-or-list"; optional)
_SCHEMA: dict[str, dict[str, tuple[str, bool]]] = {
    "cantilever": {
        "length": ("m", False),
        "width": ("m", False),
        "thickness": ("m", False),
        "tip_mass": ("kg", False),
    },
    "material": {
        "youngs_modulus": ("Pa", False),
        "density": ("kg/m^3", False),
        "poisson_ratio": ("number", False),
        "thermal_conductivity": ("W/(m K)", True),  # theory 16.6
    },
    "piezoresistor": {
        "start": ("m", False),
        "end": ("m", False),
        "offset": ("m", True),
        "pi_longitudinal": ("1/Pa", False),
        "pi_transverse": ("1/Pa", False),
        "stress_state": ("string", True),
        "geometric_term": ("bool", True),
        "resistance": ("ohm", True),
        "tcr": ("1/K", True),  # theory 16.6
    },
    "bridge": {
        "bias": ("V", False),
        "active_arms": ("int", False),
        "gain": ("number", False),
    },
    "damping": {
        "quality_factor": ("number-or-list", False),
    },
    # the medium (theory 16): a named fluid, its values overridden key by key
    "fluid": {
        "name": ("string", True),
        "density": ("kg/m^3", True),
        "viscosity": ("Pa s", True),
        "heat_transfer_coefficient": ("W/(m^2 K)", True),
    },
}

# the optional [noise] table: readout noise the Sensor does not hold, as
# key -> SI unit ("" dimensionless, "int" a whole number >= 1); read by
# load_noise_model
NOISE_KEYS = {
    "temperature": "K",
    "hooge_alpha": "",
    "carrier_count": "",
    "sheet_resistance": "ohm",
    "resistivity": "ohm m",
    "resistor_width": "m",
    "junction_depth": "m",
    "legs": "int",
    "doping": "1/m^3",
    "amplifier_voltage_noise": "V/Hz^0.5",
    "amplifier_current_noise": "A/Hz^0.5",
    "amplifier_voltage_corner": "Hz",
    "amplifier_current_corner": "Hz",
    "completion_resistance": "ohm",
    "base_acceleration_noise": "m/s^2/Hz^0.5",
    "base_displacement_noise": "m/Hz^0.5",
    "modes": "int",
}

#: ``[noise]`` key -> (lowest, highest) value a table or a flag may give, in the
#: key's SI unit: far beyond any real readout, and near enough that every noise
#: formula stays finite (an amplifier of 1e300 V/sqrt(Hz), or a strip 1e-300 m
#: wide, overflows them). The lowest value is allowed, except a zero temperature
#: or completion resistance (:func:`noise_range`).
NOISE_RANGES: dict[str, tuple[float, float]] = {
    "temperature": (0.0, 1e4),
    "hooge_alpha": (0.0, 1.0),
    "carrier_count": (1.0, 1e30),
    "sheet_resistance": (1e-6, 1e9),
    "resistivity": (1e-12, 1e6),
    "resistor_width": (1e-9, 1.0),
    "junction_depth": (1e-10, 1.0),
    "legs": (1, 1000),
    "doping": (1e6, 1e30),
    "amplifier_voltage_noise": (0.0, 1.0),
    "amplifier_current_noise": (0.0, 1.0),
    "amplifier_voltage_corner": (0.0, 1e9),
    "amplifier_current_corner": (0.0, 1e9),
    "completion_resistance": (0.0, 1e12),
    "base_acceleration_noise": (0.0, 1e6),
    "base_displacement_noise": (0.0, 1.0),
    "modes": (1, MAX_MODES),
}
_ABOVE_LOWEST = frozenset({"temperature", "completion_resistance"})


def noise_range(key: str) -> tuple[float, float, bool]:
    """(lowest, highest, whether the lowest itself is allowed) of a ``[noise]`` key."""
    lo, hi = NOISE_RANGES[key]
    return lo, hi, key not in _ABOVE_LOWEST


def _in_noise_range(key: str, value, where: str):
    """``value`` of the ``[noise]`` key, refused (ConfigError naming ``where``)
    outside :data:`NOISE_RANGES`."""
    lo, hi, inclusive = noise_range(key)
    unit = "" if NOISE_KEYS[key] == "int" else NOISE_KEYS[key]
    if value < lo or (value == lo and not inclusive):
        raise ConfigError(f"{where} = {fmt(value, unit)} must be {'>=' if inclusive else '>'} "
                          f"{fmt(lo, unit)}")
    if value > hi:
        raise ConfigError(f"{where} = {fmt(value, unit)} is above {fmt(hi, unit)}, beyond what "
                          "the model holds")
    return value


def parse_value(value: Any, unit: str, *, where: str) -> float:
    """A config value (SI number, or string with units) in the SI ``unit``."""
    return parse_quantity(value, "" if unit == "number" else unit, where=where)


def _parse_value(table: str, key: str, value: Any) -> Any:
    kind, _ = _SCHEMA[table][key]
    where = f"{table}.{key}"
    if kind == "string":
        if not isinstance(value, str):
            raise ConfigError(f"{where} = {fmt(value)} must be a string")
        return value
    if kind == "bool":
        if not isinstance(value, bool):
            raise ConfigError(f"{where} = {fmt(value)} must be true or false")
        return value
    if kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where} = {fmt(value)} must be an integer")
        return value
    if kind == "number-or-list":
        if isinstance(value, list):
            if len(value) > 10_000:
                raise ConfigError(f"{where} has {len(value)} entries; at most 10000")
            return tuple(parse_value(v, "number", where=f"{where}[{i}]")
                         for i, v in enumerate(value))
        return parse_value(value, "number", where=where)
    return parse_value(value, kind, where=where)


def sensor_from_dict(data: Mapping[str, Any], *, source: str = "config") -> Sensor:
    """Build a :class:`Sensor` from a parsed TOML mapping (see module docs)."""
    data = dict(data)
    noise = _check_noise_table(data.pop("noise", {}), source=source)
    base: dict[str, dict[str, Any]] = {t: {} for t in _SCHEMA}
    preset = data.pop("preset", None)
    if preset is not None:
        if preset not in PRESETS:
            raise ConfigError(f"{source}: preset = {preset!r} is unknown; "
                              f"known presets: {', '.join(PRESETS)}")
        base.update({t: dict(v) for t, v in _preset_values(preset).items()})
    for table, entries in data.items():
        if table not in _SCHEMA:
            raise ConfigError(f"{source}: unknown table or key {table!r}; expected "
                              f"'preset' or one of [{', '.join(_SCHEMA)}, noise]")
        if not isinstance(entries, Mapping):
            raise ConfigError(f"{source}: {table!r} must be a table")
        for key, value in entries.items():
            if key not in _SCHEMA[table]:
                raise ConfigError(f"{source}: unknown key {table}.{key}; expected one of "
                                  f"[{', '.join(_SCHEMA[table])}]")
            try:
                base[table][key] = _parse_value(table, key, value)
            except UnitError as exc:
                raise ConfigError(f"{source}: {exc}") from None
    for table, keys in _SCHEMA.items():
        for key, (_, optional) in keys.items():
            if not optional and key not in base[table]:
                raise ConfigError(f"{source}: missing key {table}.{key} "
                                  "(give it, or set preset = \"prc400\" to inherit it)")
    try:
        return Sensor(
            cantilever=Cantilever(**base["cantilever"]),
            material=Material(**base["material"]),
            piezoresistor=Piezoresistor(**base["piezoresistor"]),
            bridge=Bridge(**base["bridge"]),
            damping=Damping(base["damping"]["quality_factor"]),
            fluid=fluid_from_table(base["fluid"], temperature=_table_temperature(noise)),
        )
    except ParameterError as exc:
        raise ConfigError(f"{source}: {exc}") from None


def _table_temperature(noise: Mapping[str, Any]) -> float:
    """The [noise] temperature [K] (the named fluids' too), 300 K when not given."""
    if "temperature" not in noise:
        return NOISE_DEFAULTS["temperature"]
    return parse_value(noise["temperature"], "K", where="noise.temperature")


def fluid_from_table(table: Mapping[str, Any], *, temperature: float = 300.0) -> Fluid:
    """The medium of a ``[fluid]`` table (SI values): the named fluid at
    ``temperature`` [K], with each value the table gives in its place.

    A name that is not one of :data:`piezocantilever.beam.fluid.FLUIDS`
    needs its density and viscosity; no name and no values is vacuum.
    """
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


def _check_noise_table(table: Any, *, source: str) -> dict[str, Any]:
    """The [noise] table checked key by key (values keep their text; see NOISE_KEYS)."""
    if not isinstance(table, Mapping):
        raise ConfigError(f"{source}: 'noise' must be a table")
    for key, value in table.items():
        if key not in NOISE_KEYS:
            raise ConfigError(f"{source}: unknown key noise.{key}; expected one of "
                              f"[{', '.join(NOISE_KEYS)}]")
        unit, where = NOISE_KEYS[key], f"noise.{key}"
        try:
            if unit == "int":
                if isinstance(value, bool) or not isinstance(value, int):
                    raise ConfigError(f"{where} = {fmt(value)} must be a whole number")
                _in_noise_range(key, value, where)
            else:
                _in_noise_range(key, parse_value(value, unit or "number", where=where), where)
        except (UnitError, ConfigError) as exc:
            raise ConfigError(f"{source}: {exc}") from None
    return dict(table)


def load_noise_table(path: str | os.PathLike | None) -> dict[str, Any]:
    """The ``[noise]`` table of a config file ({} if absent or ``path`` is None).

    Keys are those of :data:`NOISE_KEYS`; values are returned as written
    (numbers in SI units or strings with units), checked.
    """
    if path is None:
        return {}
    data = _read_toml(path)
    return _check_noise_table(data.get("noise", {}), source=str(path))


# defaults of the [noise] keys that have one (the others are absent unless given)
NOISE_DEFAULTS = {"temperature": 300.0, "hooge_alpha": 0.0, "legs": 2, "modes": 6}


def noise_readout(sensor: Sensor, table: Mapping[str, Any] | None = None, *,
                  overrides: Mapping[str, Any] | None = None,
                  labels: Mapping[str, str] | None = None,
                  source: str = "config") -> NoiseReadout:
    """The readout that a ``[noise]`` table describes (keys of :data:`NOISE_KEYS`).

    Parameters
    ----------
    sensor : Sensor
        The sensor read out (a resistor geometry sets its resistance, and its
        resistor length sets the carrier count from a doping).
    table : mapping, optional
        The ``[noise]`` table as written: SI numbers, or strings with units.
    overrides : mapping, optional
        Values that win over the table (e.g. command-line flags); ``None``
        values are ignored, and a string holding only a number is taken in
        the key's SI unit.
    labels : mapping, optional
        Key -> name of an overridden value in messages (e.g.
        ``{"resistor_width": "--resistor-width"}``); a value from the table
        is named ``noise.<key>``.
    source : str
        Where the table came from, for messages.

    Returns
    -------
    NoiseReadout
        Missing keys take :data:`NOISE_DEFAULTS` (300 K, no Hooge noise, a
        two-leg resistor, 6 modes), a noiseless amplifier and base sensor.

    Raises
    ------
    ConfigError
        On one line, naming the flag or the key: a value of the wrong
        dimension, outside :data:`NOISE_RANGES`, or a resistor geometry that
        is incomplete or over-determined.
    """
    given = dict(_check_noise_table(table if table is not None else {}, source=source))
    over = {k: v for k, v in (overrides or {}).items() if v is not None}
    unknown = [k for k in over if k not in NOISE_KEYS]
    if unknown:
        raise ConfigError(f"{source}: unknown noise key {unknown[0]!r}; expected one of "
                          f"[{', '.join(NOISE_KEYS)}]")
    labels = dict(labels or {})

    def name(k: str) -> str:
        """How a message names key ``k``: its flag when the flag gave it, else its key
        (and, for a key not given at all, both ways of giving it)."""
        if k in over:
            return labels.get(k, f"noise.{k}")
        if k in given or k not in labels:
            return f"noise.{k}"
        return f"{labels[k]} or noise.{k}"

    def value(k: str, default=None):
        if k in over:
            raw, bare = over[k], "si"
        elif k in given:
            raw, bare = given[k], "refuse"
        elif k in NOISE_DEFAULTS:
            return NOISE_DEFAULTS[k]
        else:
            return default
        where, unit = name(k), NOISE_KEYS[k]
        try:
            if unit == "int":
                v = integer(raw if not isinstance(raw, str) else _int_text(raw, where),
                            where=where, error=ConfigError)
            else:
                v = parse_quantity(raw, unit, where=where, bare=bare)
            return _in_noise_range(k, v, where)
        except (UnitError, ConfigError) as exc:
            raise ConfigError(f"{source}: {exc}") from None

    try:
        amp = Amplifier(voltage_density=value("amplifier_voltage_noise", 0.0),
                        current_density=value("amplifier_current_noise", 0.0),
                        voltage_corner=value("amplifier_voltage_corner", 0.0),
                        current_corner=value("amplifier_current_corner", 0.0))
        fields = dict(temperature=value("temperature"), hooge_alpha=value("hooge_alpha"),
                      amplifier=amp, completion_resistance=value("completion_resistance"),
                      base_acceleration_density=value("base_acceleration_noise", 0.0),
                      base_displacement_density=value("base_displacement_noise", 0.0),
                      n_modes=value("modes"))
        carriers = value("carrier_count")
        if carriers is not None:
            fields["carrier_count"] = carriers
        geo = {k: value(k) for k in ("sheet_resistance", "resistivity", "resistor_width",
                                     "junction_depth", "doping")}
        if carriers is not None and geo["doping"] is not None:
            raise ConfigError(f"{source}: give {name('carrier_count')} or {name('doping')}, "
                              "not both")
        if fields["hooge_alpha"] > 0 and carriers is None and geo["doping"] is None:
            raise ConfigError(f"{source}: {name('hooge_alpha')} = {fields['hooge_alpha']:g} "
                              f"needs a carrier count: give {name('carrier_count')}, or "
                              f"{name('doping')} with a resistor geometry")
        if all(v is None for v in geo.values()):
            return NoiseReadout(noise=NoiseModel(**fields), sensor=sensor)
        sheet = [k for k in ("sheet_resistance", "resistivity") if geo[k] is not None]
        needed = [k for k in ("resistor_width", "junction_depth") if geo[k] is None]
        if needed or not sheet:
            missing = [name(k) for k in needed] + (
                [] if sheet else [f"{name('sheet_resistance')}, or {name('resistivity')}"])
            have = ", ".join(name(k) for k, v in geo.items() if v is not None)
            raise ConfigError(f"{source}: a resistor geometry (given: {have}) also needs "
                              + "; and ".join(missing))
        if len(sheet) == 2:
            raise ConfigError(f"{source}: give {name('sheet_resistance')} or "
                              f"{name('resistivity')}, not both")
        geometry = ResistorGeometry(
            width=geo["resistor_width"], junction_depth=geo["junction_depth"],
            legs=value("legs"), sheet_resistance=geo["sheet_resistance"],
            resistivity=geo["resistivity"], carrier_concentration=geo["doping"])
        return NoiseReadout(noise=NoiseModel.from_geometry(sensor, geometry, **fields),
                            sensor=with_resistor_geometry(sensor, geometry), geometry=geometry)
    except ConfigError:
        raise
    except ParameterError as exc:
        raise ConfigError(f"{source}: {exc}") from None


def _int_text(text: str, where: str) -> int:
    t = text.strip()
    if not (t.isascii() and t.isdigit() and len(t) <= 7):
        raise ConfigError(f"{where} = {text!r} must be a whole number from 1 to 1000000")
    return int(t)


def load_readout(path: str | os.PathLike, *, sensor: Sensor | None = None,
                 overrides: Mapping[str, Any] | None = None,
                 labels: Mapping[str, str] | None = None) -> NoiseReadout:
    """The :class:`~piezocantilever.readout.noise.NoiseReadout` of a config file:
    its ``[noise]`` table (absent: the defaults) applied to ``sensor``, or to the
    file's own sensor when ``sensor`` is None; see :func:`noise_readout`."""
    data = _read_toml(path)
    if sensor is None:
        sensor = sensor_from_dict(data, source=str(path))
    return noise_readout(sensor, data.get("noise", {}), overrides=overrides, labels=labels,
                         source=str(path))


def load_noise_model(path: str | os.PathLike, *, sensor: Sensor | None = None,
                     overrides: Mapping[str, Any] | None = None,
                     labels: Mapping[str, str] | None = None) -> NoiseModel:
    """The :class:`~piezocantilever.readout.noise.NoiseModel` of a config file's
    ``[noise]`` table (:func:`load_readout`, without the sensor).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "s.toml"
    >>> _ = p.write_text('preset = "prc400"\\n[noise]\\ntemperature = "310 K"\\n')
    >>> load_noise_model(p).temperature
    310.0
    """
    return load_readout(path, sensor=sensor, overrides=overrides, labels=labels).noise


def _read_toml(path) -> dict:
    """A TOML file as a mapping; every way it can fail is a one-line ConfigError."""
    p = Path(path)
    try:
        if p.is_dir():
            raise ConfigError(f"config file {str(p)!r} is a folder")
        if not p.exists():
            raise ConfigError(f"config file {str(p)!r} does not exist")
        if not p.is_file():
            raise ConfigError(f"config file {str(p)!r} is not a regular file")
        if p.stat().st_size > _MAX_CONFIG_BYTES:
            raise ConfigError(f"config file {str(p)!r} is larger than 1 MiB; a sensor "
                              "description is a few lines")
        raw = p.read_bytes()
    except OSError as exc:
        raise ConfigError(f"config file {str(p)!r} cannot be read ({exc.strerror})") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise ConfigError(f"config file {str(p)!r} is not UTF-8 text") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{p}: not valid TOML ({exc})") from None
    except (RecursionError, ValueError) as exc:
        raise ConfigError(f"{p}: not valid TOML ({type(exc).__name__})") from None


@lru_cache(maxsize=8)
def _preset_text(name: str) -> str:
    return resources.files(__package__).joinpath("presets", f"{name}.toml").read_text()


def _preset_values(name: str) -> dict[str, dict[str, Any]]:
    raw = tomllib.loads(_preset_text(name))
    return {t: {k: _parse_value(t, k, v) for k, v in raw[t].items()} for t in raw}


def load_preset(name: str) -> Sensor:
    """The built-in preset ``name`` (``"prc400"``) as a Sensor."""
    if name not in PRESETS:
        raise ConfigError(f"preset {name!r} is unknown; known presets: {', '.join(PRESETS)}")
    return sensor_from_dict({"preset": name}, source=f"preset {name}")


def load_config_text(text: str, *, source: str = "config") -> Sensor:
    """Parse TOML text into a Sensor."""
    try:
        data = tomllib.loads(text.lstrip("\ufeff"))
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{source}: not valid TOML ({exc})") from None
    return sensor_from_dict(data, source=source)


def load_config(path: str | os.PathLike) -> Sensor:
    """Read a TOML sensor description from ``path``."""
    return sensor_from_dict(_read_toml(path), source=str(path))


def sensor_to_dict(sensor: Sensor) -> dict[str, dict[str, Any]]:
    """A TOML-ready mapping (SI numbers) that :func:`sensor_from_dict` reads back.

    Each value is the field itself, never recomputed, so it is written as the
    shortest text that reads back to the same float (``0.0004``). An offset
    left to its default (h / 2) is left out, so that it still follows the
    thickness when the file is read and changed.
    """
    c, mat, pr, br = sensor.cantilever, sensor.material, sensor.piezoresistor, sensor.bridge
    q = sensor.damping.quality_factor
    fl = sensor.fluid
    return {
        "cantilever": {"length": c.length, "width": c.width, "thickness": c.thickness,
                       "tip_mass": c.tip_mass},
        "material": {"youngs_modulus": mat.youngs_modulus, "density": mat.density,
                     "poisson_ratio": mat.poisson_ratio,
                     "thermal_conductivity": mat.thermal_conductivity},
        "piezoresistor": {"start": pr.start, "end": pr.end,
                          **({} if pr.offset is None else {"offset": pr.offset}),
                          "pi_longitudinal": pr.pi_longitudinal,
                          "pi_transverse": pr.pi_transverse,
                          "stress_state": pr.stress_state,
                          "geometric_term": pr.geometric_term,
                          "resistance": pr.resistance, "tcr": pr.tcr},
        "bridge": {"bias": br.bias, "active_arms": br.active_arms, "gain": br.gain},
        "damping": {"quality_factor": list(q) if isinstance(q, tuple) else q},
        "fluid": {"name": fl.name, "density": fl.density, "viscosity": fl.viscosity,
                  "heat_transfer_coefficient": fl.heat_transfer_coefficient},
    }


def write_config(sensor: Sensor, path: str | os.PathLike, *, header: str = "",
                 noise: Mapping[str, Any] | None = None) -> Path:
    """Write ``sensor`` as a TOML file (SI units), atomically.

    Parameters
    ----------
    sensor : Sensor
    path : path-like
    header : str
        Comment lines written first.
    noise : mapping, optional
        A ``[noise]`` table to carry through (keys of :data:`NOISE_KEYS`,
        values as in a config file, e.g. :func:`load_noise_table` of the
        input), so that a fitted or optimised config keeps its readout noise.
    """
    import tomli_w

    from ..io import atomic_write_text
    data: dict[str, Any] = sensor_to_dict(sensor)
    if noise:
        data["noise"] = dict(_check_noise_table(noise, source="noise table to write"))
    text = "".join(f"# {line}\n" for line in header.splitlines())
    text += "# SI units throughout\n" + tomli_w.dumps(data)
    return atomic_write_text(path, text)
