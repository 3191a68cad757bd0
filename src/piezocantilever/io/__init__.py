"""The single input/output layer: every file the project reads or writes goes
through here.

- :mod:`.tables`: :func:`read_table` (CSV, HDF5, npy with a schema and
  units), :func:`check_uniform_time`, :func:`write_csv` (pandas-readable);
- :mod:`.outputs`: the output policy (:class:`Outputs`, transactions,
  :func:`atomic_write`);
- :mod:`.arrays`: long records streamed to HDF5 or npy;
- :mod:`.jsonio`: strict JSON with the version and configuration;
- :mod:`.naming`: the unit-suffix convention of CSV columns and JSON keys.
"""

from __future__ import annotations

from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from ..errors import InputError
from .arrays import ArrayWriter, stream_format
from .jsonio import document, dumps, to_jsonable, version_info
from .naming import key, label_key, snake_keys, unit_suffix
from .outputs import Outputs, Transaction, atomic_write, handle_termination, sidecar_path
from .tables import (Column, Schema, Table, check_uniform_time, parse_units_option,
                     read_groups, read_table, to_frame)
from .tables import write_csv as _write_csv_file

__all__ = ["ArrayWriter", "Column", "Outputs", "Schema", "Table", "Transaction",
           "atomic_write", "atomic_write_text", "check_uniform_time", "document", "dumps",
           "handle_termination", "key", "label_key", "parse_units_option", "read_groups",
           "read_table", "sidecar_path", "snake_keys", "stream_format", "to_frame",
           "to_jsonable", "unit_suffix",
           "version_info", "write_csv", "write_json", "read_csv", "CSVError"]

CSVError = InputError  # the name estimation.recorded still uses; the same class


def atomic_write_text(path, text: str) -> Path:
    """Write ``text`` to ``path`` under the output policy, atomically."""
    with atomic_write(path, "w") as fh:
        fh.write(text)
    return Path(path)


def write_json(path, obj) -> Path:
    """Strict, indented JSON (no NaN/Infinity) to ``path``, atomically."""
    return atomic_write_text(path, dumps(obj, indent=2) + "\n")


def write_csv(path, columns: Mapping[str, Sequence], units: Mapping[str, str] | None = None,
              *, comments: Sequence[str] = ()) -> Path:
    """:func:`.tables.write_csv` to ``path`` atomically (outside a transaction).

    ``comments`` is accepted (for :mod:`piezocantilever.studies.characterize`,
    which still passes it) and not written: a CSV the project writes has no
    comment lines.
    """
    outs = Outputs()
    target = outs.file(path, flag="output")
    with outs.transaction() as tx:
        _write_csv_file(tx.path(target), columns, units)
    return Path(path)


def read_csv(path) -> dict[str, np.ndarray]:
    """Every column of a CSV by its header cell, as floats (no unit handling).

    The low-level reader :mod:`piezocantilever.estimation.recorded` still
    uses; new code reads through :func:`read_table` with a schema.
    """
    from .tables import _check_readable, _parse_rows, _read_text
    p = Path(path)
    _check_readable(p)
    text = _read_text(p, str(path))
    import csv
    body = [(i, ln) for i, ln in enumerate(text.splitlines(), start=1)
            if ln.strip() and not ln.lstrip().startswith("#")]
    if not body:
        raise InputError(f"CSV file {str(path)!r} is empty")
    header = [h.strip() for h in next(csv.reader([body[0][1]]))]
    if len(set(header)) != len(header):
        raise InputError(f"{path}: duplicate column names in header {header}")
    if len(body) < 2:
        raise InputError(f"{path}: has a header but no data rows")
    rows = [ln for _, ln in body[1:]]
    cells = _parse_rows(rows, header, list(range(len(header))), [i for i, _ in body[1:]],
                        str(path))
    return {h: cells[j] for j, h in enumerate(header)}
