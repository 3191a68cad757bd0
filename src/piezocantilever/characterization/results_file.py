"""One row per curve: the batch table, and the results file streamed as a
batch runs (docs/theory.md sections 18.2 and 18.3).

A row holds a curve's id (``FILE:INDEX``, :mod:`.sources`), file and index,
status (``ok`` or ``failed: reason``), fitted values and their standard
deviations, quality score and flags, points fitted, grid position [m]
(NaN where the record has none), fit range [m] and ``input_hash``: enough
to draw the fitted law, not the points themselves
(:meth:`~piezocantilever.characterization.batch.BatchResult.identification`).
The results file is a CSV (``pandas.read_csv`` loads it), appended to and
synced (``SYNC_SECONDS``) by the rules of docs/theory.md section 18.3.
"""

from __future__ import annotations

import contextlib
import csv
import io
import math
import os
import time
from pathlib import Path

import numpy as np

from ..errors import InputError, OutputError
from ..io.naming import key, unit_suffix

__all__ = ["TEXT_COLUMNS", "row_of", "row_units", "ResultsWriter", "read_results",
           "column_kind"]

TEXT_COLUMNS = ("curve_id", "file", "source", "status", "flags", "input_hash")
_BEFORE = ("curve_id", "file", "curve_index", "source", "status")
_AFTER = ("quality_score", "flags", "n_points", "position_x", "position_y", "fit_range_lo",
          "fit_range_hi", "input_hash")
_AFTER_UNITS = {"position_x": "m", "position_y": "m", "fit_range_lo": "m", "fit_range_hi": "m"}
# units a value column may carry (the contact laws' parameters, baseline and contact)
_KNOWN_UNITS = ("N s/m", "N/m", "Pa", "N", "m")
SYNC_SECONDS = 1.0


def row_units(value_units: dict) -> dict:
    """Column -> SI unit of a row whose fitted values have ``value_units``."""
    out = {n: "" for n in _BEFORE}
    for k, u in value_units.items():
        out[k] = out[f"{k}_sd"] = u
    out.update({n: _AFTER_UNITS.get(n, "") for n in _AFTER})
    return out


def _num(v) -> float:
    return math.nan if v is None else float(v)


def row_of(ident, *, curve_id: str, file: str, index: int, position=None,
           input_hash: str = "") -> dict:
    """The row of one :class:`~piezocantilever.characterization.fit.Identification`
    (a failed one for a curve that could not be read or prepared)."""
    pos = position if position is not None else ident.info.get("position_m")
    pos = (None, None) if pos is None else pos
    lo, hi = (tuple(ident.fit_range_m) + (None, None))[:2]
    row = {"curve_id": curve_id, "file": file, "curve_index": int(index),
           "source": ident.source or curve_id, "status": ident.status}
    for k in ident.units:
        row[k] = _num(ident.values.get(k))
        row[f"{k}_sd"] = _num(ident.uncertainties.get(k))
    row.update(quality_score=float(ident.quality.get("score", 0.0)),
               flags=";".join(ident.quality.get("flags", [])) or "none",
               n_points=int(ident.n_points), position_x=_num(pos[0]), position_y=_num(pos[1]),
               fit_range_lo=_num(lo), fit_range_hi=_num(hi), input_hash=input_hash)
    return row


def column_kind(name: str):
    """The dtype of a table column: object for text, int for counts, else float."""
    return object if name in TEXT_COLUMNS else int if name in ("curve_index", "n_points") \
        else float


def _cell(v) -> str:
    if isinstance(v, str):
        if "\n" in v or "\r" in v:  # one line per curve, always
            v = " ".join(v.splitlines())
        if "," in v or '"' in v:
            return '"' + v.replace('"', '""') + '"'
        return v
    if isinstance(v, (int, np.integer)) and not isinstance(v, bool):
        return str(int(v))
    v = float(v)
    return "nan" if v != v else format(v, ".17g")


def _line(cells) -> bytes:
    """One CSV line (quoted as the csv module quotes: only where needed)."""
    return (",".join(_cell(c) for c in cells) + "\n").encode("utf-8")


class ResultsWriter(contextlib.AbstractContextManager):
    """Append rows to a results file (module docstring); a context manager.
    ``units``: column -> unit (:func:`row_units`), the header of a new file;
    ``append``: continue an existing file (a resumed run), whose header must
    match, a last line cut short removed first."""

    def __init__(self, path, units: dict, *, append: bool = False) -> None:
        self.path = Path(path)
        self.names = list(units)
        header = _line([key(n, u) for n, u in units.items()])
        try:
            if append and self.path.is_file() and self.path.stat().st_size:
                _trim_partial_line(self.path, header)
            else:
                with open(self.path, "wb") as fh:
                    fh.write(header)
                    fh.flush()
                    os.fsync(fh.fileno())
            self._fd = os.open(self.path, os.O_WRONLY | os.O_APPEND)
        except OSError as exc:
            raise OutputError(f"{self.path}: cannot be written ({exc.strerror})") from None
        self._synced = time.monotonic()

    def write_many(self, rows: list[dict]) -> None:
        """The lines of ``rows`` (one file's curves), in one write: a resumed run
        finds each file's rows whole or not at all."""
        if not rows:
            return
        data = b"".join(_line([r[n] for n in self.names]) for r in rows)
        try:
            n = os.write(self._fd, data)
            if n != len(data):  # a full disk writes part of the line
                raise OSError(28, "No space left on device")
            if time.monotonic() - self._synced > SYNC_SECONDS:
                os.fsync(self._fd)
                self._synced = time.monotonic()
        except OSError as exc:
            raise OutputError(f"{self.path}: cannot be written ({exc.strerror}); the "
                              f"rows written so far are kept, resume with --resume") from None

    def close(self) -> None:
        if self._fd is not None:
            try:
                os.fsync(self._fd)
            finally:
                os.close(self._fd)
                self._fd = None

    def __exit__(self, *exc):
        self.close()


def _trim_partial_line(path: Path, header: bytes) -> None:
    """Check the header of a file to continue and cut off a last line without
    its newline (the file is read whole, as :func:`read_results` reads it)."""
    with open(path, "rb+") as fh:
        data = fh.read()
        first = data[:data.find(b"\n") + 1] or data
        if first != header:
            raise OutputError(f"{path}: its header {first.decode(errors='replace').strip()!r} "
                              "is not that of this run's rows (another model or version); "
                              "give another --out or run without --resume")
        fh.truncate(data.rfind(b"\n") + 1)


def _split(h: str) -> tuple[str, str]:
    if h in TEXT_COLUMNS or h in _BEFORE or h in _AFTER:
        return h, ""
    for u in _KNOWN_UNITS:
        suffix = "_" + unit_suffix(u)
        if h.endswith(suffix):
            return h[:-len(suffix)], u
    return h, ""


def read_results(path) -> tuple[dict, dict]:
    """(columns, units) of a results file (or a ``curves.csv``): column ->
    ndarray, one entry per complete line; text columns as object arrays."""
    p = Path(path)
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise InputError(f"{p}: cannot be read ({exc.strerror})") from None
    end = data.rfind(b"\n")
    text = data[:end + 1].decode("utf-8", errors="replace") if end >= 0 else ""
    rows = list(csv.reader(io.StringIO(text)))
    if not rows:
        raise InputError(f"{p}: holds no header; it is not a results file of characterize")
    names_units = [_split(h) for h in rows[0]]
    if "curve_id" not in [n for n, _ in names_units]:
        raise InputError(f"{p}: has no curve_id column; it is not a results file of "
                         "characterize")
    body = [r for r in rows[1:] if len(r) == len(names_units)]
    cols, units = {}, {}
    for j, (name, unit) in enumerate(names_units):
        cells = [r[j] for r in body]
        kind = column_kind(name)
        try:
            cols[name] = np.array(cells if kind is object else [kind(c) for c in cells],
                                  dtype=kind)
        except ValueError:
            raise InputError(f"{p}: column {rows[0][j]!r} holds a cell that is not a number; "
                             "it is not a results file of characterize") from None
        units[name] = unit
    return cols, units
