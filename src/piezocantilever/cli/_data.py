"""The data files the commands read, each through :func:`piezocantilever.io.read_table`
with a schema, so the file one command writes is the input of the next:
a recording (``simulate --out``; ``estimate-force --data``), a signal
(``simulate --force FILE:COLUMN``) or a trajectory (``loop --trajectory``,
``characterize --protocol``). Each takes ``--columns``
(:func:`add_columns_argument`; docs/data-columns.md).
"""

from __future__ import annotations

import os

from ..errors import InputError
from ..io import (Column, FallbackColumns, Schema, read_table, sidecar_path, split_columns,
                  stream_format)
from ..limits import check_memory


_BYTES_PER_VALUE = 8 * 6  # an input column as read, checked and estimated from (bytes)


def add_columns_argument(p) -> None:
    """``--columns NAME=HEADER,...``: which file column holds which record column."""
    p.add_argument("--columns", default=None, metavar="NAME=HEADER,...",
                   help="which file column holds which record column, with its unit where "
                        "the header has none: e.g. \"time=t [ms],base_position=z [nm],"
                        "voltage=deflection signal [mV]\", or a TOML file with a [columns] "
                        "table (default: the config's [columns] table; docs/data-columns.md)")


def file_columns(args, schemas) -> list[dict]:
    """The column mapping of each file a run reads (``schemas``, one per file):
    ``--columns`` split over them (:func:`piezocantilever.io.split_columns`),
    else the config's ``[columns]`` table (:class:`~piezocantilever.io.FallbackColumns`)."""
    if args.columns is not None:
        return split_columns(args.columns, schemas)
    from .common import load_description
    table = load_description(args).columns if getattr(args, "config", None) is not None else {}
    return [FallbackColumns({n: h for n, h in table.items() if n in s.names}) for s in schemas]


def data_inputs(*paths) -> list:
    """The files a run reads for ``paths``: each, and the sidecar of an ``.npy``."""
    return [q for p in paths if p is not None
            for q in ((p, sidecar_path(p)) if str(p).lower().endswith(".npy") else (p,))]


def _check_size(path, flag: str) -> None:
    try:
        size = os.stat(path).st_size
    except OSError:
        return  # read_table names what is wrong
    binary = stream_format(path) is not None
    check_memory(size / 8 * _BYTES_PER_VALUE if binary else size * 2, what=f"reading {path}",
                 flag=flag)


def read_recording(path, *, units=None, base_column: str = "auto", flag: str = "--data",
                   columns=None):
    """A recording file as (:class:`piezocantilever.estimation.recorded.Recording`,
    its true force [N] (n_time,) of a simulated record or None), after the memory check."""
    from ..estimation.recorded import read_recording as read
    _check_size(path, flag)
    rec = read(path, units=units, base_column=base_column, columns=columns)
    return rec, rec.force


def signal_schema(spec: str, *, unit: str, flag: str) -> Schema:
    """The columns of a ``FILE:COLUMN`` signal: time [s] and COLUMN [``unit``]."""
    column = spec.rpartition(":")[2].strip()
    if not column.isidentifier() or column == "time":
        raise InputError(f"{flag} {spec[:80]!r}: name the column after the file, e.g. "
                         "run.csv:force")
    return Schema(f"{flag} signal", (Column("time", "s"), Column(column, unit)))


def read_signal(spec: str, *, unit: str, flag: str, columns=None):
    """(time, values) of ``FILE:COLUMN`` in SI units (``unit`` is the column's)."""
    schema = signal_schema(spec, unit=unit, flag=flag)
    path, column = spec.rpartition(":")[0], schema.names[1]
    _check_size(path, flag)
    table = read_table(path, schema, columns=columns)
    table.check_finite(["time", column])
    return table.increasing("time"), table[column]


def read_trajectory(path, *, columns=None):
    """A :class:`piezocantilever.control.TabulatedTrajectory` from a table
    (:func:`piezocantilever.control.read_trajectory`)."""
    from ..control.trajectory import read_trajectory as read
    return read(path, columns=columns)


def trajectory_columns(args, path) -> dict | None:
    """The column mapping of a trajectory file (:func:`file_columns`), or None for
    a signal spec (``path`` None), which refuses ``--columns``."""
    from ..control.trajectory import TRAJECTORY
    maps = file_columns(args, [TRAJECTORY] if path is not None else [])
    return maps[0] if path is not None else None
