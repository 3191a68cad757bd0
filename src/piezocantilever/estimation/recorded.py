"""Force recovery from recorded data: reading and checking a record.

A record is read by :func:`piezocantilever.io.read_table` with the schema
:data:`RECORDING` (CSV, HDF5 or npy; SI units unless the header or ``units``
says otherwise): ``time`` [s], ``voltage`` [V], ``base_position`` [m] or
``base_acceleration`` [m/s^2] (none: a fixed base), and optionally ``force``
[N], the true force of a simulated record; other columns are ignored, so the
output of ``piezocantilever simulate`` is a valid input. The time must be
uniform to 0.1 % (:func:`piezocantilever.io.check_uniform_time`). A voltage may
be missing (NaN or empty: the ``kalman`` method skips its measurement update);
a base value may not. Every refusal is one line naming the file, the data row
(1-based below the header), the column and the rule.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..io import Column, Schema, check_uniform_time, read_table
from .base import estimate_force, estimator_class, listed_rows

__all__ = ["Recording", "RECORDING", "BASE_COLUMNS", "read_recording", "estimate_from_file"]

RECORDING = Schema("recording", (
    Column("time", "s"), Column("voltage", "V"),
    Column("base_position", "m", required=False),
    Column("base_acceleration", "m/s^2", required=False),
    Column("force", "N", required=False, description="the true tip force of a simulated "
                                                     "record, for the figure")))
# base_column choice -> column of RECORDING
BASE_COLUMNS = {"position": "base_position", "acceleration": "base_acceleration"}


@dataclass(frozen=True)
class Recording:
    """A checked record, in SI units; arrays of shape (n_time,)."""

    t: np.ndarray  # time [s]
    voltage: np.ndarray  # V_o [V]
    base: np.ndarray  # base position [m] or acceleration [m/s^2]; zeros: a fixed base
    base_input: str  # "position" or "acceleration"
    base_column: str | None  # the column the base came from
    dt: float  # sample time [s]
    nan_rows: np.ndarray  # data rows (1-based) where the voltage is missing (NaN or empty)
    force: np.ndarray | None = None  # the true tip force [N] of a simulated record
    source: str = ""  # the file, for messages


def read_recording(path, *, units: str | dict | None = None,
                   base_column: str = "auto", columns=None) -> Recording:
    """Read and check a ``.csv``, ``.h5``/``.hdf5`` or ``.npy`` record (module
    docstring); ``units`` and ``columns`` as for :func:`piezocantilever.io.read_table`.

    ``base_column``: ``"auto"`` takes ``base_acceleration`` when present (it is
    what drove a simulated model, exactly), else ``base_position``, else a fixed
    base; or ``"position"``, ``"acceleration"``, ``"none"``.
    """
    if base_column not in ("auto", "none", *BASE_COLUMNS):
        raise InputError(f"base_column = {base_column!r} must be auto, position, acceleration "
                         "or none")
    table = read_table(path, RECORDING, units=units, columns=columns)
    dt = check_uniform_time(table["time"], source=table.source)
    if base_column == "auto":
        col = next((c for c in ("base_acceleration", "base_position") if c in table), None)
    elif base_column == "none":
        col = None
    else:
        col = BASE_COLUMNS[base_column]
        if col not in table:
            have = ", ".join(table.attrs.get("header") or table.columns)
            raise InputError(f"{table.source}: --base-column {base_column} needs the column "
                             f"{col}; the file has {have}")
    v = table["voltage"]
    if not np.isfinite(v).any():
        raise InputError(f"{table.source}: every voltage is NaN or empty; there is nothing "
                         "to estimate from")
    if np.isinf(v).any():
        raise InputError(f"{table.source}: {table.rows(np.isinf(v))}, column 'voltage': "
                         "an infinite voltage")
    b = np.zeros_like(v) if col is None else table[col]
    bad_b = np.flatnonzero(~np.isfinite(b))
    if bad_b.size:
        raise InputError(f"{table.source}: {table.rows(bad_b)}, column {col!r}: the base is "
                         "NaN or empty; only voltages may be missing")
    return Recording(t=table["time"], voltage=v, base=b,
                     base_input="acceleration" if col == "base_acceleration" else "position",
                     base_column=col, dt=dt, nan_rows=np.flatnonzero(np.isnan(v)) + 1,
                     force=table.get("force"), source=table.source)


def estimate_from_file(path, sensor, *, method: str, units=None, base_column: str = "auto",
                       **options):
    """Read a record and estimate its force; returns (Recording, EstimationResult).

    Missing voltages: the ``kalman`` method skips their measurement update;
    the others refuse, naming the rows. ``options`` go to the estimator
    (:func:`~piezocantilever.estimation.make_estimator`).
    """
    rec = read_recording(path, units=units, base_column=base_column)
    if rec.nan_rows.size and not estimator_class(method).skips_missing_voltage:
        raise InputError(f"{rec.source}: data rows {listed_rows(rec.nan_rows)} hold no "
                         f"voltage; method {method!r} cannot skip them (use --method kalman, "
                         "or clean the file)")
    res = estimate_force(method, sensor, t=rec.t, voltage=rec.voltage, base=rec.base,
                         base_input=rec.base_input, **options)
    return rec, res
