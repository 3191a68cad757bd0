"""Tables in and out: one reader for every CSV, HDF5 and npy input, one CSV writer.

Reading (:func:`read_table`) takes a :class:`Schema`, the columns a command
needs with their SI units, and returns them in SI units as a :class:`Table`.
The formats:

CSV
    One header row, then one row per sample; a UTF-8 byte-order mark (Excel's
    "CSV UTF-8") is accepted, as are ``#`` comment lines, blank lines and
    CRLF line ends. A header cell reads ``name`` (SI units, or the unit given
    by ``--units name=UNIT``), ``name [unit]`` (any unit of the right
    dimension) or ``name_<suffix>`` with the column's SI suffix
    (:mod:`piezocantilever.io.naming`: ``time_s``, ``voltage_v``), which is
    how the project writes them. Empty cells and ``nan`` become NaN; the
    caller decides what NaN means.
HDF5 (``.h5``, ``.hdf5``)
    One 1-D dataset per column, each with a ``unit`` attribute; a missing
    ``time`` column is built from the file attributes ``dt`` and ``t0``.
    ``group=`` reads one group of a file that holds many records.
NumPy (``.npy``)
    A structured array with one field per column; units and ``dt``/``t0`` in
    the sidecar ``NAME.npy.json``.

Every refusal is an :class:`~piezocantilever.errors.InputError` naming the
file, and where it applies the column, the data row (1 = the first row
below the header, as a spreadsheet counts rows under its header) and the
rule. Columns the schema does not name are ignored, so the output of one
command is a valid input of the next.

Writing (:func:`write_csv`): a header of unit-suffixed names and no comment
lines, so ``pandas.read_csv(path)`` loads it as it is; floats with 17
significant digits, so a write and a read give the same numbers.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from ..errors import InputError, UnitError
from .naming import key, unit_suffix

__all__ = ["Column", "Schema", "Table", "read_table", "read_groups", "parse_units_option",
           "parse_columns_option", "select_columns", "data_rows", "check_uniform_time", "write_csv", "to_frame", "MAX_INPUT_BYTES", "FORMATS"]

MAX_INPUT_BYTES = 2 * 2 ** 30  # a CSV larger than this is refused (use .h5 or .npy)
FORMATS = {".csv": "csv", ".txt": "csv", ".h5": "hdf5", ".hdf5": "hdf5", ".npy": "npy"}
_HEADER = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_]*)\s*(?:\[(.*)\])?\s*$")
_BRACKET = re.compile(r"\s*\[[^\[\]]*\]\s*$")  # a header's trailing "[unit]"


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
    """The columns of one kind of file.

    ``one_of`` lists groups of column names of which at least one must be
    present (e.g. ``("voltage", "force")``); ``min_rows`` the fewest data rows.
    """

    name: str
    columns: tuple[Column, ...]
    one_of: tuple[tuple[str, ...], ...] = ()
    min_rows: int = 2

    def column(self, name: str) -> Column:
        for c in self.columns:
            if c.name == name:
                return c
        raise KeyError(name)

    @property
    def names(self) -> list[str]:
        return [c.name for c in self.columns]

    def describe(self) -> str:
        """``time [s], voltage [V], base_position [m] (optional)`` for messages."""
        parts = []
        for c in self.columns:
            u = f" [{c.unit}]" if c.unit else ""
            parts.append(f"{c.name}{u}" + ("" if c.required else " (optional)"))
        return ", ".join(parts)


@dataclass(frozen=True)
class Table:
    """Columns read from one file, in SI units.

    Attributes
    ----------
    columns : dict of str -> ndarray, each of shape (n_rows,)
        The schema's columns that the file holds (float64; text columns as
        arrays of str).
    units : dict of str -> str
        SI unit of each column.
    source : str
        The file (and group), for messages.
    attrs : dict
        Metadata from the file: ``dt`` and ``t0`` [s] of .h5/.npy records,
        ``header`` (the columns as written), ``other_columns``.
    """

    columns: dict
    units: dict
    source: str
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
        if idx.dtype == bool:
            idx = np.flatnonzero(idx)
        return _rows(idx)

    def nan_rows(self, names: Sequence[str]) -> np.ndarray:
        """0-based indices of the rows where any of ``names`` is NaN."""
        bad = np.zeros(self.n_rows, bool)
        for n in names:
            if n in self.columns and self.columns[n].dtype.kind == "f":
                bad |= np.isnan(self.columns[n])
        return np.flatnonzero(bad)

    def check_finite(self, names: Sequence[str]) -> None:
        """Refuse the rows where one of ``names`` (those the table holds) is NaN,
        empty or infinite, naming the file, the rows and the columns."""
        names = [n for n in names if n in self.columns]
        bad = np.zeros(self.n_rows, bool)
        for n in names:
            if self.columns[n].dtype.kind == "f":
                bad |= ~np.isfinite(self.columns[n])
        if bad.any():
            raise InputError(f"{self.source}: {self.rows(bad)} hold NaN, empty or infinite "
                             f"cells in the columns {', '.join(names)}")


def data_rows(idx, limit: int = 10) -> str:
    """``"data rows 3, 7, 9 ... (12 in all)"`` for 0-based row indices (the
    rows as a spreadsheet counts them under its header)."""
    idx = np.asarray(idx, dtype=int)
    word = "data row" if idx.size == 1 else "data rows"
    s = ", ".join(str(int(i) + 1) for i in idx[:limit])
    return f"{word} {s}" + (f" ... ({idx.size} in all)" if idx.size > limit else "")


_rows = data_rows


def parse_units_option(text: str | Mapping | None, *, flag: str = "--units") -> dict[str, str]:
    """``"voltage=mV,base_position=nm"`` -> ``{"voltage": "mV", "base_position": "nm"}``."""
    return _pairs(text, flag=flag, example="voltage=mV", what="COLUMN=UNIT")


def _pairs(text, *, flag: str, example: str, what: str) -> dict[str, str]:
    """``NAME=VALUE,...`` (or a mapping) as a dict, each name once."""
    if not text:
        return {}
    if isinstance(text, Mapping):
        return {str(k).strip(): str(v).strip() for k, v in text.items()}
    if len(text) > 2000:
        raise UnitError(f"{flag}: the value is longer than 2000 characters")
    out: dict[str, str] = {}
    for item in text.split(","):
        if not item.strip():
            continue
        name, sep, value = item.partition("=")
        name, value = name.strip(), value.strip()
        if not sep or not name or not value:
            raise UnitError(f"{flag} item {item.strip()[:60]!r} must read {what}, e.g. "
                            f"{example}")
        if name in out:
            raise UnitError(f"{flag} names {name!r} twice")
        out[name] = value
    return out


def parse_columns_option(spec, schema: Schema | None = None, *,
                         flag: str = "--columns") -> dict[str, tuple[str, str | None]]:
    """Which file column holds which schema column, and its unit.

    ``spec`` reads ``NAME=HEADER,...`` (or is a mapping, or the path of a
    TOML file whose ``[columns]`` table maps NAME = "HEADER"): NAME is a
    column the command reads (``time``, ``voltage``, ``base_position``...),
    HEADER the file's column as written. The unit is the header's own
    (``voltage=deflection signal [mV]``, where the file's header reads
    ``deflection signal [mV]``), or given after the header in brackets when
    the file's header has none (``base_position=z [nm]`` for a header
    ``z``). Returns NAME -> (HEADER, unit or None).
    """
    if isinstance(spec, (str, os.PathLike)) and str(spec).lower().endswith(".toml"):
        spec = _columns_table(Path(spec), flag)
    pairs = _pairs(spec, flag=flag, example="voltage=deflection signal [mV]",
                   what="NAME=HEADER")
    if schema is not None:
        unknown = [n for n in pairs if n not in schema.names]
        if unknown:
            raise InputError(f"{flag} names {', '.join(map(repr, unknown))}, which "
                             f"{schema.name} files do not have; the columns are "
                             f"{schema.describe()}")
    out, seen = {}, {}
    for name, header in pairs.items():
        if header in seen:
            raise InputError(f"{flag} gives the file column {header!r} to both "
                             f"{seen[header]!r} and {name!r}")
        seen[header] = name
        m = re.match(r"^(.*?)\s*\[([^\[\]]*)\]\s*$", header)
        out[name] = (header, None) if m is None else (header, m.group(2).strip())
    return out


def select_columns(spec, schema: Schema, *, flag: str = "--columns") -> dict[str, str]:
    """The part of a ``--columns`` spec that names ``schema``'s columns (for a
    command that reads several kinds of file under one flag): NAME -> HEADER."""
    if isinstance(spec, (str, os.PathLike)) and str(spec).lower().endswith(".toml"):
        spec = _columns_table(Path(spec), flag)
    pairs = _pairs(spec, flag=flag, example="voltage=deflection signal [mV]",
                   what="NAME=HEADER")
    return {n: h for n, h in pairs.items() if n in schema.names}


def _columns_table(path: Path, flag: str) -> dict:
    import tomllib
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise InputError(f"{flag} {os.fspath(path)}: cannot be read as TOML ({exc})") from None
    table = doc.get("columns")
    if not isinstance(table, dict) or not all(isinstance(v, str) for v in table.values()):
        raise InputError(f"{flag} {os.fspath(path)}: needs a [columns] table of NAME = "
                         "\"HEADER\" entries, e.g. voltage = \"deflection signal [mV]\"")
    return table


def _display(path) -> str:
    return os.fspath(path)


@dataclass
class _Raw:
    """Columns as a file holds them, keyed by the schema's names.

    ``units``: the unit the file states for a column (header, dataset
    attribute or sidecar); ``stated``: the columns whose unit the file
    states in its header (a ``--units`` for them is a conflict); ``have``:
    the file's columns as written, for messages.
    """

    columns: dict
    units: dict
    stated: set
    have: list
    attrs: dict
    other: list


def read_table(path, schema: Schema, *, units: str | Mapping | None = None,
               columns=None, group: str | None = None, flag: str = "--units") -> Table:
    """Read ``path`` (CSV, HDF5 or npy) into the columns of ``schema``, in SI units.

    Parameters
    ----------
    path : path-like
    schema : Schema
    units : str or mapping, optional
        Units of bare-named columns, ``"voltage=mV,base_position=nm"``; a
        name the schema does not read, or the file does not hold, is refused.
    columns : str, mapping or path, optional
        Which file column holds which schema column (:func:`parse_columns_option`).
    group : str, optional
        For HDF5: the group holding the record.
    """
    p = Path(path)
    shown = _display(path) + (f":{group}" if group else "")
    _check_readable(p)
    fmt = FORMATS.get(p.suffix.lower(), "csv")
    given = parse_units_option(units, flag=flag)
    unknown = [n for n in given if n not in schema.names]
    if unknown:
        raise InputError(f"{flag} names {', '.join(map(repr, unknown))}, which "
                         f"{schema.name} files do not have; the columns are {schema.describe()}")
    mapping = parse_columns_option(columns, schema)
    if fmt == "hdf5":
        raw = _read_hdf5(p, group, schema, mapping, shown)
    elif fmt == "npy":
        raw = _read_npy(p, schema, mapping, shown)
    else:
        if group is not None:
            raise InputError(f"{shown}: a CSV file has no groups")
        raw = _read_csv(p, schema, mapping, shown)
    return _assemble(raw, schema, given, shown, flag)


def read_groups(path) -> list[str]:
    """The groups of an HDF5 file that each hold one record ([] for other files,
    or a file whose record sits at the top level)."""
    p = Path(path)
    if FORMATS.get(p.suffix.lower()) != "hdf5":
        return []
    _check_readable(p)
    import h5py
    try:
        with h5py.File(p, "r") as f:
            return sorted(k for k, v in f.items() if isinstance(v, h5py.Group))
    except OSError as exc:
        raise InputError(f"{_display(path)}: not a readable HDF5 file ({exc})") from None


def _check_readable(p: Path) -> None:
    shown = _display(p)
    try:
        st = os.stat(p)
    except FileNotFoundError:
        raise InputError(f"{shown} does not exist") from None
    except OSError as exc:
        raise InputError(f"{shown}: cannot be read ({exc.strerror})") from None
    import stat as _stat
    if _stat.S_ISDIR(st.st_mode):
        raise InputError(f"{shown} is a folder, not a data file")
    if not _stat.S_ISREG(st.st_mode):
        raise InputError(f"{shown} is not a regular file (a device or FIFO cannot be read "
                         "as data)")
    if not os.access(p, os.R_OK):
        raise InputError(f"{shown}: cannot be read (permission denied)")
    if st.st_size == 0:
        raise InputError(f"{shown} is empty")


def _read_text(p: Path, shown: str) -> str:
    size = p.stat().st_size
    if size > MAX_INPUT_BYTES:
        raise InputError(f"{shown} holds {size / 2 ** 30:.3g} GiB, more than the "
                         f"{MAX_INPUT_BYTES / 2 ** 30:g} GiB a CSV may have; write the record "
                         "as .h5 or .npy")
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise InputError(f"{shown}: cannot be read ({exc.strerror})") from None
    if b"\x00" in data[:65536]:
        raise InputError(f"{shown} is a binary file, not a CSV text file")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[:exc.start].count(b"\n") + 1
        raise InputError(f"{shown}: line {line} is not UTF-8 text (byte 0x{data[exc.start]:02x});"
                         " save the file as UTF-8") from None


# -- CSV: lines -> header -> names -> numbers and labels ------------------------
def _csv_lines(text: str, shown: str) -> tuple[str, list[str], list[int] | None]:
    """(header line, data lines, their line numbers or None when they follow
    the header without gaps), comment and blank lines dropped."""
    lines = text.splitlines()
    if "#" not in text and all(lines) and lines:
        return lines[0], lines[1:], None
    body = [(i, ln) for i, ln in enumerate(lines, start=1)
            if ln.strip() and not ln.lstrip().startswith("#")]
    if not body:
        raise InputError(f"{shown} holds no header row and no data")
    return body[0][1], [ln for _, ln in body[1:]], [i for i, _ in body[1:]]


def _csv_header(line: str, shown: str) -> list[str]:
    if ";" in line and "," not in line:
        raise InputError(f"{shown}: the header is separated by ';'; the project reads "
                         "comma-separated files")
    header = [h.strip() for h in next(csv.reader([line]))]
    if any(h == "" for h in header):
        raise InputError(f"{shown}: the header has an empty column name: {line[:80]!r}")
    if len(set(header)) != len(header):
        dup = sorted({h for h in header if header.count(h) > 1})
        raise InputError(f"{shown}: duplicate column name(s) {dup} in the header")
    return header


def _read_csv(p: Path, schema: Schema, mapping: dict, shown: str) -> _Raw:
    header_line, rows, line_of = _csv_lines(_read_text(p, shown), shown)
    header = _csv_header(header_line, shown)
    names, hunits, stated = _header_names(header, schema, mapping, shown)
    wanted = [j for j, n in enumerate(names) if n is not None]
    labels = [j for j in wanted if schema.column(names[j]).unit is None]
    numeric = [j for j in wanted if j not in labels]
    cells = _csv_numbers(rows, len(header), numeric, labels, header, line_of, shown)
    columns = {names[j]: cells[j] for j in wanted}
    return _Raw(columns=columns, units=hunits, stated=stated, have=header,
                attrs={"header": header},
                other=[h for h, n in zip(header, names) if n is None])


def _csv_numbers(rows, width, numeric, labels, header, line_of, shown) -> dict:
    """Column index -> values: the fast whole-file parse, else the careful
    row-by-row one that names the first bad cell."""
    if not rows:
        return {j: np.zeros(0) for j in numeric + labels}
    if not labels and '"' not in rows[0]:
        try:
            return _fast_numbers(rows, width, numeric)
        except ValueError:
            pass
    return _parse_rows(rows, header, numeric, labels, line_of, shown)


def _fast_numbers(rows: list[str], width: int, numeric: list[int]) -> dict:
    """All cells of rows of plain numbers, split at once; ValueError for
    anything else (a quote, an empty cell, a short row, a word)."""
    if any(r.count(",") != width - 1 for r in rows):
        raise ValueError("width")
    arr = np.array(",".join(rows).split(","), dtype=float).reshape(len(rows), width)
    return {j: arr[:, j].copy() for j in numeric}


def _parse_rows(rows, header, numeric, labels, line_of, shown) -> dict:
    """The careful row-by-row parse, which names the first bad cell."""
    out = {j: np.empty(len(rows)) for j in numeric}
    text = {j: [] for j in labels}
    for r, row in enumerate(csv.reader(rows)):
        if len(row) != len(header):
            line = f" (line {line_of[r]})" if line_of is not None else ""
            raise InputError(f"{shown}: {_rows([r])}{line} has {len(row)} cells, the header "
                             f"has {len(header)}")
        for j in numeric:
            out[j][r] = _cell_number(row[j], r, header[j], shown)
        for j in labels:
            text[j].append(row[j].strip())
    out.update({j: np.array(v, dtype=str) for j, v in text.items()})
    return out


def _cell_number(cell: str, r: int, name: str, shown: str) -> float:
    cell = cell.strip()
    if cell == "" or cell.lower() in ("nan", "na", "n/a"):
        return math.nan
    try:
        return float(cell)
    except ValueError:
        raise InputError(f"{shown}: {_rows([r])}, column {name!r} holds {cell[:40]!r}, which "
                         "is not a number") from None


def _header_names(header, schema: Schema, mapping: dict, shown: str):
    """Map each header cell to a schema column name (or None); the units the
    header (or ``--columns``) gives, and which of them the header states."""
    by_header = {h: (n, u) for n, (h, u) in mapping.items()}
    names: list[str | None] = []
    units: dict[str, str] = {}
    stated: set = set()
    for h in header:
        name, unit, in_file = _header_name(h, schema, by_header)
        names.append(name)
        if name is not None and unit is not None:
            units[name] = unit
            if in_file:
                stated.add(name)
    missing = [f"{n}={h}" for n, (h, _) in mapping.items() if n not in names]
    if missing:
        raise InputError(f"{shown}: --columns names {', '.join(missing)}, but the header "
                         f"has no such column (it has {', '.join(header)})")
    found = [n for n in names if n is not None]
    dup = sorted({n for n in found if found.count(n) > 1})
    if dup:
        raise InputError(f"{shown}: column(s) {dup} appear more than once (under different "
                         "headers)")
    return names, units, stated


def _header_name(h: str, schema: Schema, by_header: dict):
    """(schema name or None, unit or None, unit stated by the header) of one cell."""
    if h in by_header:  # mapped as written: its unit, if any, is the header's
        name, unit = by_header[h]
        return name, unit, unit is not None
    for hh, (name, unit) in by_header.items():
        if unit is not None and _BRACKET.sub("", hh) == h:
            return name, unit, False  # a bare header, its unit given by --columns
    mapped = {n for n, _ in by_header.values()}
    name, unit = _own_name(h, schema)
    if name in mapped:
        return None, None, False  # that column is read from the header --columns names
    return name, unit, unit is not None


def _own_name(h: str, schema: Schema):
    """(schema name, unit) of a header that names a schema column itself."""
    if h in schema.names:
        return h, None
    c = _suffixed(schema).get(h)
    if c is not None:
        return c.name, c.unit
    m = _HEADER.match(h)
    if m and m.group(2) is not None and m.group(1) in schema.names:
        return m.group(1), m.group(2).strip()
    return None, None


def _suffixed(schema: Schema) -> dict:
    return {key(c.name, c.unit): c for c in schema.columns if c.unit}


# -- HDF5 and npy ----------------------------------------------------------------
def _dataset_names(names, schema: Schema, mapping: dict) -> dict:
    """File column -> (schema name, unit stated by the name or None)."""
    by_file = {h: (n, u) for n, (h, u) in mapping.items()}
    out = {}
    suffixed = _suffixed(schema)
    for name in names:
        if name in by_file:
            out[name] = by_file[name]
        elif name in schema.names and name not in {n for n, _ in by_file.values()}:
            out[name] = (name, None)
        elif name in suffixed:
            out[name] = (suffixed[name].name, suffixed[name].unit)
    return out


def _read_hdf5(p: Path, group, schema: Schema, mapping: dict, shown: str) -> _Raw:
    import h5py
    try:
        f = h5py.File(p, "r")
    except OSError as exc:
        raise InputError(f"{shown}: not a readable HDF5 file ({exc})") from None
    with f:
        node = f
        if group is not None:
            if group not in f or not isinstance(f[group], h5py.Group):
                raise InputError(f"{shown}: the file has no group {group!r}")
            node = f[group]
        datasets = {k: v for k, v in node.items() if isinstance(v, h5py.Dataset) and v.ndim == 1}
        chosen = _dataset_names(datasets, schema, mapping)
        columns, units = {}, {}
        for ds_name, (name, unit) in chosen.items():
            values, file_unit = _dataset(datasets[ds_name], shown, ds_name)
            if values is None:
                continue
            columns[name] = values
            if (unit or file_unit) is not None:
                units[name] = unit or file_unit
        attrs = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in node.attrs.items()}
    return _Raw(columns=columns, units=units, stated=set(), have=list(datasets), attrs=attrs,
                other=[k for k in datasets if k not in chosen])


def _dataset(ds, shown: str, name: str):
    """(values or None for another type, unit attribute) of one dataset."""
    try:
        if ds.dtype.kind in "fiu":
            values = np.asarray(ds[...], dtype=float)
        elif ds.dtype.kind in "SOU":
            values = np.asarray(ds.asstr()[...] if ds.dtype.kind != "U" else ds[...], dtype=str)
        else:
            return None, None
    except OSError as exc:  # a corrupt chunk: h5py's filter error names no file
        raise InputError(f"{shown}: dataset {name!r} cannot be read, the file is damaged "
                         f"({exc})") from None
    unit = ds.attrs.get("unit")
    return values, (unit.decode() if isinstance(unit, bytes) else
                    None if unit is None else str(unit))


def _read_npy(p: Path, schema: Schema, mapping: dict, shown: str) -> _Raw:
    from .outputs import sidecar_path
    try:
        arr = np.load(p, mmap_mode="r", allow_pickle=False)
    except (ValueError, OSError) as exc:
        raise InputError(f"{shown}: not a readable .npy file ({exc})") from None
    if arr.dtype.names is None or arr.ndim != 1:
        raise InputError(f"{shown}: the .npy file must hold a 1-D structured array with one "
                         "field per column (as `simulate --out x.npy` writes)")
    meta = _sidecar(sidecar_path(p), p.with_suffix(".json"))
    file_units = dict(zip(meta.get("outputs") or meta.get("columns") or [],
                          meta.get("units", [])))
    fields = [n for n in arr.dtype.names if arr.dtype[n].kind in "fiu"]
    chosen = _dataset_names(fields, schema, mapping)
    columns, units = {}, {}
    for fname, (name, unit) in chosen.items():
        columns[name] = np.asarray(arr[fname], dtype=float)
        if (unit or file_units.get(fname)) is not None:
            units[name] = unit or file_units.get(fname)
    attrs = {k: v for k, v in meta.items() if k in ("dt", "t0", "model", "n_samples")}
    return _Raw(columns=columns, units=units, stated=set(), have=list(arr.dtype.names),
                attrs=attrs, other=[n for n in arr.dtype.names if n not in chosen])


def _sidecar(*candidates) -> dict:
    for cand in candidates:
        if cand.is_file():
            try:
                return json.loads(cand.read_text(encoding="utf-8"))
            except (OSError, ValueError) as exc:
                raise InputError(f"{cand}: the sidecar is not valid JSON ({exc})") from None
    return {}


# -- from the file's columns to the schema's, in SI --------------------------------
def _assemble(raw: _Raw, schema: Schema, given: dict, shown: str, flag: str) -> Table:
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


def _time_from_attrs(raw: _Raw, schema: Schema) -> None:
    """A time column built from ``dt`` and ``t0`` (HDF5, npy)."""
    if "time" in schema.names and "time" not in raw.columns and "dt" in raw.attrs \
            and raw.columns:
        n = len(next(iter(raw.columns.values())))
        raw.columns["time"] = float(raw.attrs.get("t0", 0.0)) + float(raw.attrs["dt"]) * \
            np.arange(n)
        raw.units["time"] = "s"


def _check_present(raw: _Raw, schema: Schema, shown: str) -> None:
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


def _check_given(raw: _Raw, given: dict, shown: str, flag: str) -> None:
    for name in given:
        if name not in raw.columns:
            raise InputError(f"{flag} names the column {name!r}, which {shown} does not have "
                             f"(it has {', '.join(map(str, raw.have))})")
        if name in raw.stated:
            raise InputError(f"{shown}: the unit of column {name!r} is given both in the file "
                             f"({raw.units[name]!r}) and by {flag} ({given[name]!r})")


def _to_si(raw: _Raw, schema: Schema, given: dict, shown: str) -> tuple[dict, dict]:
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
    """The sample time of a uniformly sampled record [s].

    Refuses, naming the first bad data row: a non-finite time, a duplicate
    time, time going back, and a step that differs from the median step by
    more than ``rtol`` (a gap, such as a missing row, or jitter).
    """
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise InputError(f"{source}: needs at least 2 samples in column {column!r}")
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        raise InputError(f"{source}: {_rows(bad[:1])}, column {column!r}: the time is not a "
                         "finite number")
    d = np.diff(t)
    nonpos = np.flatnonzero(d <= 0)
    if nonpos.size:
        k = int(nonpos[0]) + 1
        what = "repeats the time of the row before" if d[k - 1] == 0 else "goes back in time"
        raise InputError(f"{source}: {_rows([k])} (t = {t[k]!r} s) {what}; time must "
                         "increase")
    step = float(np.median(d))
    off = np.flatnonzero(np.abs(d - step) > rtol * step)
    if off.size:
        k = int(off[0])
        if d[k] > 1.5 * step:
            missing = int(round(d[k] / step)) - 1
            why = (f"a gap of {d[k]!r} s ({missing} sample{'s' if missing != 1 else ''} "
                   "missing?)")
        else:
            why = f"a step of {d[k]!r} s"
        raise InputError(f"{source}: {_rows([k + 1])} follows {why} where the record steps by "
                         f"{step!r} s; the samples must be uniform to {rtol:g} (resample, or "
                         "fill the missing rows with NaN)")
    return (float(t[-1]) - float(t[0])) / (t.size - 1)


def write_csv(path, columns: Mapping[str, Sequence], units: Mapping[str, str] | None = None
              ) -> Path:
    """Write equal-length columns as CSV that ``pandas.read_csv(path)`` loads.

    Parameters
    ----------
    path : path-like
        Where to write (commands pass a staged path from their transaction).
    columns : mapping of str -> array_like, each of shape (n_rows,)
        Numbers (written with 17 significant digits) or text labels.
    units : mapping of str -> str, optional
        SI unit of each numeric column; the header then reads
        ``name_<suffix>`` (:mod:`piezocantilever.io.naming`).
    """
    units = dict(units or {})
    names = list(columns)
    cols = [np.asarray(columns[n]) for n in names]
    lengths = {len(c) for c in cols}
    if len(lengths) > 1:
        raise ValueError(f"columns of different lengths: {dict(zip(names, map(len, cols)))}")
    header = [key(n, units.get(n)) for n in names]
    text_cols = [c.dtype.kind in "USO" for c in cols]
    with open(path, "w", encoding="utf-8", newline="") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(header)
        if not any(text_cols):
            if cols and len(cols[0]):
                data = np.column_stack([c.astype(float) for c in cols])
                np.savetxt(fh, data, delimiter=",", fmt="%.17g")
        else:
            n = len(cols[0]) if cols else 0
            for r in range(n):
                w.writerow([str(c[r]) if is_text else _num(c[r])
                            for c, is_text in zip(cols, text_cols)])
    return Path(path)


def _num(v) -> str:
    v = float(v)
    return "nan" if math.isnan(v) else format(v, ".17g")


def to_frame(columns: Mapping[str, np.ndarray], units: Mapping[str, str] | None = None):
    """Named columns as a ``pandas.DataFrame`` (pandas: the optional ``frame`` extra);
    the SI units are in ``frame.attrs["units"]``."""
    try:
        import pandas as pd
    except ImportError:
        from ..errors import MissingDependencyError
        raise MissingDependencyError("a DataFrame needs pandas: pip install "
                                     "'piezocantilever[frame]' (columns() gives the same data "
                                     "as a dict)") from None
    frame = pd.DataFrame({k: np.asarray(v) for k, v in columns.items()})
    frame.attrs["units"] = dict(units or {})
    return frame


def suffix_of(unit: str | None) -> str:  # re-exported for writers that build keys
    return unit_suffix(unit)
