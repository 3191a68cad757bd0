"""Long simulations in chunks, outputs streamed to disk at bounded memory.

A record of 1e8 samples (10 s at 10 MHz) does not fit the usual
simulate-then-save path: its inputs, states and outputs alone would take
several GB. :func:`stream_simulation` instead builds the inputs one chunk
at a time from a callable of time, runs the compiled modal loop over the
chunk with the state carried to the next (:class:`~.modal.Simulator`), and
appends the outputs to a file that users read directly:

HDF5 (``.h5``, ``.hdf5``; h5py)
    one float64 dataset per output, shape (n_samples,), named as the
    model's outputs, attribute ``unit``; file attributes ``dt`` [s],
    ``t0`` [s], ``n_samples``, ``model``. Time is t0 + dt k.
NumPy (``.npy``)
    one structured array of shape (n_samples,) with a float64 field per
    output (``np.load(path, mmap_mode="r")["voltage"]`` reads it without
    loading it), and beside it ``<name>.json`` with dt, t0, names, units.

Memory stays at a few chunk buffers whatever the length. Both files are
written through :func:`piezocantilever.io.atomic_write`: an interrupted run
leaves no half-written file. The outputs equal those of one
:func:`~piezocantilever.models.simulate.simulate_linear` call on the whole
record bit for bit (same loop, same order; tested).
"""

from __future__ import annotations

import json
import time as _time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from ..io import atomic_write, write_json
from ..errors import ParameterError
from ..results import Result

__all__ = ["StreamResult", "StreamData", "stream_simulation", "signal_inputs", "read_stream"]

_FORMATS = {".h5": "hdf5", ".hdf5": "hdf5", ".npy": "npy"}


@dataclass(frozen=True)
class StreamResult(Result):
    """What :func:`stream_simulation` wrote.

    ``final_state`` has shape (n_states,): the state after the last
    sample, from which a later run can continue (``x0=``). The record
    itself stays on disk: :meth:`columns` reads it back (memory-mapped for
    ``.npy``).
    """

    path: Path
    format: str  # "hdf5" or "npy"
    n_samples: int
    dt: float  # sample time [s]
    t0: float  # time of the first sample [s]
    output_names: tuple[str, ...]
    output_units: tuple[str, ...]
    chunk_size: int
    n_chunks: int
    seconds: float  # wall time of the whole run [s]
    method: str  # "modal" or "dense"
    final_state: np.ndarray

    @property
    def ns_per_sample(self) -> float:
        """Wall time per sample, inputs and file writing included [ns]."""
        return self.seconds / self.n_samples * 1e9

    def to_dict(self) -> dict:
        return {"path": str(self.path), "format": self.format, "n_samples": self.n_samples,
                "sample_time_s": self.dt, "t0_s": self.t0,
                "outputs": list(self.output_names), "output_units": list(self.output_units),
                "chunk_size": self.chunk_size, "n_chunks": self.n_chunks,
                "method": self.method}

    def columns(self) -> dict:
        """The written record read back: ``time`` and each output."""
        data = read_stream(self.path)
        return {"time": data.time(), **data.columns}

    def column_units(self) -> dict:
        return {"time": "s", **dict(zip(self.output_names, self.output_units))}

    def plot(self, *, outputs=None, max_points: int = 200_000):
        """The record against time (every k-th sample, at most ``max_points``)."""
        from ..models.simulate import SimulationResult
        from ..plotting import plot_simulation
        data = read_stream(self.path)
        step = max(1, -(-self.n_samples // int(max_points)))
        y = np.vstack([np.asarray(data.columns[n][::step]) for n in self.output_names])
        res = SimulationResult(t=data.time()[::step], y=y, inputs=(), x=None,
                               output_names=self.output_names, input_names=(),
                               output_units=self.output_units, model_name=self.method)
        return plot_simulation(res, outputs=outputs)


@dataclass(frozen=True)
class StreamData:
    """A streamed record read back: ``columns[name]`` has shape (n_samples,)
    (memory-mapped for ``.npy``)."""

    columns: dict
    dt: float
    t0: float
    output_units: tuple[str, ...]

    def time(self, start: int = 0, stop: int | None = None) -> np.ndarray:
        """Sample instants t0 + dt k for k in [start, stop) [s]."""
        n = len(next(iter(self.columns.values())))
        k = np.arange(start, n if stop is None else stop)
        return self.t0 + self.dt * k


def signal_inputs(model, *, force=None, base_acceleration=None) -> Callable:
    """Inputs of ``model`` built from signals, for :func:`stream_simulation`.

    Parameters
    ----------
    model : LinearModel
        Its inputs are any of ``base_acceleration`` [m/s^2], ``force`` [N],
        ``force_rate`` [N/s], ``force_acceleration`` [N/s^2] (the paper's
        U = [S'', f, f', f'']).
    force, base_acceleration : callable, optional
        ``sig(t, derivative)`` as :class:`piezocantilever.signals.Signal`;
        zero when omitted. The force derivatives come from ``force``.

    Returns
    -------
    callable
        ``inputs(t)`` -> ndarray of shape (n_inputs, len(t)).
    """
    plan = []
    for name in model.input_names:
        if name == "base_acceleration":
            plan.append((base_acceleration, 0))
        elif name in ("force", "force_rate", "force_acceleration"):
            plan.append((force, ("force", "force_rate", "force_acceleration").index(name)))
        else:
            raise ParameterError(f"model input {name!r} has no signal; inputs must be among "
                                 "base_acceleration, force, force_rate, force_acceleration")

    def inputs(t: np.ndarray) -> np.ndarray:
        u = np.zeros((len(plan), len(t)))
        for row, (sig, der) in enumerate(plan):
            if sig is not None:
                u[row] = sig(t, der)
        return u

    return inputs


def stream_simulation(model, *, dt: float, n_samples: int, inputs: Callable, path,
                      outputs=None, chunk_size: int = 1 << 18, x0=None, t0: float = 0.0,
                      progress: Callable[[str], None] | None = None) -> StreamResult:
    """Simulate ``model`` over ``n_samples`` and stream its outputs to ``path``.

    Parameters
    ----------
    model : LinearModel
        Continuous model, discretised exactly (ZOH) with ``dt``.
    dt : float
        Sample time [s].
    n_samples : int
        Record length, >= 1.
    inputs : callable
        ``inputs(t)`` with t of shape (n_chunk,) [s] returns the inputs
        held over each sample, shape (n_inputs, n_chunk); see
        :func:`signal_inputs`.
    path : path-like
        ``.h5``/``.hdf5`` (HDF5) or ``.npy`` (see the module docstring).
    outputs : sequence of str, optional
        Output names to keep (all when omitted).
    chunk_size : int
        Samples per chunk; memory is about 8 (n_inputs + n_outputs + 2)
        chunk_size bytes.
    x0 : array_like, shape (n_states,), optional
    t0 : float
        Time of sample 0 [s]; sample k is at t0 + k dt.

    Returns
    -------
    StreamResult
    """
    from .modal import Simulator
    path = Path(path)
    fmt = _FORMATS.get(path.suffix.lower())
    if fmt is None:
        raise ParameterError(f"output file {str(path)!r} must end in .h5, .hdf5 or .npy")
    if isinstance(n_samples, bool) or not isinstance(n_samples, (int, np.integer)) \
            or n_samples < 1:
        raise ParameterError(f"n_samples = {n_samples!r} must be an integer >= 1")
    if isinstance(chunk_size, bool) or not isinstance(chunk_size, (int, np.integer)) \
            or chunk_size < 1:
        raise ParameterError(f"chunk_size = {chunk_size!r} must be an integer >= 1")
    if not np.isfinite(t0):
        raise ParameterError(f"t0 = {t0!r} s must be finite")
    sel = model.select(outputs=list(outputs)) if outputs is not None else model
    names = sel.output_names
    units = sel.output_units or ("",) * len(names)
    dm = sel.discretize(dt)
    sim = Simulator.from_discrete(dm, x0=x0)
    n_samples, chunk_size = int(n_samples), int(chunk_size)
    n_chunks = -(-n_samples // chunk_size)
    started = _time.perf_counter()

    def chunks():
        for c in range(n_chunks):
            k0 = c * chunk_size
            m = min(chunk_size, n_samples - k0)
            t = t0 + dt * np.arange(k0, k0 + m, dtype=float)
            u = np.asarray(inputs(t), dtype=float)
            if u.shape != (sim.n_inputs, m):
                raise ParameterError(f"inputs(t) returned shape {u.shape}, expected "
                                     f"({sim.n_inputs}, {m})")
            if not np.all(np.isfinite(u)):
                bad = int(np.argmax(~np.all(np.isfinite(u), axis=0)))
                raise ParameterError(f"inputs hold a non-finite value at sample {k0 + bad} "
                                     f"(t = {t[bad]!r} s)")
            y, _ = sim.run(u, work=n_samples)  # the whole record decides: compile
            if progress is not None and (c + 1) % max(1, n_chunks // 10) == 0:
                progress(f"streamed {k0 + m:,} of {n_samples:,} samples")
            yield k0, m, y

    meta = {"dt": float(dt), "t0": float(t0), "n_samples": n_samples, "model": sel.name,
            "outputs": list(names), "units": list(units)}
    if fmt == "hdf5":
        import h5py
        with atomic_write(path, "w+b") as fh, h5py.File(fh, "w") as f:
            for key in ("dt", "t0", "n_samples", "model"):
                f.attrs[key] = meta[key]
            h5chunk = (min(n_samples, 1 << 17),)
            dsets = []
            for name, unit in zip(names, units):
                ds = f.create_dataset(name, shape=(n_samples,), dtype="<f8", chunks=h5chunk)
                ds.attrs["unit"] = unit
                dsets.append(ds)
            for k0, m, y in chunks():
                for ds, row in zip(dsets, y):
                    ds[k0:k0 + m] = row
    else:
        dtype = np.dtype([(name, "<f8") for name in names])
        with atomic_write(path, "wb") as fh:
            np.lib.format.write_array_header_1_0(
                fh, {"descr": np.lib.format.dtype_to_descr(dtype), "fortran_order": False,
                     "shape": (n_samples,)})
            buf = np.empty(chunk_size, dtype=dtype)
            for k0, m, y in chunks():
                for name, row in zip(names, y):
                    buf[name][:m] = row
                fh.write(buf[:m].tobytes())
        write_json(_sidecar(path), meta)
    return StreamResult(path=path, format=fmt, n_samples=n_samples, dt=float(dt),
                        t0=float(t0), output_names=tuple(names), output_units=tuple(units),
                        chunk_size=chunk_size, n_chunks=n_chunks,
                        seconds=_time.perf_counter() - started, method=sim.method,
                        final_state=sim.state)


def _sidecar(path: Path) -> Path:
    return path.with_suffix(".json")


def read_stream(path) -> StreamData:
    """Open a file written by :func:`stream_simulation`.

    ``.npy`` columns are memory-mapped views (nothing is loaded); HDF5
    columns are read into memory, so for records larger than RAM open the
    file with h5py and slice the datasets instead.
    """
    path = Path(path)
    fmt = _FORMATS.get(path.suffix.lower())
    if fmt is None:
        raise ParameterError(f"file {str(path)!r} must end in .h5, .hdf5 or .npy")
    if not path.is_file():
        raise FileNotFoundError(f"stream file {str(path)!r} does not exist")
    if fmt == "hdf5":
        import h5py
        with h5py.File(path, "r") as f:
            names = [n for n in f.keys()]
            cols = {n: f[n][...] for n in names}
            units = tuple(str(f[n].attrs.get("unit", "")) for n in names)
            return StreamData(columns=cols, dt=float(f.attrs["dt"]), t0=float(f.attrs["t0"]),
                              output_units=units)
    meta = json.loads(_sidecar(path).read_text())
    arr = np.load(path, mmap_mode="r")
    return StreamData(columns={n: arr[n] for n in meta["outputs"]}, dt=float(meta["dt"]),
                      t0=float(meta["t0"]), output_units=tuple(meta["units"]))
