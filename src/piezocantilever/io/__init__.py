"""The single input/output layer: every file the project reads or writes goes
through here.

- :mod:`.tables`: :func:`read_table` (CSV, HDF5, npy with a schema and
  units; ``--columns`` by :func:`parse_columns_option`),
  :func:`check_uniform_time`, :func:`write_csv` (pandas-readable);
- :mod:`.formats`: each format's columns as the file holds them;
- :mod:`.outputs`: the output policy (:class:`Outputs`, transactions,
  :func:`atomic_write`);
- :mod:`.arrays`: long records streamed to HDF5 or npy;
- :mod:`.jsonio`: strict JSON with the version and configuration;
- :mod:`.naming`: the unit-suffix convention of CSV columns and JSON keys.
"""

from __future__ import annotations

from pathlib import Path
from typing import Mapping, Sequence

from .arrays import ArrayWriter, stream_format
from .jsonio import document, dumps, to_jsonable, version_info
from .naming import key, label_key, sidecar_path, snake_keys, unit_suffix
from .outputs import Outputs, Transaction, atomic_write, handle_termination
from .tables import (Column, FallbackColumns, Schema, Table, check_uniform_time,
                     parse_columns_option, parse_units_option, read_groups, read_table,
                     split_columns, to_frame)
from .tables import write_csv as _write_csv_file

__all__ = ["ArrayWriter", "Column", "FallbackColumns", "Outputs", "Schema", "Table",
           "Transaction", "atomic_write", "atomic_write_text", "check_uniform_time", "document",
           "dumps", "handle_termination", "key", "label_key", "parse_columns_option",
           "parse_units_option", "read_groups", "split_columns", "read_table", "sidecar_path",
           "snake_keys", "stream_format", "to_frame", "to_jsonable", "unit_suffix",
           "version_info", "write_csv", "write_json"]


def atomic_write_text(path, text: str) -> Path:
    """Write ``text`` to ``path`` under the output policy, atomically."""
    with atomic_write(path, "w") as fh:
        fh.write(text)
    return Path(path)


def write_json(path, obj) -> Path:
    """Strict, indented JSON (no NaN/Infinity) to ``path``, atomically."""
    return atomic_write_text(path, dumps(obj, indent=2) + "\n")


def write_csv(path, columns: Mapping[str, Sequence], units: Mapping[str, str] | None = None
              ) -> Path:
    """:func:`.tables.write_csv` to ``path`` atomically (outside a transaction)."""
    outs = Outputs()
    target = outs.file(path, flag="output")
    with outs.transaction() as tx:
        _write_csv_file(tx.path(target), columns, units)
    return Path(path)
