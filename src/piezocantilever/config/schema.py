"""The sensor description's schema: every config key once, with its unit, its
default and where that default comes from (docs/theory.md section 20).

A key is one :class:`Key` record. Its default is the default of the Python
field it fills (``field``), so that the config file, the command line and
the Python API default every value the same way; a key without a default
(the beam's geometry and its material) must be given. A table another part
of the package adds is a run of ``Key(...)`` lines in :data:`SCHEMA`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from ..limits import MAX_MODES
from ..parameters import Bridge, Cantilever, Damping, Material, Piezoresistor
from ..readout.noise import Amplifier, NoiseModel, ResistorGeometry

__all__ = ["Key", "SCHEMA", "TABLES", "REQUIRED", "UNSET", "schema_key", "reference",
           "KINDS"]

#: The kinds of value a key holds besides an SI unit.
KINDS = ("number", "string", "bool", "int", "number-or-list")


class _Unset:
    """The default of an optional key that stays absent unless given (a carrier count)."""

    def __repr__(self) -> str:
        return "unset"


UNSET = _Unset()
#: The default of a key that must be given.
REQUIRED = object()


@dataclass(frozen=True)
class Key:
    """One config key, ``[table] name`` in the TOML file."""

    table: str
    name: str
    unit: str  # its SI unit ("m", "V/Hz^0.5"), or a kind of KINDS
    source: str  # where the default comes from (a reference or the rule), or why none
    # the dataclass field the key fills (type, name), its default the key's: by default
    # the field of the key's name in the record of its table (_RECORDS)
    field: tuple[type, str] | None = None
    default: Any = REQUIRED  # without a field: REQUIRED, UNSET or a value
    bounds: tuple[float, float] | None = None  # lowest and highest value, in the SI unit
    above_lowest: bool = False  # the lowest bound itself is refused (a zero temperature)
    help: str = ""  # what the key is, for the configuration reference and the flags

    def __post_init__(self) -> None:
        if self.field is None and self.table in _RECORDS:  # the field of the same name
            object.__setattr__(self, "field", (_RECORDS[self.table], self.name))

    @property
    def value(self) -> Any:
        """The default (:data:`REQUIRED` for a key that must be given)."""
        if self.field is None:
            return self.default
        f = {f.name: f for f in dataclasses.fields(self.field[0])}[self.field[1]]
        if f.default is dataclasses.MISSING:
            return REQUIRED  # no field of theirs has a default_factory
        return UNSET if f.default is None else f.default

    @property
    def required(self) -> bool:
        return self.value is REQUIRED

    @property
    def where(self) -> str:
        return f"{self.table}.{self.name}"


_RECORDS = {"cantilever": Cantilever, "material": Material, "piezoresistor": Piezoresistor,
            "bridge": Bridge, "damping": Damping}
_GEO, _MAT = "the user's geometry", "the user's material"
_PRC = "PRC-400 class cantilever (config/presets/prc400.toml)"
_SMITH = "p-Si <110>, Smith, Phys. Rev. 94, 42 (1954)"

SCHEMA: tuple[Key, ...] = (
    # -- the beam: geometry and material, always given
    Key("cantilever", "length", "m", _GEO, help="beam length L"),
    Key("cantilever", "width", "m", _GEO, help="beam width b"),
    Key("cantilever", "thickness", "m", _GEO, help="beam thickness h"),
    Key("cantilever", "tip_mass", "kg", "no tip mass", help="point mass m_t at the tip"),
    Key("material", "youngs_modulus", "Pa", _MAT, help="Young's modulus E"),
    Key("material", "density", "kg/m^3", _MAT, help="mass density rho"),
    Key("material", "poisson_ratio", "number", _MAT, help="Poisson ratio nu, in (-1, 0.5)"),
    Key("material", "thermal_conductivity", "W/(m K)", "silicon near room temperature "
        "(docs/theory.md section 16)", help="thermal conductivity of the beam"),
    # -- the piezoresistor
    Key("piezoresistor", "start", "m", _GEO, help="resistor start L1 along the beam"),
    Key("piezoresistor", "end", "m", _GEO, help="resistor end L2 along the beam"),
    Key("piezoresistor", "offset", "m", "h / 2: the resistor on the beam's surface",
        help="distance z of the resistor from the neutral axis"),
    Key("piezoresistor", "pi_longitudinal", "1/Pa", _SMITH,
        help="longitudinal piezoresistive coefficient pi_l"),
    Key("piezoresistor", "pi_transverse", "1/Pa", _SMITH,
        help="transverse piezoresistive coefficient pi_t"),
    Key("piezoresistor", "stress_state", "string", "a resistor narrow against the beam "
        "(uniaxial stress; docs/theory.md section 4)",
        help="'narrow' (uniaxial) or 'plate' (plane strain)"),
    Key("piezoresistor", "geometric_term", "bool", "docs/theory.md section 4",
        help="include the (1 + 2 nu) shape change of dR/R"),
    Key("piezoresistor", "resistance", "ohm", _PRC + "; derived instead from [noise] "
        "sheet_resistance or resistivity, resistor_width, junction_depth and legs when those "
        "are given", help="nominal resistance R of each arm"),
    Key("piezoresistor", "tcr", "1/K", "doped silicon (docs/theory.md section 16)",
        help="temperature coefficient of resistance"),
    # -- the bridge
    Key("bridge", "bias", "V", _PRC, help="bridge bias V_b"),
    Key("bridge", "active_arms", "int", "a quarter bridge, one piezoresistor",
        help="number of equal active arms: 1, 2 or 4"),
    Key("bridge", "gain", "number", "no amplification", help="amplifier gain G_a"),
    # -- damping
    Key("damping", "quality_factor", "number-or-list", _PRC + " in air",
        help="modal quality factor(s) Q_i; a list gives one per mode, the last repeated"),
    # -- the readout noise (docs/theory.md sections 4 and 20)
    Key("noise", "temperature", "K", "room temperature", (NoiseModel, "temperature"),
        bounds=(0.0, 1e4), above_lowest=True, help="temperature of the resistors and the beam"),
    Key("noise", "hooge_alpha", "number", "no 1/f noise unless given", (NoiseModel, "hooge_alpha"),
        bounds=(0.0, 1.0), help="Hooge parameter alpha"),
    Key("noise", "carrier_count", "number", "from doping and the resistor geometry, or none",
        (NoiseModel, "carrier_count"), bounds=(1.0, 1e30),
        help="carrier count N of one active resistor"),
    Key("noise", "sheet_resistance", "ohm", "no geometry: the resistance is "
        "piezoresistor.resistance", (ResistorGeometry, "sheet_resistance"), bounds=(1e-6, 1e9),
        help="sheet resistance R_s [ohm/sq]; with resistor_width and junction_depth it sets R"),
    Key("noise", "resistivity", "ohm m", "no geometry", (ResistorGeometry, "resistivity"),
        bounds=(1e-12, 1e6), help="resistivity rho_e (R_s = rho_e / t_j), e.g. '5e-3 ohm*cm'"),
    Key("noise", "resistor_width", "m", "no geometry", default=UNSET, bounds=(1e-9, 1.0),
        help="resistor strip width w_p"),
    Key("noise", "junction_depth", "m", "no geometry", default=UNSET, bounds=(1e-10, 1.0),
        help="conducting thickness t_j"),
    Key("noise", "legs", "int", "a U-shaped resistor, two strips in series",
        (ResistorGeometry, "legs"), bounds=(1, 1000), help="strips of length L2 - L1 in series"),
    Key("noise", "doping", "1/m^3", "no carrier count", (ResistorGeometry, "carrier_concentration"),
        bounds=(1e6, 1e30), help="carrier concentration, e.g. '1e19 cm^-3' (gives N from the "
        "geometry)"),
    Key("noise", "amplifier_voltage_noise", "V/Hz^0.5", "a noiseless amplifier",
        (Amplifier, "voltage_density"), bounds=(0.0, 1.0), help="amplifier input voltage noise "
        "e_n"),
    Key("noise", "amplifier_current_noise", "A/Hz^0.5", "a noiseless amplifier",
        (Amplifier, "current_density"), bounds=(0.0, 1.0), help="amplifier input current noise "
        "i_n"),
    Key("noise", "amplifier_voltage_corner", "Hz", "no 1/f amplifier noise",
        (Amplifier, "voltage_corner"), bounds=(0.0, 1e9), help="1/f corner of e_n"),
    Key("noise", "amplifier_current_corner", "Hz", "no 1/f amplifier noise",
        (Amplifier, "current_corner"), bounds=(0.0, 1e9), help="1/f corner of i_n"),
    Key("noise", "completion_resistance", "ohm", "the other half-bridge equals R",
        (NoiseModel, "completion_resistance"), bounds=(0.0, 1e12), above_lowest=True,
        help="resistance R_c of the other half-bridge's arms"),
    Key("noise", "base_acceleration_noise", "m/s^2/Hz^0.5", "an ideal base sensor",
        (NoiseModel, "base_acceleration_density"), bounds=(0.0, 1e6), help="base acceleration "
        "sensor noise"),
    Key("noise", "base_displacement_noise", "m/Hz^0.5", "an ideal base sensor",
        (NoiseModel, "base_displacement_density"), bounds=(0.0, 1.0), help="base displacement "
        "sensor noise"),
    Key("noise", "modes", "int", "enough for the first resonances", (NoiseModel, "n_modes"),
        bounds=(1, MAX_MODES), help="modes of the DPM that shapes the noise and G_f"),
    # -- the medium (the fluid model adds its physics; here only the description)
    Key("fluid", "name", "string", "the beam in vacuum", default="vacuum",
        help="the surrounding medium"),
    Key("fluid", "density", "kg/m^3", "none in vacuum", default=UNSET, help="fluid density"),
    Key("fluid", "viscosity", "Pa s", "none in vacuum", default=UNSET, help="dynamic viscosity"),
    Key("fluid", "heat_transfer_coefficient", "W/(m^2 K)", "none in vacuum", default=UNSET,
        help="convective heat transfer coefficient"),
)

#: table -> its keys in order
TABLES: dict[str, tuple[Key, ...]] = {t: tuple(k for k in SCHEMA if k.table == t)
                                      for t in dict.fromkeys(k.table for k in SCHEMA)}
_BY_WHERE = {k.where: k for k in SCHEMA}


def schema_key(table: str, name: str) -> Key:
    """The :class:`Key` ``[table] name`` (KeyError when there is none)."""
    return _BY_WHERE[f"{table}.{name}"]


def _shown_default(key: Key) -> str:
    v = key.value
    if v is REQUIRED or v is UNSET:
        return "**required**" if v is REQUIRED else "unset"
    if isinstance(v, (bool, str)):
        return str(v).lower() if isinstance(v, bool) else f'"{v}"'
    return f"{v:g}" + ("" if key.unit in KINDS else f" {key.unit}")


def reference() -> str:
    """The configuration reference (docs/configuration.md): every key of
    :data:`SCHEMA` with its unit, default and source, table by table."""
    lines = ["# Configuration reference", "",
             "Generated from `piezocantilever.config.schema.SCHEMA`, the one place where",
             "each key, its unit and its default are decided (docs/theory.md section 20).",
             "A value is an SI number or a string with units (`\"400 um\"`). Only the",
             "keys marked required must be given; `piezocantilever info CONFIG` names",
             "every value that took its default, on one line. Each `[noise]` key is also",
             "a flag of `noise` and `design`, spelled with dashes (`--carrier-count`).",
             ""]
    for table, keys in TABLES.items():
        lines += [f"## [{table}]", "", "| key | unit | default | source of the default | meaning |",
                  "|---|---|---|---|---|"]
        for k in keys:
            unit = k.unit if k.unit not in ("number", "number-or-list") else "-"
            lines.append(f"| `{k.name}` | {unit} | {_shown_default(k)} | {k.source} | "
                         f"{k.help} |")
        lines.append("")
    lines += ["## [columns]", "",
              "Optional: which column of the lab's record files holds which column a",
              "command reads, `NAME = \"HEADER\"` (`voltage = \"deflection signal [mV]\"`,",
              "`base_position = \"z [nm]\"` for a bare header `z`), as `--columns` takes it.",
              "Every command that reads a file on this config uses it when `--columns` is",
              "not given, each file taking the entries whose name it reads and whose header",
              "it holds (docs/data-columns.md).", ""]
    return "\n".join(lines)
