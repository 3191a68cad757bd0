"""Long records written chunk by chunk: HDF5 and .npy files at bounded memory.

HDF5 (``.h5``, ``.hdf5``; h5py)
    One float64 dataset per column, shape (n_rows,), with a ``unit``
    attribute; file attributes ``dt`` [s], ``t0`` [s], ``n_samples`` and the
    writer's other ``attrs`` (``model``, ...).
NumPy (``.npy``)
    One structured array of shape (n_rows,), a float64 field per column
    (``np.load(path, mmap_mode="r")["voltage"]`` reads one alone), and the
    sidecar ``NAME.npy.json`` with the names, units, ``dt``, ``t0`` and version.

Both are read back by :func:`piezocantilever.io.tables.read_table`. A writer
writes the staged paths of an output transaction
(:class:`piezocantilever.io.outputs.Outputs`): no half-written file is left.
"""

from __future__ import annotations

import contextlib
import json
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from .formats import FORMATS

__all__ = ["ArrayWriter", "STREAM_FORMATS", "stream_format"]

STREAM_FORMATS = {s: f for s, f in FORMATS.items() if f != "csv"}
_CHUNK_ROWS = 1 << 17  # HDF5 chunk length


def stream_format(path) -> str | None:
    """``"hdf5"``, ``"npy"`` or None from a file name."""
    return STREAM_FORMATS.get(Path(path).suffix.lower())


class ArrayWriter:
    """Columns ``names`` (SI ``units``) of a record of ``n_rows`` rows, written in
    chunks to the (staged) ``path`` of format ``fmt`` ("hdf5" or "npy"), with
    the JSON-ready metadata ``attrs`` (``dt``, ``t0``, ``model``, ...); an
    ``npy`` record needs the (staged) path of its ``sidecar``."""

    def __init__(self, path, *, fmt: str, names: Sequence[str], units: Sequence[str],
                 n_rows: int, attrs: Mapping | None = None, sidecar=None) -> None:
        if fmt not in ("hdf5", "npy"):
            raise ValueError(f"unknown stream format {fmt!r}")
        if fmt == "npy" and sidecar is None:
            raise ValueError("an npy record needs its sidecar path")
        self.path, self.fmt, self.n_rows = Path(path), fmt, int(n_rows)
        self.names, self.units, self.attrs = list(names), list(units), dict(attrs or {})
        self._sidecar, self._written = sidecar, 0
        if fmt == "hdf5":
            import h5py
            self._f = h5py.File(self.path, "w")
            self._f.attrs.update({**{k: json.dumps(v) if isinstance(v, (dict, list)) else v
                                     for k, v in self.attrs.items()}, "n_samples": self.n_rows})
            chunks = (max(1, min(self.n_rows, _CHUNK_ROWS)),)
            self._ds = [self._f.create_dataset(name, shape=(self.n_rows,), dtype="<f8",
                                               chunks=chunks) for name in self.names]
            for ds, unit in zip(self._ds, self.units):
                ds.attrs["unit"] = unit
        else:
            self._dtype = np.dtype([(n, "<f8") for n in self.names])
            self._f = open(self.path, "wb")
            np.lib.format.write_array_header_1_0(
                self._f, {"descr": np.lib.format.dtype_to_descr(self._dtype),
                          "fortran_order": False, "shape": (self.n_rows,)})

    def write(self, start: int, columns: Sequence[np.ndarray]) -> None:
        """Rows ``start .. start + m`` of every column (in order); ``columns[i]`` has
        shape (m,). Chunks must come in order."""
        m = len(columns[0])
        if start != self._written:
            raise ValueError(f"chunk starts at row {start}, expected {self._written}")
        if self.fmt == "hdf5":
            for ds, col in zip(self._ds, columns):
                ds[start:start + m] = col
        else:
            self._f.write(np.rec.fromarrays(columns, dtype=self._dtype).tobytes())
        self._written += m

    def close(self) -> None:
        self._f.close()
        if self.fmt == "npy":
            from .jsonio import document, dumps
            meta = {"columns": self.names, "units": self.units, "n_samples": self.n_rows,
                    **self.attrs}
            Path(self._sidecar).write_text(dumps(document(meta), indent=2) + "\n",
                                           encoding="utf-8")

    def __enter__(self) -> "ArrayWriter":
        return self

    def __exit__(self, exc_type, *_) -> None:
        if exc_type is not None:
            with contextlib.suppress(Exception):  # the original error matters more
                self.close()
            return
        self.close()
        if self._written != self.n_rows:
            raise ValueError(f"wrote {self._written} of {self.n_rows} rows")
