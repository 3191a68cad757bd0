"""Reading and writing sensor descriptions as TOML.

Values are SI numbers or strings with units (``"400 um"``, ``"169 GPa"``),
parsed with pint and checked for their dimension. Unknown tables or keys are
an error, so a typo never silently falls back to a default.
"""

from __future__ import annotations

import math
import os
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any, Mapping

from ..parameters import (Bridge, Cantilever, Damping, Material, ParameterError,
                          Piezoresistor, Sensor)

try:  # Python >= 3.11
    import tomllib
except ModuleNotFoundError:  # pragma: no cover
    import tomli as tomllib

__all__ = ["ConfigError", "load_config", "load_config_text", "load_preset",
           "sensor_from_dict", "sensor_to_dict", "write_config", "parse_quantity",
           "load_noise_table", "NOISE_KEYS", "PRESETS"]

PRESETS = ("prc400",)


class ConfigError(ParameterError):
    """A configuration file that cannot describe a sensor."""


# (table, key) -> (pint dimensionality or kind, optional)
_SCHEMA: dict[str, dict[str, tuple[str, bool]]] = {
    "cantilever": {
        "length": ("[length]", False),
        "width": ("[length]", False),
        "thickness": ("[length]", False),
        "tip_mass": ("[mass]", False),
    },
    "material": {
        "youngs_modulus": ("[pressure]", False),
        "density": ("[mass] / [length] ** 3", False),
        "poisson_ratio": ("number", False),
    },
    "piezoresistor": {
        "start": ("[length]", False),
        "end": ("[length]", False),
        "offset": ("[length]", True),
        "pi_longitudinal": ("1 / [pressure]", False),
        "pi_transverse": ("1 / [pressure]", False),
        "stress_state": ("string", True),
        "geometric_term": ("bool", True),
        "resistance": ("[electric_potential] / [current]", True),
    },
    "bridge": {
        "bias": ("[electric_potential]", False),
        "active_arms": ("int", False),
        "gain": ("number", False),
    },
    "damping": {
        "quality_factor": ("number-or-list", False),
    },
}

# the optional [noise] table: readout noise the Sensor does not hold. Its values
# keep their text (numbers or strings with units); the noise, design and
# calibrate commands parse them like the flags of the same meaning.
NOISE_KEYS = {
    "temperature": "K",
    "hooge_alpha": "dimensionless",
    "carrier_count": "dimensionless",
    "sheet_resistance": "ohm",
    "resistivity": "ohm*m",
    "resistor_width": "m",
    "junction_depth": "m",
    "legs": "int",
    "doping": "1/m**3",
    "amplifier_voltage_noise": "V/Hz**0.5",
    "amplifier_current_noise": "A/Hz**0.5",
    "amplifier_voltage_corner": "Hz",
    "amplifier_current_corner": "Hz",
    "completion_resistance": "ohm",
    "base_acceleration_noise": "m/s**2/Hz**0.5",
    "base_displacement_noise": "m/Hz**0.5",
    "modes": "int",
}

_SI_UNIT = {
    "[length]": "m", "[mass]": "kg", "[pressure]": "Pa",
    "[mass] / [length] ** 3": "kg/m^3", "1 / [pressure]": "1/Pa",
    "[electric_potential] / [current]": "ohm", "[electric_potential]": "V",
    "[time]": "s", "[frequency]": "Hz", "[length] / [time] ** 2": "m/s^2",
    "[force]": "N", "[force] / [length]": "N/m", "[power]": "W",
    "[mass] / [time]": "kg/s",
}


@lru_cache(maxsize=1)
def _ureg():
    import pint
    return pint.UnitRegistry()


def parse_quantity(value: Any, dimension: str, *, where: str) -> float:
    """An SI float from a number (taken as SI) or a string with units.

    Parameters
    ----------
    value : float or str
        ``400e-6`` or ``"400 um"``.
    dimension : str
        Pint dimensionality the value must have, e.g. ``"[length]"``.
    where : str
        Name of the field, for error messages.
    """
    if isinstance(value, bool):
        raise ConfigError(f"{where} = {value!r} must be a quantity of dimension {dimension}")
    if isinstance(value, (int, float)):
        out = float(value)
    elif isinstance(value, str):
        ureg = _ureg()
        try:
            q = ureg.Quantity(value)
            if not isinstance(q, ureg.Quantity):
                q = ureg.Quantity(float(q))
            if not isinstance(q.magnitude, (int, float)):
                raise TypeError(f"magnitude {q.magnitude!r} is not a real number")
        except Exception as exc:  # pint's expression parser raises many kinds
            exc = str(exc) or type(exc).__name__
            raise ConfigError(f"{where} = {value!r} is not a quantity with units ({exc})") from None
        target = _SI_UNIT.get(dimension)
        if dimension == "number":
            if not q.dimensionless:
                raise ConfigError(f"{where} = {value!r} must be dimensionless")
            out = float(q.to("dimensionless").magnitude)
        else:
            if q.dimensionless:
                raise ConfigError(f"{where} = {value!r} has no unit; expected {dimension} "
                                  f"(write e.g. '{value} {target}')")
            if q.dimensionality != ureg.Quantity(1, target).dimensionality:
                raise ConfigError(
                    f"{where} = {value!r} has dimension {q.dimensionality}, "
                    f"expected {dimension} (e.g. {target})")
            out = float(q.to(target).magnitude)
    else:
        raise ConfigError(f"{where} = {value!r} must be a number or a string with units")
    if not math.isfinite(out):
        raise ConfigError(f"{where} = {value!r} must be finite")
    return out


def _parse_value(table: str, key: str, value: Any) -> Any:
    kind, _ = _SCHEMA[table][key]
    where = f"{table}.{key}"
    if kind == "string":
        if not isinstance(value, str):
            raise ConfigError(f"{where} = {value!r} must be a string")
        return value
    if kind == "bool":
        if not isinstance(value, bool):
            raise ConfigError(f"{where} = {value!r} must be true or false")
        return value
    if kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where} = {value!r} must be an integer")
        return value
    if kind == "number-or-list":
        if isinstance(value, list):
            return tuple(parse_quantity(v, "number", where=f"{where}[{i}]")
                         for i, v in enumerate(value))
        return parse_quantity(value, "number", where=where)
    return parse_quantity(value, kind, where=where)


def sensor_from_dict(data: Mapping[str, Any], *, source: str = "config") -> Sensor:
    """Build a :class:`Sensor` from a parsed TOML mapping (see module docs)."""
    data = dict(data)
    _check_noise_table(data.pop("noise", {}), source=source)
    base: dict[str, dict[str, Any]] = {t: {} for t in _SCHEMA}
    preset = data.pop("preset", None)
    if preset is not None:
        if preset not in PRESETS:
            raise ConfigError(f"{source}: preset = {preset!r} is unknown; "
                              f"known presets: {', '.join(PRESETS)}")
        base = {t: dict(v) for t, v in _preset_values(preset).items()}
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
            base[table][key] = _parse_value(table, key, value)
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
        )
    except ParameterError as exc:
        raise ConfigError(f"{source}: {exc}") from None


def _check_noise_table(table: Any, *, source: str) -> dict[str, Any]:
    if not isinstance(table, Mapping):
        raise ConfigError(f"{source}: 'noise' must be a table")
    for key, value in table.items():
        if key not in NOISE_KEYS:
            raise ConfigError(f"{source}: unknown key noise.{key}; expected one of "
                              f"[{', '.join(NOISE_KEYS)}]")
        kind = NOISE_KEYS[key]
        if kind == "int":
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ConfigError(f"{source}: noise.{key} = {value!r} must be an integer >= 1")
        elif isinstance(value, bool) or not isinstance(value, (int, float, str)):
            raise ConfigError(f"{source}: noise.{key} = {value!r} must be a number or a "
                              "string with units")
    return dict(table)


def load_noise_table(path: str | os.PathLike | None) -> dict[str, Any]:
    """The ``[noise]`` table of a config file ({} if absent or ``path`` is None).

    Keys are those of :data:`NOISE_KEYS`; values are returned as written
    (numbers in SI units or strings with units), for the commands to parse.
    """
    if path is None:
        return {}
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"config file {str(p)!r} does not exist")
    try:
        data = tomllib.loads(p.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{p}: not valid TOML ({exc})") from None
    return _check_noise_table(data.get("noise", {}), source=str(p))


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
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{source}: not valid TOML ({exc})") from None
    return sensor_from_dict(data, source=source)


def load_config(path: str | os.PathLike) -> Sensor:
    """Read a TOML sensor description from ``path``."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"config file {str(p)!r} does not exist")
    return load_config_text(p.read_text(), source=str(p))


def sensor_to_dict(sensor: Sensor) -> dict[str, dict[str, Any]]:
    """A TOML-ready mapping (SI numbers) that :func:`sensor_from_dict` reads back."""
    c, mat, pr, br = sensor.cantilever, sensor.material, sensor.piezoresistor, sensor.bridge
    q = sensor.damping.quality_factor
    return {
        "cantilever": {"length": c.length, "width": c.width, "thickness": c.thickness,
                       "tip_mass": c.tip_mass},
        "material": {"youngs_modulus": mat.youngs_modulus, "density": mat.density,
                     "poisson_ratio": mat.poisson_ratio},
        "piezoresistor": {"start": pr.start, "end": pr.end, "offset": sensor.offset,
                          "pi_longitudinal": pr.pi_longitudinal,
                          "pi_transverse": pr.pi_transverse,
                          "stress_state": pr.stress_state,
                          "geometric_term": pr.geometric_term,
                          "resistance": pr.resistance},
        "bridge": {"bias": br.bias, "active_arms": br.active_arms, "gain": br.gain},
        "damping": {"quality_factor": list(q) if isinstance(q, tuple) else q},
    }


def write_config(sensor: Sensor, path: str | os.PathLike, *, header: str = "") -> Path:
    """Write ``sensor`` as a TOML file (SI units), atomically."""
    import tomli_w

    from ..io import atomic_write_text
    text = "".join(f"# {line}\n" for line in header.splitlines())
    text += "# SI units throughout\n" + tomli_w.dumps(sensor_to_dict(sensor))
    return atomic_write_text(path, text)
