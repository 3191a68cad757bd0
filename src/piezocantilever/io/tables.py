"""Tables in and out: one reader for every CSV, HDF5 and npy input, one CSV writer.

:func:`read_table` reads the columns of a :class:`Schema` (each with its SI
unit) into a :class:`Table`, in SI units, by the rules of docs/data-columns.md
(a header ``name``, ``name_<suffix>`` or ``name [unit]``; ``--units`` and
``--columns``). Empty cells and ``nan`` become NaN, for the caller to judge;
columns the schema does not name are ignored. Every refusal is an
:class:`~piezocantilever.errors.InputError` naming the file and, where it
applies, the column, the data row (1 = the first row below the header) and
the rule. :func:`write_csv` writes unit-suffixed headers, no comment lines
and 17 significant digits, so ``pandas.read_csv(path)`` loads it as it is and
a write and a read give the same numbers.
"""

from __future__ import annotations

import csv
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from .. import errors
from ..errors import InputError, UnitError
from .formats import (FORMATS, MAX_INPUT_BYTES, FallbackColumns, RawColumns, check_readable,
                      data_rows, read_csv_columns, read_hdf5_columns, read_npy_columns)
from .naming import key, unit_suffix

__all__ = ["Column", "Schema", "Table", "read_table", "read_groups", "parse_units_option",
           "parse_columns_option", "split_columns", "FallbackColumns", "data_rows",
           "check_uniform_time", "write_csv", "to_frame", "MAX_INPUT_BYTES", "FORMATS"]



@dataclass(frozen=True)
class Column:
    """One column a command reads: ``unit`` is its SI unit (``""`` for a
    dimensionless number, None for a text label such as ``segment``)."""

    name: str
    unit: str | None = ""
    required: bool = True
    description: str = ""


@dataclass(frozen=True)
class Schema:
    """The columns of one kind of file. ``one_of`` lists groups of column names of which at
    least one must be present (e.g. ``("voltage", "force")``); ``min_rows`` the fewest data
    rows."""

    name: str
    columns: tuple[Column, ...]
    one_of: tuple[tuple[str, ...], ...] = ()
    min_rows: int = 2

    def column(self, name: str) -> Column:
        return {c.name: c for c in self.columns}[name]

    @property
    def names(self) -> list[str]:
        return [c.name for c in self.columns]

    def describe(self) -> str:
        """``time [s], voltage [V], base_position [m] (optional)`` for messages."""
        return ", ".join(c.name + (f" [{c.unit}]" if c.unit else "")
                         + ("" if c.required else " (optional)") for c in self.columns)


@dataclass(frozen=True)
class Table:
    """Columns read from one file, in SI units."""

    columns: dict  # the schema's columns the file holds, each (n_rows,): float64 or str
    units: dict  # SI unit of each column
    source: str  # the file (and group), for messages
    # from the file: dt and t0 [s] of .h5/.npy records, header (as written), other_columns
    attrs: dict = field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    def __contains__(self, name: str) -> bool:
        return name in self.columns

    def get(self, name: str, default=None):
        return self.columns.get(name, default)

    @property
    def n_rows(self) -> int:
        return len(next(iter(self.columns.values()))) if self.columns else 0

    def rows(self, mask_or_index) -> str:
        """``"data rows 3, 7, 9 ... (12 in all)"`` for a boolean mask or 0-based indices."""
        idx = np.asarray(mask_or_index)
        return data_rows(np.flatnonzero(idx) if idx.dtype == bool else idx)

    def check_finite(self, names: Sequence[str]) -> None:
        """Refuse the rows where one of ``names`` (those the table holds) is NaN,
        empty or infinite, naming the file, the rows and the columns."""
        names = [n for n in names if n in self.columns]
        bad = np.zeros(self.n_rows, bool)
        for n in (n for n in names if self.columns[n].dtype.kind == "f"):
            bad |= ~np.isfinite(self.columns[n])
        if bad.any():
            raise InputError(f"{self.source}: {self.rows(bad)} hold NaN, empty or infinite "
                             f"cells in the columns {', '.join(names)}")

    def increasing(self, name: str = "time") -> np.ndarray:
        """Column ``name``, refused unless it increases strictly (naming the
        first row that does not)."""
        t = self[name]
        d = np.diff(t)
        if np.any(d <= 0):
            k = int(np.argmax(d <= 0)) + 1
            raise InputError(f"{self.source}: {self.rows([k])}: {name} must increase")
        return t


def parse_units_option(text: str | Mapping | None, *, flag: str = "--units") -> dict[str, str]:
    """``"voltage=mV,base_position=nm"`` -> ``{"voltage": "mV", "base_position": "nm"}``."""
    return _pairs(text, flag=flag, example="voltage=mV", what="COLUMN=UNIT")


def _pairs(text, *, flag: str, example: str = "voltage=deflection signal [mV]",
           what: str = "NAME=HEADER") -> dict[str, str]:
    """``NAME=VALUE,...`` (or a mapping) as a dict, each name once."""
    if not text:
        return {}
    if isinstance(text, Mapping):
        return {str(k).strip(): str(v).strip() for k, v in text.items()}
    if len(text) > 2000:
        raise UnitError(f"{flag}: the value is longer than 2000 characters")
    out: dict[str, str] = {}
    for item in filter(str.strip, text.split(",")):
        name, sep, value = (s.strip() for s in item.partition("="))
        if not sep or not name or not value:
            raise UnitError(f"{flag} item {item.strip()[:60]!r} must read {what}, e.g. "
                            f"{example}")
        if name in out:
            raise UnitError(f"{flag} names {name!r} twice")
        out[name] = value
    return out


def _refuse_unknown(names, schema: Schema, flag: str) -> None:
    unknown = [n for n in names if n not in schema.names]
    if unknown:
        raise InputError(f"{flag} names {', '.join(map(repr, unknown))}, which "
                         f"{schema.name} files do not have; the columns are {schema.describe()}")


def parse_columns_option(spec, schema: Schema | None = None, *,
                         flag: str = "--columns") -> dict[str, tuple[str, str | None]]:
    """Which file column holds which schema column, and its unit (docs/data-columns.md).

    ``spec`` reads ``NAME=HEADER,...`` (or is a mapping, or a TOML file with a
    ``[columns]`` table): NAME a column the command reads, HEADER the file's
    column as written, its unit the header's own (``deflection signal [mV]``)
    or, for a header without one, given in brackets (``base_position=z [nm]``).
    Returns NAME -> (HEADER, unit or None), a :class:`FallbackColumns` for one.
    """
    pairs = _column_pairs(spec, flag)
    if schema is not None:
        _refuse_unknown(pairs, schema, flag)
    out, seen = {}, {}
    for name, header in pairs.items():
        if header in seen:
            raise InputError(f"{flag} gives the file column {header!r} to both "
                             f"{seen[header]!r} and {name!r}")
        seen[header] = name
        m = re.match(r"^(.*?)\s*\[([^\[\]]*)\]\s*$", header)
        out[name] = (header, None if m is None else m.group(2).strip())
    return FallbackColumns(out) if isinstance(spec, FallbackColumns) else out


def split_columns(spec, schemas: Sequence[Schema], *,
                  flag: str = "--columns") -> list[dict[str, str]]:
    """One ``--columns`` spec (:func:`parse_columns_option`) split over the
    ``schemas`` of the files a run reads: for each, NAME -> HEADER of its
    columns. A name none of them reads is refused, and so is a spec for a
    run that reads no file."""
    pairs = _column_pairs(spec, flag)
    if pairs and not schemas:
        raise InputError(f"{flag} is given, but this run reads no file (its signals are "
                         f"specs, not files)")
    unknown = [n for n in pairs if not any(n in s.names for s in schemas)]
    if unknown:
        kinds = "; ".join(f"{s.name}: {s.describe()}" for s in schemas)
        raise InputError(f"{flag} names {', '.join(map(repr, unknown))}, which the files of "
                         f"this run do not have; their columns are {kinds}")
    return [{n: h for n, h in pairs.items() if n in s.names} for s in schemas]


def _column_pairs(spec, flag: str) -> dict[str, str]:
    """NAME -> HEADER of a ``--columns`` spec, or of the ``[columns]`` table of a TOML file."""
    if not (isinstance(spec, (str, os.PathLike)) and str(spec).lower().endswith(".toml")):
        return _pairs(spec, flag=flag)
    import tomllib
    try:
        table = tomllib.loads(Path(spec).read_text(encoding="utf-8")).get("columns")
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise InputError(f"{flag} {os.fspath(spec)}: cannot be read as TOML ({exc})") from None
    if not isinstance(table, dict) or not all(isinstance(v, str) for v in table.values()):
        raise InputError(f"{flag} {os.fspath(spec)}: needs a [columns] table of NAME = "
                         "\"HEADER\" entries, e.g. voltage = \"deflection signal [mV]\"")
    return _pairs(table, flag=flag)


def read_table(path, schema: Schema, *, units: str | Mapping | None = None,
               columns=None, group: str | None = None, flag: str = "--units") -> Table:
    """Read ``path`` (CSV, HDF5 or npy; module docstring) into the columns of
    ``schema``, in SI units. ``units`` gives the units of bare-named columns
    (``"voltage=mV,base_position=nm"``), ``columns`` which file column holds
    which schema column (:func:`parse_columns_option`), ``group`` the HDF5
    group of the record."""
    p = Path(path)
    shown = os.fspath(path) + (f":{group}" if group else "")
    check_readable(p)
    given = parse_units_option(units, flag=flag)
    _refuse_unknown(given, schema, flag)
    read = _READERS[FORMATS.get(p.suffix.lower(), "csv")]
    return _assemble(read(p, group, schema, parse_columns_option(columns, schema), shown),
                     schema, given, shown, flag)


_READERS = {"csv": read_csv_columns, "hdf5": read_hdf5_columns, "npy": read_npy_columns}


def read_groups(path) -> list[str]:
    """The groups of an HDF5 file that each hold one record ([] for other files,
    or a file whose record sits at the top level)."""
    p = Path(path)
    if FORMATS.get(p.suffix.lower()) != "hdf5":
        return []
    check_readable(p)
    import h5py
    try:
        with h5py.File(p, "r") as f:
            return sorted(k for k, v in f.items() if isinstance(v, h5py.Group))
    except OSError as exc:
        raise InputError(f"{os.fspath(path)}: not a readable HDF5 file ({exc})") from None


def _assemble(raw: RawColumns, schema: Schema, given: dict, shown: str, flag: str) -> Table:
    _time_from_attrs(raw, schema)
    _check_present(raw, schema, shown)
    _check_given(raw, given, shown, flag)
    out, units = _to_si(raw, schema, given, shown)
    n = len(next(iter(out.values()))) if out else 0
    if n < schema.min_rows:
        raise InputError(f"{shown}: has {n} data row{'s' if n != 1 else ''}; {schema.name} "
                         f"files need at least {schema.min_rows}")
    attrs = dict(raw.attrs, other_columns=raw.other)
    return Table(columns=out, units=units, source=shown, attrs=attrs)


def _time_from_attrs(raw: RawColumns, schema: Schema) -> None:
    """A time column built from ``dt`` and ``t0`` (HDF5, npy)."""
    if "time" in schema.names and "time" not in raw.columns and "dt" in raw.attrs \
            and raw.columns:
        n = len(next(iter(raw.columns.values())))
        raw.columns["time"] = float(raw.attrs.get("t0", 0.0)) + float(raw.attrs["dt"]) * \
            np.arange(n)
        raw.units["time"] = "s"


def _check_present(raw: RawColumns, schema: Schema, shown: str) -> None:
    have = ", ".join(map(str, raw.have)) or "none"
    missing = [c.name for c in schema.columns if c.required and c.name not in raw.columns]
    if missing:
        raise InputError(f"{shown}: missing column(s) {', '.join(missing)}; the file has "
                         f"{have} (needed: {schema.describe()}; a column of another name is "
                         "mapped with --columns NAME=HEADER)")
    for group_ in schema.one_of:
        if not any(g in raw.columns for g in group_):
            raise InputError(f"{shown}: needs one of the columns {', '.join(group_)}; the file "
                             f"has {have} (map another with --columns NAME=HEADER)")


def _check_given(raw: RawColumns, given: dict, shown: str, flag: str) -> None:
    for name in given:
        if name not in raw.columns:
            raise InputError(f"{flag} names the column {name!r}, which {shown} does not have "
                             f"(it has {', '.join(map(str, raw.have))})")
        if name in raw.stated:
            raise InputError(f"{shown}: the unit of column {name!r} is given both in the file "
                             f"({raw.units[name]!r}) and by {flag} ({given[name]!r})")


def _to_si(raw: RawColumns, schema: Schema, given: dict, shown: str) -> tuple[dict, dict]:
    from ..units import unit_factor
    out: dict[str, np.ndarray] = {}
    units: dict[str, str] = {}
    for name, values in raw.columns.items():
        c = schema.column(name)
        if c.unit is None:
            out[name] = values
            continue
        if values.dtype.kind not in "fiu":
            raise InputError(f"{shown}: column {name!r} holds text, not numbers")
        unit = given.get(name, raw.units.get(name))
        values = np.asarray(values, dtype=float)
        if unit is not None and unit != c.unit:
            try:
                factor = unit_factor(unit, c.unit, where=f"{shown}: column {name!r}")
            except UnitError as exc:
                raise InputError(str(exc)) from None
            values = values * factor
        out[name] = values
        units[name] = c.unit
    return out, units


def check_uniform_time(t: np.ndarray, *, source: str, rtol: float = 1e-3,
                       column: str = "time") -> float:
    """The sample time of a uniformly sampled record [s]. Refuses, naming the first bad data
    row: a non-finite time, a duplicate time, time going back, and a step that differs from
    the median step by more than ``rtol`` (a gap, such as a missing row, or jitter)."""
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise InputError(f"{source}: needs at least 2 samples in column {column!r}")
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        raise InputError(f"{source}: {data_rows(bad[:1])}, column {column!r}: the time is not a "
                         "finite number")
    d = np.diff(t)
    nonpos = np.flatnonzero(d <= 0)
    if nonpos.size:
        k = int(nonpos[0]) + 1
        what = "repeats the time of the row before" if d[k - 1] == 0 else "goes back in time"
        raise InputError(f"{source}: {data_rows([k])} (t = {errors.shown(t[k])} s) {what}; "
                         "time must increase")
    step = float(np.median(d))
    off = np.flatnonzero(np.abs(d - step) > rtol * step)
    if off.size:
        k = int(off[0])
        if d[k] > 1.5 * step:
            missing = int(round(d[k] / step)) - 1
            why = (f"a gap of {errors.shown(d[k])} s ({missing} "
                   f"sample{'s' if missing != 1 else ''} missing?)")
        else:
            why = f"a step of {errors.shown(d[k])} s"
        raise InputError(f"{source}: {data_rows([k + 1])} follows {why} where the record "
                         f"steps by {errors.shown(step)} s; the samples must be uniform to "
                         f"{rtol:g} (resample, or fill the missing rows with NaN)")
    return (float(t[-1]) - float(t[0])) / (t.size - 1)


def write_csv(path, columns: Mapping[str, Sequence], units: Mapping[str, str] | None = None
              ) -> Path:
    """Write equal-length columns (each (n_rows,): numbers, written with 17
    significant digits, or text labels) as CSV that ``pandas.read_csv`` loads;
    a column with a unit in ``units`` is headed ``name_<suffix>``
    (:mod:`piezocantilever.io.naming`)."""
    units = dict(units or {})
    names = list(columns)
    cols = [np.asarray(columns[n]) for n in names]
    if len({len(c) for c in cols}) > 1:
        raise ValueError(f"columns of different lengths: {dict(zip(names, map(len, cols)))}")
    text = [c.dtype.kind in "USO" for c in cols]
    with open(path, "w", encoding="utf-8", newline="") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow([key(n, units.get(n)) for n in names])
        if any(text):  # the labels quoted where they need it
            w.writerows([str(c[r]) if t else "%.17g" % float(c[r]) for c, t in zip(cols, text)]
                        for r in range(len(cols[0])))
        elif cols and len(cols[0]):
            np.savetxt(fh, np.column_stack([c.astype(float) for c in cols]), delimiter=",",
                       fmt="%.17g")
    return Path(path)


def column_name(name: str, unit: str | None) -> str:
    """The CSV header of a column: ``name_<unit suffix>`` (``time_s``), or ``name``
    itself when it already ends in that suffix (``f1_hz``) or has no unit."""
    suffix = unit_suffix(unit)
    return name if suffix and name.endswith("_" + suffix) else key(name, unit)


def to_frame(columns: Mapping[str, np.ndarray], units: Mapping[str, str] | None = None):
    """Named columns as a ``pandas.DataFrame`` (pandas: the optional ``frame`` extra)
    whose column names are the CSV headers (:func:`column_name`: ``time_s``,
    ``force_n``); ``frame.attrs["units"]`` maps each of them to its SI unit."""
    try:
        import pandas as pd
    except ImportError:
        from ..errors import MissingDependencyError
        raise MissingDependencyError("a DataFrame needs pandas: pip install "
                                     "'piezocantilever[frame]' (columns() gives the same data "
                                     "as a dict)") from None
    units = dict(units or {})
    names = {k: column_name(k, units.get(k)) for k in columns}
    frame = pd.DataFrame({names[k]: np.asarray(v) for k, v in columns.items()})
    frame.attrs["units"] = {names[k]: u for k, u in units.items() if k in names}
    return frame
