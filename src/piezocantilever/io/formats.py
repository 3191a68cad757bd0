"""The formats a table is read from: CSV, HDF5 and npy, each read into the
columns a schema names, as the file holds them (:class:`RawColumns`);
:func:`piezocantilever.io.tables.read_table` then checks them and converts
them to SI units. The rules of each format are in that module's docstring.
"""

from __future__ import annotations

import contextlib
import csv
import json
import math
import os
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError
from .naming import key, sidecar_path

__all__ = ["FORMATS", "RawColumns", "FallbackColumns", "check_readable", "read_csv_columns",
           "read_hdf5_columns", "read_npy_columns", "data_rows", "MAX_INPUT_BYTES"]

#: the formats a table is read from, by file suffix (another suffix is read as CSV)
FORMATS = {".csv": "csv", ".txt": "csv", ".h5": "hdf5", ".hdf5": "hdf5", ".npy": "npy"}
MAX_INPUT_BYTES = 2 * 2 ** 30  # a CSV larger than this is refused (use .h5 or .npy)
_HEADER = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_]*)\s*(?:\[(.*)\])?\s*$")
_BRACKET = re.compile(r"\s*\[[^\[\]]*\]\s*$")  # a header's trailing "[unit]"


def data_rows(idx, limit: int = 10) -> str:
    """0-based row indices named as a spreadsheet counts the rows under its
    header: ``data rows 3, 7, 9`` (and how many in all beyond ``limit``)."""
    idx = np.asarray(idx, dtype=int)
    word = "data row" if idx.size == 1 else "data rows"
    s = ", ".join(str(int(i) + 1) for i in idx[:limit])
    return f"{word} {s}" + (f" ... ({idx.size} in all)" if idx.size > limit else "")


@dataclass
class RawColumns:
    """Columns as a file holds them, keyed by the schema's names."""

    columns: dict
    units: dict  # the unit the file states for a column (header, attribute or sidecar)
    stated: set  # the columns whose unit the header states (a --units for them conflicts)
    have: list  # the file's columns as written, for messages
    attrs: dict
    other: list


def check_readable(p: Path) -> None:
    shown = os.fspath(p)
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


def read_csv_columns(p: Path, group, schema, mapping: dict, shown: str) -> RawColumns:
    if group is not None:
        raise InputError(f"{shown}: a CSV file has no groups")
    header_line, rows, line_of = _csv_lines(_read_text(p, shown), shown)
    header = _csv_header(header_line, shown)
    names, hunits, stated = _header_names(header, schema, mapping, shown)
    wanted = [j for j, n in enumerate(names) if n is not None]
    labels = [j for j in wanted if schema.column(names[j]).unit is None]
    numeric = [j for j in wanted if j not in labels]
    cells = None
    if rows and not labels and '"' not in rows[0]:
        with contextlib.suppress(ValueError, ImportError):  # else the careful parse
            cells = _fast_numbers(rows, len(header), numeric)
    if cells is None:
        cells = _parse_rows(rows, header, numeric, labels, line_of, shown)
    return RawColumns(columns={names[j]: cells[j] for j in wanted}, units=hunits, stated=stated,
                      have=header, attrs={"header": header},
                      other=[h for h, n in zip(header, names) if n is None])


def _fast_numbers(rows: list[str], width: int, numeric: list[int]) -> dict:
    """All cells of rows of plain numbers, parsed at once by pandas' C parser (the
    same doubles, round trip); ValueError (or ImportError) for anything else."""
    import io

    import pandas as pd
    body = "\n".join(rows)
    if body.count(",") != (width - 1) * len(rows):
        raise ValueError("width")  # with this total, no row has fewer cells than the header
    # pandas 3 parses round trip by default and deprecates the option
    exact = {} if int(pd.__version__.split(".")[0]) >= 3 else {"float_precision": "round_trip"}
    arr = pd.read_csv(io.StringIO(body), header=None, dtype=float, na_filter=False,
                      engine="c", **exact).to_numpy()
    if arr.shape != (len(rows), width):
        raise ValueError("shape")
    return {j: np.ascontiguousarray(arr[:, j]) for j in numeric}


def _parse_rows(rows, header, numeric, labels, line_of, shown) -> dict:
    """The careful row-by-row parse, which names the first bad cell."""
    out = {j: np.empty(len(rows)) for j in numeric}
    text = {j: [] for j in labels}
    for r, row in enumerate(csv.reader(rows)):
        if len(row) != len(header):
            line = f" (line {line_of[r]})" if line_of is not None else ""
            raise InputError(f"{shown}: {data_rows([r])}{line} has {len(row)} cells, the header "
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
        raise InputError(f"{shown}: {data_rows([r])}, column {name!r} holds {cell[:40]!r}, which "
                         "is not a number") from None


class FallbackColumns(dict):
    """A column mapping NAME -> HEADER that applies where the file has the
    header and is passed over where it has not (a config's ``[columns]``
    table, which describes a lab's files in general); a plain mapping or
    spec names headers the file must have."""


def _header_names(header, schema, mapping: dict, shown: str):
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
    if missing and not isinstance(mapping, FallbackColumns):
        raise InputError(f"{shown}: --columns names {', '.join(missing)}, but the header "
                         f"has no such column (it has {', '.join(header)})")
    found = [n for n in names if n is not None]
    dup = sorted({n for n in found if found.count(n) > 1})
    if dup:
        raise InputError(f"{shown}: column(s) {dup} appear more than once (under different "
                         "headers)")
    return names, units, stated


def _header_name(h: str, schema, by_header: dict):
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


def _own_name(h: str, schema):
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


def _suffixed(schema) -> dict:
    return {key(c.name, c.unit): c for c in schema.columns if c.unit}


# -- HDF5 and npy ----------------------------------------------------------------
def _dataset_names(names, schema, mapping: dict) -> dict:
    """File column -> (schema name, unit stated by the name or None), as a CSV
    header cell is named (:func:`_header_name`)."""
    by_header = {h: (n, u) for n, (h, u) in mapping.items()}
    return {h: (n, u) for h in names for n, u, _ in [_header_name(h, schema, by_header)]
            if n is not None}


def _raw(chosen: dict, read, have: list, attrs: dict) -> RawColumns:
    """The columns ``chosen`` (file column -> (schema name, unit or None)) of an
    HDF5 or npy file, ``read(file column)`` giving (values or None to skip, the
    unit the file states or None)."""
    columns, units = {}, {}
    for fname, (name, unit) in chosen.items():
        values, file_unit = read(fname)
        if values is None:
            continue
        columns[name] = values
        if (unit or file_unit) is not None:
            units[name] = unit or file_unit
    return RawColumns(columns=columns, units=units, stated=set(), have=list(have), attrs=attrs,
                      other=[k for k in have if k not in chosen])


def read_hdf5_columns(p: Path, group, schema, mapping: dict, shown: str) -> RawColumns:
    import h5py
    try:
        f = h5py.File(p, "r")
    except OSError as exc:
        raise InputError(f"{shown}: not a readable HDF5 file ({exc})") from None
    try:
        with f:
            if group is not None and (group not in f or not isinstance(f[group], h5py.Group)):
                raise InputError(f"{shown}: the file has no group {group!r}")
            node = f if group is None else f[group]
            datasets = {k: v for k, v in node.items()
                        if isinstance(v, h5py.Dataset) and v.ndim == 1}
            attrs = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in node.attrs.items()}
            return _raw(_dataset_names(datasets, schema, mapping),
                        lambda k: _dataset(datasets[k], shown, k), list(datasets), attrs)
    except OSError as exc:  # a damaged header, attribute or link: h5py names no file
        raise InputError(f"{shown}: the HDF5 file is damaged ({exc})") from None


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


def read_npy_columns(p: Path, group, schema, mapping: dict, shown: str) -> RawColumns:
    try:
        arr = np.load(p, mmap_mode="r", allow_pickle=False)
    except (ValueError, OSError) as exc:
        raise InputError(f"{shown}: not a readable .npy file ({exc})") from None
    if arr.dtype.names is None or arr.ndim != 1:
        raise InputError(f"{shown}: the .npy file must hold a 1-D structured array with one "
                         "field per column (as `simulate --out x.npy` writes)")
    meta = {}
    for cand in (sidecar_path(p), p.with_suffix(".json")):
        if cand.is_file():
            try:
                meta = json.loads(cand.read_text(encoding="utf-8"))
            except (OSError, ValueError) as exc:
                raise InputError(f"{cand}: the sidecar is not valid JSON ({exc})") from None
            break
    file_units = dict(zip(meta.get("outputs") or meta.get("columns") or [],
                          meta.get("units", [])))
    fields = [n for n in arr.dtype.names if arr.dtype[n].kind in "fiu"]
    attrs = {k: v for k, v in meta.items() if k in ("dt", "t0", "model", "n_samples")}
    return _raw(_dataset_names(fields, schema, mapping),
                lambda k: (np.asarray(arr[k], dtype=float), file_units.get(k)),
                list(arr.dtype.names), attrs)
