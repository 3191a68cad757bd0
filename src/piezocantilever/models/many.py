"""Many records simulated at once, on all cores or a Dask cluster
(:func:`simulate_many`): each record one run of the compiled loop of
:mod:`piezocantilever.models.simulate`, from rest.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from ..cluster import dask_client, usable_cores
from ..errors import ParameterError
from ..kernels.modal import Simulator, first_nonuniform
from ..results import Result
from .simulate import (UNIFORM, SimulationResult, checked_inputs, output_rows, raise_time,
                       time_step)
from .statespace import LinearModel

__all__ = ["BatchSimulation", "simulate_many"]


@dataclass(frozen=True)
class BatchSimulation(Result):
    """Many records simulated on one time grid (:func:`simulate_many`): ``t``
    (n_time,) [s], outputs ``y`` (n_records, n_outputs, n_time), and a model
    name per record."""

    t: np.ndarray
    y: np.ndarray
    output_names: tuple[str, ...]
    output_units: tuple[str, ...]
    model_names: tuple[str, ...]

    @property
    def n_records(self) -> int:
        return self.y.shape[0]

    def __getitem__(self, name: str) -> np.ndarray:
        """One output of every record, shape (n_records, n_time)."""
        if name not in self.output_names:
            raise KeyError(f"no output {name!r}; have {', '.join(self.output_names)}")
        return self.y[:, self.output_names.index(name)]

    def to_dict(self) -> dict:
        return {"n_records": self.n_records, "n_samples": len(self.t),
                "dt_s": float(self.t[1] - self.t[0]), "outputs": list(self.output_names)}

    def columns(self) -> dict:
        """time, then ``<output>_<record>`` for every record and output."""
        return {"time": self.t, **{f"{name}_{i}": self.y[i, o] for i in range(self.n_records)
                                   for o, name in enumerate(self.output_names)}}

    def column_units(self) -> dict:
        return {"time": "s", **{f"{name}_{i}": unit for i in range(self.n_records)
                                for name, unit in zip(self.output_names, self.output_units or ())}}

    def plot(self, *, record: int = 0, outputs=None, ax=None):
        """One record's outputs against time (as :meth:`SimulationResult.plot`)."""
        one = SimulationResult(t=self.t, y=self.y[record], inputs=(), x=None,
                               output_names=self.output_names, input_names=(),
                               output_units=self.output_units,
                               model_name=self.model_names[record])
        return one.plot(outputs=outputs, ax=ax)


def _linear(model) -> LinearModel:
    model = getattr(model, "realization", None) or model
    if not isinstance(model, LinearModel):
        raise ParameterError(f"a model to simulate must be a LinearModel or a "
                             f"CantileverModel, got {type(model).__name__}")
    return model


def simulate_many(models, t, u, *, outputs=None, workers: int | None = None,
                  scheduler=None, records_per_task: int | None = None,
                  out=None) -> BatchSimulation:
    """Simulate many records, or many sensors, in parallel on all cores.

    Each record is one :func:`simulate_linear` run from rest, on a pool of
    threads (the compiled loop releases the GIL), each model discretised
    once for all its records; each record computed alone, the results are
    the same bits whatever the number of workers or tasks.

    Parameters
    ----------
    models : LinearModel or CantileverModel, or a sequence of them
        One model for every record, or one per record (e.g. a sweep's
        designs), all with the same inputs and the named outputs. A
        CantileverModel runs its ``realization``: inputs
        [base_acceleration, force].
    t : array_like, shape (n_time,)
        Uniform sample instants [s], shared by the records.
    u : array_like, shape (n_records, n_inputs, n_time), or a sequence of
        n_records inputs (each as :func:`simulate_linear` takes them)
        For example Monte-Carlo draws of the force.
    outputs : sequence of str, optional
        Outputs to compute (all when omitted).
    workers : int, optional
        Threads (default: the cores this process may use); 1 runs serially.
    scheduler : str or ``distributed.Client``, optional
        A Dask scheduler address (``tcp://host:8786``) or a client: the
        records run on that cluster instead, ``records_per_task`` to a task
        (the optional ``dask`` extra), with the same results.
    records_per_task : int, optional
        Records per task (default: the records shared evenly, four tasks a
        worker, so that threads finishing early pick up more).
    out : ndarray, shape (n_records, n_outputs, n_time), optional
        float64, C-ordered output buffer.

    Returns
    -------
    BatchSimulation

    Examples
    --------
    >>> import numpy as np
    >>> from piezocantilever import presets
    >>> from piezocantilever.models import dpm
    >>> m = dpm(presets.prc400(), 4)
    >>> t = np.arange(2000) * 1e-7
    >>> draws = np.random.default_rng(0).normal(0, 1e-9, (8, 2000))
    >>> u = np.stack([np.zeros_like(draws), draws], axis=1)  # [S'', f] per record
    >>> simulate_many(m, t, u, outputs=["voltage"], workers=2).y.shape
    (8, 1, 2000)
    """
    batch = _batch(models, t, u, outputs=outputs, out=out)
    for name, value in (("workers", workers), ("records_per_task", records_per_task)):
        if value is not None and (isinstance(value, bool) or not isinstance(value, int)
                                  or value < 1):
            raise ParameterError(f"{name} = {value!r} must be an integer >= 1")
    if batch.records and scheduler is not None:
        _many_on_dask(scheduler, batch, records_per_task
                      or max(1, -(-len(batch.records) // 16)))
    elif batch.records:
        _run_records(batch, workers, records_per_task)
    return BatchSimulation(t=batch.t, y=batch.out, output_names=batch.names,
                           output_units=batch.units,
                           model_names=tuple(m.name for m in batch.models))


@dataclass(frozen=True)
class _Batch:
    """The checked problem of :func:`simulate_many`: one model per record."""

    t: np.ndarray  # (n_time,) [s]
    dt: float  # [s]
    records: list  # the records' inputs as given
    models: list  # LinearModel of each record
    names: tuple  # output names
    units: tuple  # output units
    out: np.ndarray  # (n_records, n_outputs, n_time)


def _batch(models, t, u, *, outputs, out) -> _Batch:
    """Check the time grid, the records, the models and the buffer."""
    t = np.ascontiguousarray(t, dtype=float)
    dt = time_step(t)
    tol = UNIFORM * dt
    if first_nonuniform(t, dt, tol) >= 0:
        raise_time(t, dt, tol)
    if not (isinstance(u, np.ndarray) and u.ndim == 3 or isinstance(u, (list, tuple))):
        raise ParameterError(f"u must be an array of shape (n_records, n_inputs, n_time) or "
                             f"a sequence of records, got {type(u).__name__} of shape "
                             f"{np.shape(u)}")
    records = list(u)
    model_of = _models_of(models, len(records))
    first = model_of[0] if model_of else _linear(models)
    rows = output_rows(first, outputs)
    names = tuple(first.output_names[r] for r in rows)
    for m in model_of:
        if m.n_inputs != first.n_inputs or any(nm not in m.output_names for nm in names):
            raise ParameterError(f"model {m.name!r} does not have the inputs "
                                 f"{list(first.input_names)} and outputs {list(names)} of "
                                 "the first")
    shape = (len(records), len(rows), len(t))
    if out is None:
        out = np.empty(shape)
    elif not isinstance(out, np.ndarray) or out.dtype != np.float64 \
            or not out.flags.c_contiguous or not out.flags.writeable or out.shape != shape:
        raise ParameterError(f"out must be a writeable C-ordered float64 array of shape "
                             f"{shape}")
    units = tuple(first.output_units[r] for r in rows) if first.output_units else ()
    return _Batch(t=t, dt=dt, records=records, models=model_of, names=names, units=units,
                  out=out)


def _models_of(models, n_rec: int) -> list:
    """The LinearModel of each record: one for all, or one per record."""
    lin = [_linear(m) for m in models] if isinstance(models, (list, tuple)) \
        else [_linear(models)] * n_rec
    if len(lin) != n_rec:
        raise ParameterError(f"{len(lin)} models for {n_rec} records; give one model, or "
                             "one per record")
    return lin


def _run_records(batch: _Batch, workers: int | None, size: int | None) -> None:
    """Run every record on ``workers`` threads (default: the usable cores),
    ``size`` records a task (default: four tasks a worker, so that threads
    finishing early pick up more). One simulator per distinct model; each
    record runs a fresh copy of it."""
    inputs = []
    for i, r in enumerate(batch.records):
        try:
            inputs.append(checked_inputs(r, batch.models[i].n_inputs, len(batch.t)))
        except ParameterError as exc:
            raise ParameterError(f"record {i}: {exc}") from None
    templates = {}  # one simulator per model; Simulator.fresh() runs a record from rest
    for m in batch.models:
        if id(m) not in templates:
            templates[id(m)] = Simulator.from_discrete(
                m.discretize(batch.dt), [m.output_index(nm) for nm in batch.names])

    def run(lo: int, hi: int) -> tuple[int, int]:
        for i in range(lo, hi):
            bad, _ = templates[id(batch.models[i])].fresh().advance(inputs[i], batch.out[i])
            if bad >= 0:
                return i, bad
        return -1, -1

    n_rec = len(inputs)
    workers = min(workers or usable_cores(), n_rec)
    size = size or max(1, -(-n_rec // (4 * workers)))
    spans = [(lo, min(n_rec, lo + size)) for lo in range(0, n_rec, size)]
    if workers == 1:
        bad = [run(lo, hi) for lo, hi in spans]
    else:
        with ThreadPoolExecutor(max_workers=workers) as pool:
            bad = list(pool.map(lambda span: run(*span), spans))
    for i, k in bad:
        if i >= 0:
            j = next(j for j, r in enumerate(inputs[i]) if not np.isfinite(r[k]))
            raise ParameterError(f"record {i}: input {batch.models[i].input_names[j]!r} holds "
                                 f"a non-finite value at sample {k} (t = {batch.t[k]!r} s)")


def _many_piece(models, t, records, outputs):
    """One Dask task of :func:`simulate_many`: its records on the worker's cores."""
    return simulate_many(list(models), t, list(records), outputs=outputs).y


def _many_on_dask(scheduler, batch: _Batch, size: int) -> None:
    records, models, out = batch.records, batch.models, batch.out
    with dask_client(scheduler, what="simulate_many") as (_, client):
        spans = [(lo, min(len(records), lo + size)) for lo in range(0, len(records), size)]
        futures = [client.submit(_many_piece, models[lo:hi], batch.t, records[lo:hi],
                                 list(batch.names), pure=False) for lo, hi in spans]
        for (lo, hi), part in zip(spans, client.gather(futures)):
            out[lo:hi] = part
