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
           "check_uniform_time", "write_csv", "to_frame", "MAX_INPUT_BYTES", "FORMATS"]

MAX_INPUT_BYTES = 2 * 2 ** 30  # a CSV larger than this is refused (use .h5 or .npy)
FORMATS = {".csv": "csv", ".txt": "csv", ".h5": "hdf5", ".hdf5": "hdf5", ".npy": "npy"}
_HEADER = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_]*)\s*(?:\[(.*)\])?\s*$")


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


def _rows(idx: np.ndarray, limit: int = 10) -> str:
    idx = np.asarray(idx, dtype=int)
    word = "data row" if idx.size == 1 else "data rows"
    s = ", ".join(str(int(i) + 1) for i in idx[:limit])
    return f"{word} {s}" + (f" ... ({idx.size} in all)" if idx.size > limit else "")


def parse_units_option(text: str | Mapping | None, *, flag: str = "--units") -> dict[str, str]:
    """``"voltage=mV,base_position=nm"`` -> ``{"voltage": "mV", "base_position": "nm"}``."""
    if not text:
        return {}
    if isinstance(text, Mapping):
        return {str(k): str(v) for k, v in text.items()}
    if len(text) > 2000:
        raise UnitError(f"{flag}: the value is longer than 2000 characters")
    out: dict[str, str] = {}
    for item in text.split(","):
        if not item.strip():
            continue
        name, sep, unit = item.partition("=")
        name, unit = name.strip(), unit.strip()
        if not sep or not name or not unit:
            raise UnitError(f"{flag} item {item.strip()[:60]!r} must read COLUMN=UNIT, e.g. "
                            "voltage=mV")
        if name in out:
            raise UnitError(f"{flag} gives the unit of {name!r} twice")
        out[name] = unit
    return out


def _display(path) -> str:
    return os.fspath(path)


def read_table(path, schema: Schema, *, units: str | Mapping | None = None,
               group: str | None = None, flag: str = "--units") -> Table:
    """Read ``path`` (CSV, HDF5 or npy) into the columns of ``schema``, in SI units.

    Parameters
    ----------
    path : path-like
    schema : Schema
    units : str or mapping, optional
        Units of bare-named columns, ``"voltage=mV,base_position=nm"``; a
        name the schema does not read, or the file does not hold, is refused.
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
    if fmt == "hdf5":
        raw, raw_units, attrs = _read_hdf5(p, group, shown)
    elif fmt == "npy":
        raw, raw_units, attrs = _read_npy(p, shown)
    else:
        if group is not None:
            raise InputError(f"{shown}: a CSV file has no groups")
        raw, raw_units, attrs = _read_csv(p, schema, shown)
    return _assemble(raw, raw_units, attrs, schema, given, shown, flag)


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


def _read_csv(p: Path, schema: Schema, shown: str):
    text = _read_text(p, shown)
    lines = text.splitlines()
    body = [(i, ln) for i, ln in enumerate(lines, start=1)
            if ln.strip() and not ln.lstrip().startswith("#")]
    if not body:
        raise InputError(f"{shown} holds no header row and no data")
    header_line = body[0][1]
    if ";" in header_line and "," not in header_line:
        raise InputError(f"{shown}: the header is separated by ';'; the project reads "
                         "comma-separated files")
    header = [h.strip() for h in next(csv.reader([header_line]))]
    if any(h == "" for h in header):
        raise InputError(f"{shown}: the header has an empty column name: {header_line[:80]!r}")
    if len(set(header)) != len(header):
        dup = sorted({h for h in header if header.count(h) > 1})
        raise InputError(f"{shown}: duplicate column name(s) {dup} in the header")
    rows = [ln for _, ln in body[1:]]
    line_of = [i for i, _ in body[1:]]
    names, hunits = _header_names(header, schema, shown)
    wanted = [j for j, n in enumerate(names) if n is not None]
    labels = {j for j in wanted if schema.column(names[j]).unit is None}
    raw: dict[str, np.ndarray] = {}
    if rows:
        numeric = [j for j in wanted if j not in labels]
        cells = None
        try:
            arr = np.loadtxt(io.StringIO("\n".join(rows)), delimiter=",", dtype=float,
                             usecols=numeric, ndmin=2, comments=None, encoding=None) \
                if numeric else np.zeros((len(rows), 0))
            if arr.shape[0] != len(rows):
                raise ValueError("row count")
            _check_widths(rows, len(header))
            for k, j in enumerate(numeric):
                raw[header[j]] = arr[:, k]
        except ValueError:
            cells = _parse_rows(rows, header, numeric, line_of, shown)
            for j in numeric:
                raw[header[j]] = cells[j]
        if labels:
            table = list(csv.reader(rows))
            for r, row in enumerate(table):
                if len(row) != len(header):
                    raise InputError(f"{shown}: {_rows([r])} has {len(row)} cells, the header "
                                     f"has {len(header)}")
            for j in labels:
                raw[header[j]] = np.array([row[j].strip() for row in table], dtype=str)
    else:
        for j in wanted:
            raw[header[j]] = np.zeros(0)
    attrs = {"header": header, "csv_names": names, "header_units": hunits}
    return raw, None, attrs


def _check_widths(rows: list[str], width: int) -> None:
    """ValueError when a row has another number of cells than the header."""
    if any('"' in r for r in rows):
        bad = any(len(r) != width for r in csv.reader(rows))
    else:
        bad = any(r.count(",") != width - 1 for r in rows)
    if bad:
        raise ValueError("width")


def _parse_rows(rows, header, numeric, line_of, shown):
    """The careful row-by-row parse, which names the first bad cell."""
    out = {j: np.empty(len(rows)) for j in numeric}
    for r, row in enumerate(csv.reader(rows)):
        if len(row) != len(header):
            raise InputError(f"{shown}: {_rows([r])} (line {line_of[r]}) has {len(row)} cells, "
                             f"the header has {len(header)}")
        for j in numeric:
            cell = row[j].strip()
            if cell == "" or cell.lower() in ("nan", "na", "n/a"):
                out[j][r] = math.nan
                continue
            try:
                v = float(cell)
            except ValueError:
                raise InputError(f"{shown}: {_rows([r])}, column {header[j]!r} holds "
                                 f"{cell[:40]!r}, which is not a number") from None
            out[j][r] = v
    return out


def _header_names(header, schema: Schema, shown: str):
    """Map each header cell to a schema column name (or None), with its unit."""
    suffixed = {key(c.name, c.unit): c for c in schema.columns if c.unit}
    names: list[str | None] = []
    units: dict[str, str] = {}
    for h in header:
        if h in schema.names:
            names.append(h)
            continue
        if h in suffixed:
            c = suffixed[h]
            names.append(c.name)
            units[c.name] = c.unit
            continue
        m = _HEADER.match(h)
        if m and m.group(2) is not None and m.group(1) in schema.names:
            names.append(m.group(1))
            units[m.group(1)] = m.group(2).strip()
            continue
        names.append(None)
    found = [n for n in names if n is not None]
    dup = sorted({n for n in found if found.count(n) > 1})
    if dup:
        raise InputError(f"{shown}: column(s) {dup} appear more than once (under different "
                         "headers)")
    return names, units


def _read_hdf5(p: Path, group, shown: str):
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
        raw, units = {}, {}
        for name, ds in node.items():
            if not isinstance(ds, h5py.Dataset) or ds.ndim != 1:
                continue
            if ds.dtype.kind in "fiu":
                raw[name] = np.asarray(ds[...], dtype=float)
            elif ds.dtype.kind in "SOU":
                raw[name] = np.asarray(ds.asstr()[...] if ds.dtype.kind != "U" else ds[...],
                                       dtype=str)
            else:
                continue
            unit = ds.attrs.get("unit")
            if unit is not None:
                units[name] = unit.decode() if isinstance(unit, bytes) else str(unit)
        attrs = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in node.attrs.items()}
    return raw, units, attrs


def _read_npy(p: Path, shown: str):
    from .outputs import sidecar_path
    try:
        arr = np.load(p, mmap_mode="r", allow_pickle=False)
    except (ValueError, OSError) as exc:
        raise InputError(f"{shown}: not a readable .npy file ({exc})") from None
    if arr.dtype.names is None or arr.ndim != 1:
        raise InputError(f"{shown}: the .npy file must hold a 1-D structured array with one "
                         "field per column (as `simulate --out x.npy` writes)")
    meta = {}
    side = sidecar_path(p)
    legacy = p.with_suffix(".json")
    for cand in (side, legacy):
        if cand.is_file():
            try:
                meta = json.loads(cand.read_text(encoding="utf-8"))
            except (OSError, ValueError) as exc:
                raise InputError(f"{cand}: the sidecar is not valid JSON ({exc})") from None
            break
    raw = {n: np.asarray(arr[n], dtype=float) for n in arr.dtype.names
           if arr.dtype[n].kind in "fiu"}
    units = {}
    names_meta = meta.get("outputs") or meta.get("columns") or []
    for n, u in zip(names_meta, meta.get("units", [])):
        units[n] = u
    attrs = {k: v for k, v in meta.items() if k in ("dt", "t0", "model", "n_samples")}
    return raw, units, attrs


def _assemble(raw, file_units, attrs, schema: Schema, given, shown, flag) -> Table:
    csv_names = attrs.pop("csv_names", None)
    header_units = attrs.pop("header_units", {})
    # raw is keyed by the header (CSV) or dataset name; map to schema names
    by_name: dict[str, np.ndarray] = {}
    units_in: dict[str, str] = {}
    if csv_names is not None:
        header = attrs["header"]
        for h, n in zip(header, csv_names):
            if n is not None and h in raw:
                by_name[n] = raw[h]
        units_in = dict(header_units)
        attrs["other_columns"] = [h for h, n in zip(header, csv_names) if n is None]
    else:
        for name in schema.names:
            c = schema.column(name)
            if name in raw:
                by_name[name] = raw[name]
                if file_units and name in file_units:
                    units_in[name] = file_units[name]
            elif c.unit and key(name, c.unit) in raw:
                by_name[name] = raw[key(name, c.unit)]
                units_in[name] = c.unit
        attrs["other_columns"] = [n for n in raw if n not in by_name]
        if "time" in schema.names and "time" not in by_name and "dt" in attrs and by_name:
            n = len(next(iter(by_name.values())))
            by_name["time"] = float(attrs.get("t0", 0.0)) + float(attrs["dt"]) * np.arange(n)
            units_in["time"] = "s"
    have = list(attrs.get("header") or list(raw))
    missing = [c.name for c in schema.columns if c.required and c.name not in by_name]
    if missing:
        raise InputError(f"{shown}: missing column(s) {', '.join(missing)}; the file has "
                         f"{', '.join(map(str, have)) or 'none'} (needed: {schema.describe()})")
    for group_ in schema.one_of:
        if not any(g in by_name for g in group_):
            raise InputError(f"{shown}: needs one of the columns {', '.join(group_)}; the file "
                             f"has {', '.join(map(str, have))}")
    for name in given:
        if name not in by_name:
            raise InputError(f"{flag} names the column {name!r}, which {shown} does not have "
                             f"(it has {', '.join(map(str, have))})")
        if name in units_in and (csv_names is not None or name in header_units):
            raise InputError(f"{shown}: the unit of column {name!r} is given both in the file "
                             f"({units_in[name]!r}) and by {flag} ({given[name]!r})")
    from ..units import unit_factor
    out: dict[str, np.ndarray] = {}
    units: dict[str, str] = {}
    for name, values in by_name.items():
        c = schema.column(name)
        if c.unit is None:
            out[name] = values
            continue
        if values.dtype.kind not in "fiu":
            raise InputError(f"{shown}: column {name!r} holds text, not numbers")
        unit = given.get(name, units_in.get(name))
        values = np.asarray(values, dtype=float)
        if unit is not None and unit != c.unit:
            try:
                factor = unit_factor(unit, c.unit, where=f"{shown}: column {name!r}")
            except UnitError as exc:
                raise InputError(str(exc)) from None
            values = values * factor
        out[name] = values
        units[name] = c.unit
    n = len(next(iter(out.values()))) if out else 0
    if n < schema.min_rows:
        raise InputError(f"{shown}: has {n} data row{'s' if n != 1 else ''}; {schema.name} "
                         f"files need at least {schema.min_rows}")
    return Table(columns=out, units=units, source=shown, attrs=attrs)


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


def suffix_of(unit: str | None) -> str:  # re-exported for writers that build keys
    return unit_suffix(unit)
