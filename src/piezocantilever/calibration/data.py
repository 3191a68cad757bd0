"""Measured data for calibration, read through the project's table reader
(:func:`piezocantilever.io.read_table`) with one schema per kind of file
(CSV, ``.h5`` or ``.npy``; one row per point; other columns are ignored):

static (V_o against a reference force sensor, the paper's calibration)
    ``force`` [N], ``voltage`` [V] and optionally ``voltage_sigma`` [V], the
    standard deviation of each reading: :data:`STATIC`.
frf
    ``frequency`` [Hz] and either ``magnitude`` and ``phase`` [rad], or ``real``
    and ``imag`` (:func:`frf_schema`), of one of :data:`FRF_KINDS`: V_o per
    base acceleration S'' (``base-voltage`` [V s^2/m], ``frf --input
    base-acceleration --out``), the tip deflection relative to the base per
    S'' (``base-tip`` [s^2], two laser vibrometers), V_o per tip force
    (``force-voltage`` [V/N], plain ``frf --out``) or the tip deflection per
    tip force (``force-tip`` [m/N], ``frf --output tip-deflection``).
    ``kind="auto"`` takes the kind whose unit the column names carry.
thermal (the spectrum of V_o with no force and no excitation)
    ``frequency`` [Hz] and ``psd`` (one-sided) [V^2/Hz]: :data:`THERMAL`,
    what ``noise --out`` writes.

A header cell reads ``force`` (SI), ``force [nN]`` or ``force_n`` (the SI
suffix the project writes); ``units={"force": "nN"}`` (the CLI's ``--units
force=nN``) gives the unit of a bare name. Every refusal is a
:class:`CalibrationDataError` (an :class:`~piezocantilever.errors.InputError`)
naming the file, the data rows (1 = the first row below the header) and the
column.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass
from typing import Mapping

import numpy as np

from ..errors import InputError
from ..io import Column, Schema, key, read_table
from ..io.tables import data_rows as _rows

__all__ = ["CalibrationDataError", "StaticData", "FRFData", "ThermalData",
           "read_static", "read_frf", "read_thermal", "FRF_KINDS", "FRF_UNITS", "STATIC",
           "THERMAL", "frf_schema", "frf_columns"]

FRF_KINDS = ("base-voltage", "base-tip", "force-voltage", "force-tip")
# the unit of a response by kind: V_o or the relative tip deflection per base
# acceleration, or V_o per tip force (what plain ``frf --out`` writes)
FRF_UNITS = {"base-voltage": "V s^2/m", "base-tip": "s^2", "force-voltage": "V/N",
             "force-tip": "m/N"}

STATIC = Schema("static calibration", (
    Column("force", "N"), Column("voltage", "V"), Column("voltage_sigma", "V", required=False)))
THERMAL = Schema("thermal spectrum", (Column("frequency", "Hz"), Column("psd", "V^2/Hz")),
                 min_rows=3)


def frf_schema(kind: str) -> Schema:
    """The columns of a measured FRF of ``kind`` (:data:`FRF_KINDS`)."""
    _check_kind(kind)
    unit = FRF_UNITS[kind]
    return Schema(f"frequency response ({kind})", (
        Column("frequency", "Hz"),
        Column("real", unit, required=False), Column("imag", unit, required=False),
        Column("magnitude", unit, required=False), Column("phase", "rad", required=False)),
        one_of=(("real", "magnitude"),), min_rows=3)


class CalibrationDataError(InputError):
    """A calibration data file that cannot be used."""


def _check_kind(kind: str) -> None:
    if kind not in FRF_KINDS:
        raise CalibrationDataError(f"frf kind = {kind!r} must be one of {list(FRF_KINDS)}")


def _refuse(source: str, mask, rule: str) -> None:
    """Refuse the rows where ``mask`` holds, naming them and the ``rule``."""
    bad = np.flatnonzero(mask)
    if bad.size:
        raise CalibrationDataError(f"{source}: {_rows(bad)}{rule}")


def _pair(record, names: tuple, dtypes: tuple, what: str) -> tuple[np.ndarray, np.ndarray]:
    """The fields ``names`` of ``record`` (``what`` in messages) as 1-D arrays of
    one length, set in place."""
    a, b = (np.asarray(getattr(record, n), t) for n, t in zip(names, dtypes))
    if a.ndim != 1 or a.shape != b.shape:
        raise CalibrationDataError(f"{record.source}: {what} must be 1-D of the same length, "
                                   f"got {a.shape} and {b.shape}")
    for n, x in zip(names, (a, b)):
        object.__setattr__(record, n, x)
    return a, b


def _check_frequency(f: np.ndarray, source: str) -> None:
    if f.size < 3:
        raise CalibrationDataError(f"{source}: needs at least 3 frequencies, got {f.size}")
    _refuse(source, ~(f > 0), ", column 'frequency': frequencies must be > 0 Hz")
    d = np.flatnonzero(np.diff(f) <= 0)
    if d.size:
        k = int(d[0])
        raise CalibrationDataError(f"{source}: {_rows([k + 1])}, column 'frequency': "
                                   f"{float(f[k + 1])!r} Hz follows {float(f[k])!r} Hz; "
                                   "frequencies must increase strictly")


@contextlib.contextmanager
def _data_errors():
    """A refusal of the table reader, as a CalibrationDataError."""
    try:
        yield
    except InputError as exc:
        raise CalibrationDataError(str(exc)) from None


def _table(path, schema: Schema, units: Mapping[str, str] | None, columns=None, finite=()):
    """``path`` read with ``schema``, the columns ``finite`` checked; a refusal is a
    CalibrationDataError."""
    with _data_errors():
        table = read_table(path, schema, units=units, columns=columns)
        table.check_finite(list(finite))
    return table


@dataclass(frozen=True)
class StaticData:
    """Static V_o against a reference force; arrays of shape (n_points,)."""

    force: np.ndarray  # reference force [N]
    voltage: np.ndarray  # bridge output V_o [V]
    sigma: np.ndarray | None = None  # standard deviation of each V_o [V]
    source: str = "static data"

    def __post_init__(self) -> None:
        f, v = _pair(self, ("force", "voltage"), (float, float), "force and voltage")
        _refuse(self.source, ~(np.isfinite(f) & np.isfinite(v)),
                ", columns force and voltage: NaN or infinite")
        if np.unique(f).size < 2:
            raise CalibrationDataError(f"{self.source}: needs at least 2 distinct reference "
                                       "forces to determine a sensitivity")
        if self.sigma is not None:
            s = np.asarray(self.sigma, float)
            if s.shape != f.shape:
                raise CalibrationDataError(f"{self.source}: voltage_sigma has shape "
                                           f"{s.shape}, the force {f.shape}")
            _refuse(self.source, ~(s > 0) | ~np.isfinite(s),
                    ", column 'voltage_sigma': must be positive and finite")
            object.__setattr__(self, "sigma", s)


@dataclass(frozen=True)
class FRFData:
    """A measured frequency response per unit base acceleration, shape (n_freq,)."""

    freq: np.ndarray  # [Hz]
    response: np.ndarray  # complex; V/(m/s^2) or s^2 (see ``kind``)
    kind: str = "base-voltage"  # "base-voltage" or "base-tip"
    source: str = "frf data"

    def __post_init__(self) -> None:
        _check_kind(self.kind)
        f, g = _pair(self, ("freq", "response"), (float, complex),
                     "frequency and response")
        _check_frequency(f, self.source)
        _refuse(self.source, ~np.isfinite(g) | (np.abs(g) == 0),
                ": the response is zero or not finite")


@dataclass(frozen=True)
class ThermalData:
    """A measured one-sided PSD of V_o [V^2/Hz], shape (n_freq,)."""

    freq: np.ndarray  # [Hz]
    psd: np.ndarray  # [V^2/Hz]
    averages: int | None = None  # spectra averaged per point K (Welch), if known [-]
    source: str = "thermal data"

    def __post_init__(self) -> None:
        if self.averages is not None and (isinstance(self.averages, bool) or not isinstance(
                self.averages, (int, np.integer)) or self.averages < 1):
            raise CalibrationDataError(f"{self.source}: averages = {self.averages!r} must be "
                                       "an integer >= 1")
        f, s = _pair(self, ("freq", "psd"), (float, float), "frequency and psd")
        _check_frequency(f, self.source)
        _refuse(self.source, ~(s > 0) | ~np.isfinite(s),
                ", column 'psd': the PSD must be positive and finite")


def read_static(path, *, units: Mapping[str, str] | None = None,
                columns=None) -> StaticData:
    """Read a static calibration file (:data:`STATIC`: ``force``, ``voltage``[,
    ``voltage_sigma``]); ``units`` gives the units of bare-named columns,
    ``columns`` the file's columns of other names
    (:func:`piezocantilever.io.parse_columns_option`)."""
    table = _table(path, STATIC, units, columns, STATIC.names)
    return StaticData(force=table["force"], voltage=table["voltage"],
                      sigma=table.get("voltage_sigma"), source=table.source)


def frf_columns(kind: str) -> str:
    """The columns an FRF of ``kind`` is read from, as the project writes them."""
    u = FRF_UNITS[kind]
    return (f"{key('real', u)} and {key('imag', u)}, or {key('magnitude', u)} and phase_rad "
            f"({kind})")


def _auto_kind(path, units, columns=None):
    """The kind whose response unit the file's columns carry, and the table read."""
    errors = []
    for kind in FRF_KINDS:
        try:
            return kind, _table(path, frf_schema(kind), units, columns)
        except CalibrationDataError as exc:
            errors.append(str(exc))
    if not all("needs one of the columns" in e for e in errors):
        raise CalibrationDataError(next(e for e in errors if "needs one of the columns" not in e))
    found = errors[0].rpartition("the file has ")[2]
    raise CalibrationDataError(
        f"{path}: an FRF needs frequency_hz with " + "; or ".join(frf_columns(k) for k in
                                                                   FRF_KINDS)
        + f" (or the same names with units in brackets, 'real [V/N]'); the file has {found}")


def read_frf(path, *, kind: str = "auto",
             units: Mapping[str, str] | None = None, columns=None) -> FRFData:
    """Read a measured FRF (:func:`frf_schema`: ``frequency`` and ``magnitude,
    phase`` or ``real, imag``); ``kind`` "auto" (default) takes the kind whose
    unit the columns carry (module docstring)."""
    kind, table = _auto_kind(path, units, columns) if kind == "auto" else (
        kind, _table(path, frf_schema(kind), units, columns))
    need = ["frequency", "real", "imag"] if "real" in table else \
        ["frequency", "magnitude", "phase"]
    missing = [n for n in need if n not in table]
    if missing:
        raise CalibrationDataError(f"{table.source}: has the column {need[1]} but not "
                                   f"{', '.join(missing)}; a response is real and imag, or "
                                   "magnitude and phase")
    with _data_errors():
        table.check_finite(need)
    if "real" not in table and (table["magnitude"] < 0).any():
        raise CalibrationDataError(f"{table.source}: {table.rows(table['magnitude'] < 0)}, "
                                   "column 'magnitude': a magnitude is negative")
    g = table["real"] + 1j * table["imag"] if "real" in table else \
        table["magnitude"] * np.exp(1j * table["phase"])
    return FRFData(freq=table["frequency"], response=g, kind=kind, source=table.source)


def read_thermal(path, *, units: Mapping[str, str] | None = None,
                 averages: int | None = None, columns=None) -> ThermalData:
    """Read a thermal-noise PSD (:data:`THERMAL`: ``frequency``, ``psd``);
    ``averages`` is the number of spectra averaged into each point, if known."""
    table = _table(path, THERMAL, units, columns, THERMAL.names)
    return ThermalData(freq=table["frequency"], psd=table["psd"], averages=averages,
                       source=table.source)
