"""Force-curve files read into :class:`RawCurve` records, columns in SI
(docs/theory.md section 13); :mod:`piezocantilever.characterization.records`
turns them into force curves.

Files are read by the project's table reader
(:func:`piezocantilever.io.read_table`: CSV, HDF5 with one group per curve
for many curves, ``.npy`` with its sidecar) and, with the optional
``afmformats`` package, the AFM force-curve formats it reads (force,
measured height, segment and spring constant).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..io import Column, Schema, read_groups, read_table

__all__ = ["RawCurve", "read_curves", "SCHEMA", "CURVE_SUFFIXES", "AFM_SUFFIXES"]

SCHEMA = Schema("force-curve", (
    Column("time", "s", required=False, description="sample instants"),
    Column("voltage", "V", required=False, description="bridge voltage (voltage route)"),
    Column("force", "N", required=False, description="tip force (force route)"),
    Column("base_position", "m", required=False, description="stage position"),
    Column("deflection", "m", required=False, description="measured tip deflection"),
    Column("segment", None, required=False, description="approach, dwell or retract"),
    Column("voltage_measured", "V", required=False, description="loop record"),
    Column("base_measured", "m", required=False, description="loop record"),
    Column("position_x", "m", required=False, description="grid position x (constant)"),
    Column("position_y", "m", required=False, description="grid position y (constant)"),
), one_of=(("voltage", "force", "voltage_measured"), ("base_position", "base_measured")))
CURVE_SUFFIXES = (".csv", ".h5", ".hdf5", ".npy")
# formats afmformats reads (it names them itself; a folder scan takes these)
AFM_SUFFIXES = (".jpk-force", ".jpk-force-map", ".jpk-qi-data", ".jpk-qi-series", ".ibw",
                ".tab")


@dataclass(frozen=True)
class RawCurve:
    """The columns of one curve as read, SI floats (``segment``: labels).

    Attributes
    ----------
    source : str
        File name, with ``:group`` for one curve of many.
    columns : dict of str -> ndarray, shape (n_rows,)
    attrs : dict
        ``spring_constant`` [N/m], ``position`` (x, y) [m], ``grid_index``.
    """

    source: str
    columns: dict
    attrs: dict = field(default_factory=dict)


def _raw_from_table(table, source: str) -> RawCurve:
    attrs = {}
    a = table.attrs
    for key in ("spring_constant", "spring constant"):
        if key in a:
            attrs["spring_constant"] = float(a[key])
    if "position_x" in a and "position_y" in a:
        attrs["position"] = (float(a["position_x"]), float(a["position_y"]))
    cols = dict(table.columns)
    pos = _position_columns(cols, source)
    if pos is not None:
        attrs["position"] = pos
    return RawCurve(source=source, columns=cols, attrs=attrs)


def _position_columns(cols: dict, source: str) -> tuple | None:
    """The grid position of a record given as two constant columns
    ``position_x_m``, ``position_y_m`` (removed from ``cols``)."""
    if "position_x" not in cols and "position_y" not in cols:
        return None
    if "position_x" not in cols or "position_y" not in cols:
        raise InputError(f"{source}: a grid position needs both columns position_x_m and "
                         "position_y_m; the record has one of them")
    xy = []
    for name in ("position_x", "position_y"):
        v = cols.pop(name)
        if v.size and not (np.all(np.isfinite(v)) and np.all(v == v[0])):
            raise InputError(f"{source}: column {name!r} must hold one grid position, the same "
                             f"finite value on every row (a record is taken at one point)")
        xy.append(float(v[0]) if v.size else math.nan)
    return tuple(xy)


def _read_afm(path: Path) -> list[RawCurve]:
    from .afm import read_afm
    return [RawCurve(source=src, columns=cols, attrs=attrs)
            for src, cols, attrs in read_afm(path)]


def read_curves(path, *, units=None, columns=None) -> list[RawCurve]:
    """Every curve in one file (module docstring), columns in SI.

    Parameters
    ----------
    path : path-like
    units : str or dict, optional
        Units of columns whose header does not carry one,
        ``"voltage=mV,base_position=nm"``.
    columns : str or dict, optional
        Which header holds which column, with its unit if the header has
        none: ``"time=t,base_position=z [nm],voltage=deflection signal [mV]"``
        (:func:`piezocantilever.io.parse_columns_option`).
    """
    p = Path(path)
    if not p.is_file():
        raise InputError(f"data file {str(p)!r} does not exist")
    suffix = p.suffix.lower()
    if suffix in AFM_SUFFIXES or suffix == ".zip":
        return _read_afm(p)
    if suffix == ".txt":
        return _read_text_record(p, units, columns)
    if suffix not in CURVE_SUFFIXES:
        raise InputError(f"{p.name}: unknown record type {suffix!r}; expected "
                         f"{list(CURVE_SUFFIXES)} or an AFM format afmformats reads")
    groups = read_groups(p)
    if groups:
        return [_raw_from_table(read_table(p, SCHEMA, units=units, columns=columns, group=g),
                                f"{p.name}:{g}") for g in groups]
    return [_raw_from_table(read_table(p, SCHEMA, units=units, columns=columns), p.name)]


def _read_text_record(p: Path, units, columns) -> list[RawCurve]:
    """A ``.txt`` record: comma-separated columns, else an AFM text export
    that afmformats reads; refused with the first reader's reason."""
    try:
        return [_raw_from_table(read_table(p, SCHEMA, units=units, columns=columns), p.name)]
    except InputError as first:
        try:
            return _read_afm(p)
        except InputError:
            raise InputError(f"{first} (nor is it an AFM text export that afmformats "
                             "reads)") from None
