"""Reading and writing sensor descriptions as TOML.

Values are SI numbers or strings with units (``"400 um"``), checked for their
dimension (:mod:`piezocantilever.units`); an unknown table or key is an error.
Every key is declared once in :mod:`piezocantilever.config.schema`; a config
is resolved into one sensor once, by :mod:`piezocantilever.config.describe`,
which every loader here goes through (docs/theory.md section 20). Presets are
the TOML files in ``config/presets/``.
"""

from __future__ import annotations

import os
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any, Mapping

from ..errors import ConfigError
from ..parameters import Sensor
from ..readout.noise import NoiseModel, NoiseReadout
from .describe import SensorDescription, check_table, describe, fluid_from_table
from .schema import SCHEMA, TABLES, Key, schema_key

try:  # Python >= 3.11
    import tomllib
except ModuleNotFoundError:  # pragma: no cover
    import tomli as tomllib

__all__ = ["ConfigError", "load_config", "load_config_text", "load_preset", "load_description",
           "SensorDescription", "SCHEMA", "TABLES", "Key", "sensor_from_dict", "sensor_to_dict",
           "write_config", "load_noise_table", "load_noise_model", "load_readout",
           "noise_readout", "NOISE_KEYS", "NOISE_RANGES", "noise_range", "PRESETS",
           "fluid_from_table"]

#: names of the TOML files in ``config/presets/`` (a new file there is a new preset)
PRESETS = tuple(sorted(f.name[:-5] for f in resources.files(__package__).joinpath(
    "presets").iterdir() if f.name.endswith(".toml")))
_MAX_CONFIG_BYTES = 1 << 20


#: ``[noise]`` key -> its SI unit ("" dimensionless, "int" a whole number >= 1)
NOISE_KEYS: dict[str, str] = {
    k.name: ("" if k.unit == "number" else k.unit) for k in TABLES["noise"]}

#: ``[noise]`` key -> (lowest, highest) value a table or a flag may give (SI): far
#: beyond any real readout, near enough that every noise formula stays finite
NOISE_RANGES: dict[str, tuple[float, float]] = {k.name: k.bounds for k in TABLES["noise"]}


def noise_range(key: str) -> tuple[float, float, bool]:
    """(lowest, highest, whether the lowest itself is allowed) of a ``[noise]`` key."""
    k = schema_key("noise", key)
    return k.bounds[0], k.bounds[1], not k.above_lowest


def _describe(data: Mapping[str, Any], *, source: str, overrides=None,
              labels=None) -> SensorDescription:
    """The :class:`SensorDescription` of a parsed TOML mapping, over its preset's tables."""
    data = dict(data)
    preset = data.pop("preset", None)
    if preset is not None and (not isinstance(preset, str) or preset not in PRESETS):
        raise ConfigError(f"{source}: preset = {preset!r} is unknown; "
                          f"known presets: {', '.join(PRESETS)}")
    return describe(data, preset_values=None if preset is None else tomllib.loads(
        _preset_text(preset)), source=source, overrides=overrides, labels=labels)


def load_description(path: str | os.PathLike | None = None, *, preset: str | None = None,
                     overrides: Mapping[str, Any] | None = None,
                     labels: Mapping[str, str] | None = None) -> SensorDescription:
    """The one resolution of a config file (or a preset) into a sensor: its
    geometry, resistance, noise and medium, as every command reads it.

    Examples
    --------
    >>> d = load_description(preset="prc400")
    >>> d.sensor.piezoresistor.resistance, d.medium["name"]
    (800.0, 'vacuum')
    """
    if (path is None) == (preset is None):
        raise ConfigError("give exactly one of a config file or a preset name")
    if preset is not None and preset not in PRESETS:
        raise ConfigError(f"preset {preset!r} is unknown; known presets: {', '.join(PRESETS)}")
    return _describe({"preset": preset} if path is None else _read_toml(path),
                     source=f"preset {preset}" if path is None else str(path),
                     overrides=overrides, labels=labels)


def sensor_from_dict(data: Mapping[str, Any], *, source: str = "config") -> Sensor:
    """The :class:`Sensor` of a parsed TOML mapping (its resistance from a
    ``[noise]`` resistor geometry when one is given)."""
    return _describe(data, source=source).sensor


def load_noise_table(path: str | os.PathLike | None) -> dict[str, Any]:
    """The ``[noise]`` table of a config file ({} if absent or ``path`` is None),
    values as written (numbers in SI units or strings with units), checked."""
    return {} if path is None else check_table("noise", _read_toml(path).get("noise", {}),
                                               source=str(path))


def noise_readout(sensor: Sensor, table: Mapping[str, Any] | None = None, *,
                  overrides: Mapping[str, Any] | None = None,
                  labels: Mapping[str, str] | None = None,
                  source: str = "config") -> NoiseReadout:
    """The readout of ``sensor`` that a ``[noise]`` table describes, resolved as
    a config file is (the sensor's values stand for the other tables; a
    resistor geometry in ``table`` sets its resistance); ``overrides`` (flags,
    named by ``labels``) win over the table. A ConfigError names the key or flag."""
    noise = {} if table is None else check_table("noise", table, source=source)
    return describe({"noise": noise}, preset_values=sensor_to_dict(sensor), source=source,
                    overrides=overrides, labels=labels).readout


def load_readout(path: str | os.PathLike, *, sensor: Sensor | None = None,
                 overrides: Mapping[str, Any] | None = None,
                 labels: Mapping[str, str] | None = None) -> NoiseReadout:
    """The :class:`~piezocantilever.readout.noise.NoiseReadout` of a config file:
    its own sensor (:func:`load_description`), or ``sensor`` read out as the
    file's ``[noise]`` table describes (:func:`noise_readout`)."""
    if sensor is None:
        return load_description(path, overrides=overrides, labels=labels).readout
    return noise_readout(sensor, _read_toml(path).get("noise", {}), overrides=overrides,
                         labels=labels, source=str(path))


def load_noise_model(path: str | os.PathLike, *, sensor: Sensor | None = None,
                     overrides: Mapping[str, Any] | None = None,
                     labels: Mapping[str, str] | None = None) -> NoiseModel:
    """The :class:`~piezocantilever.readout.noise.NoiseModel` of a config file
    (:func:`load_readout`, without the sensor).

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
    where = f"config file {str(p)!r}"
    try:
        why = ("is a folder" if p.is_dir() else "does not exist" if not p.exists() else
               "is not a regular file" if not p.is_file() else
               "is larger than 1 MiB; a sensor description is a few lines"
               if p.stat().st_size > _MAX_CONFIG_BYTES else None)
        if why is not None:
            raise ConfigError(f"{where} {why}")
        raw = p.read_bytes()
    except OSError as exc:
        raise ConfigError(f"{where} cannot be read ({exc.strerror})") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise ConfigError(f"{where} is not UTF-8 text") from None
    return _parse_toml(text, source=str(p))


def _parse_toml(text: str, *, source: str) -> dict:
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{source}: not valid TOML ({exc})") from None
    except (RecursionError, ValueError) as exc:
        raise ConfigError(f"{source}: not valid TOML ({type(exc).__name__})") from None


@lru_cache(maxsize=8)
def _preset_text(name: str) -> str:
    return resources.files(__package__).joinpath("presets", f"{name}.toml").read_text()


def load_preset(name: str) -> Sensor:
    """The built-in preset ``name`` (``"prc400"``) as a Sensor."""
    return load_description(preset=name).sensor


def load_config_text(text: str, *, source: str = "config") -> Sensor:
    """Parse TOML text into a Sensor."""
    return sensor_from_dict(_parse_toml(text.lstrip("\ufeff"), source=source), source=source)


def load_config(path: str | os.PathLike) -> Sensor:
    """The Sensor of a TOML file (:func:`load_description`)."""
    return load_description(path).sensor


def sensor_to_dict(sensor: Sensor) -> dict[str, dict[str, Any]]:
    """A TOML-ready mapping (SI numbers) that :func:`sensor_from_dict` reads back:
    each value the field itself, never recomputed (the shortest text that reads
    back to the same float); an offset left to its default (h / 2) left out,
    so that it still follows the thickness."""
    out = {t: {k.name: getattr(getattr(sensor, t), k.name) for k in TABLES[t]}
           for t in ("cantilever", "material", "piezoresistor", "bridge", "damping", "fluid")}
    if out["piezoresistor"]["offset"] is None:
        del out["piezoresistor"]["offset"]
    q = out["damping"]["quality_factor"]
    out["damping"]["quality_factor"] = list(q) if isinstance(q, tuple) else q
    return out


def write_config(sensor: Sensor, path: str | os.PathLike, *, header: str = "",
                 noise: Mapping[str, Any] | None = None) -> Path:
    """Write ``sensor`` as a TOML file (SI units), atomically, after the comment
    lines of ``header``; ``noise`` is a ``[noise]`` table to carry through (as
    :func:`load_noise_table` reads it), so that a fitted or optimised config
    keeps its readout noise."""
    import tomli_w

    from ..io import atomic_write_text
    data: dict[str, Any] = sensor_to_dict(sensor)
    if noise:
        data["noise"] = check_table("noise", noise, source="noise table to write")
        if "sheet_resistance" in noise or "resistivity" in noise:
            # the geometry sets the resistance when the file is read: written once
            del data["piezoresistor"]["resistance"]
    text = "".join(f"# {line}\n" for line in header.splitlines())
    text += "# SI units throughout\n" + tomli_w.dumps(data)
    return atomic_write_text(path, text)
