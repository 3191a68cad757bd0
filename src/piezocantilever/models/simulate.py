"""Time simulation of cantilever models by exact zero-order-hold
discretisation (no adaptive ODE solver).

The discrete system x[k+1] = Ad x[k] + Bd u[k] is run in its modal
coordinates: Ad = V diag(mu) V^{-1}, each modal coordinate a first-order
recursion z[k+1] = mu z[k] + (V^{-1} Bd u)[k], in a compiled loop
(:mod:`piezocantilever.kernels`). When V is ill-conditioned (nearly
coincident modes) the dense recursion runs instead (docs/theory.md section 10).
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from ..errors import ParameterError
from ..results import Result
from .statespace import DiscreteModel, LinearModel

__all__ = ["SimulationResult", "BatchSimulation", "simulate", "simulate_linear",
           "simulate_many", "simulator", "run_discrete"]


@dataclass(frozen=True)
class SimulationResult(Result):
    """Signals of one simulation run.

    Attributes
    ----------
    t : ndarray, shape (n_time,)
        Sample instants [s].
    y : ndarray, shape (n_outputs, n_time)
        Outputs, named by ``output_names`` (SI units, see ``output_units``).
    inputs : tuple of ndarray or None, one per input
        The inputs as given, shape (n_time,) each, held constant over each
        sample interval (ZOH); None for an input left out (zero).
    x : ndarray, shape (n_states, n_time), or None
        States, when requested.
    """

    t: np.ndarray
    y: np.ndarray
    inputs: tuple
    x: np.ndarray | None
    output_names: tuple[str, ...]
    input_names: tuple[str, ...]
    output_units: tuple[str, ...] = ()
    input_units: tuple[str, ...] = ()
    model_name: str = ""
    extra: dict = field(default_factory=dict)

    def _input(self, i: int) -> np.ndarray:
        v = self.inputs[i]
        return np.zeros(len(self.t)) if v is None else v

    @cached_property
    def u(self) -> np.ndarray:
        """The inputs stacked, shape (n_inputs, n_time) (a copy, made on first use)."""
        return np.vstack([self._input(i) for i in range(len(self.input_names))]) \
            if self.input_names else np.zeros((0, len(self.t)))

    def __getitem__(self, name: str) -> np.ndarray:
        """A signal by name (an output, an input, or ``"time"``), shape (n_time,)."""
        if name == "time":
            return self.t
        if name in self.output_names:
            return self.y[self.output_names.index(name)]
        if name in self.input_names:
            return self._input(self.input_names.index(name))
        if name in self.extra:
            return self.extra[name]
        raise KeyError(f"no signal {name!r}; have time, {', '.join(self.output_names)}, "
                       f"{', '.join(self.input_names)}")

    def columns(self) -> dict[str, np.ndarray]:
        """All signals as named columns: time, outputs, inputs, extras."""
        cols = {"time": self.t}
        cols.update({n: self.y[i] for i, n in enumerate(self.output_names)})
        cols.update({n: self._input(i) for i, n in enumerate(self.input_names)})
        cols.update(self.extra)
        return cols

    def column_units(self) -> dict:
        """SI unit of each column (as the model names them)."""
        units = {"time": "s"}
        units.update(zip(self.output_names, self.output_units))
        units.update(zip(self.input_names, self.input_units))
        return units

    def to_dict(self) -> dict:
        """The run's facts: model, samples, sample time, and each output's
        final value and largest magnitude, in SI units."""
        n = len(self.t)
        dt = float(self.t[1] - self.t[0]) if n > 1 else None
        units = dict(zip(self.output_names, self.output_units or ("",) * len(self.output_names)))
        outputs = {}
        for i, name in enumerate(self.output_names):
            y = self.y[i]
            outputs[name] = {"unit": units[name], "final": float(y[-1]) if n else None,
                             "max_abs": float(np.max(np.abs(y))) if n else None}
        return {"model": self.model_name, "n_samples": n, "sample_time_s": dt,
                "duration_s": float(self.t[-1] - self.t[0]) if n else 0.0,
                "inputs": [name for name, v in zip(self.input_names, self.inputs)
                           if v is not None], "outputs": outputs}

    def plot(self, *, outputs=None, ax=None):
        """Plot the named outputs against time (matplotlib); returns the figure."""
        from ..plotting import plot_simulation
        return plot_simulation(self, outputs=outputs, ax=ax)


def run_discrete(dm: DiscreteModel, u, *, x0=None,
                 return_states: bool = False) -> tuple[np.ndarray, np.ndarray | None]:
    """Run a discrete model over inputs ``u`` of shape (n_inputs, n_time)
    (or a sequence of n_inputs arrays of shape (n_time,)).

    The recursion runs in a compiled loop in modal coordinates, or densely
    when the eigenvectors are ill-conditioned
    (:mod:`piezocantilever.kernels.modal`); the result equals the plain
    recursion x[k+1] = Ad x[k] + Bd u[k], y[k] = C x[k] + D u[k] to
    round-off.

    Returns
    -------
    y : ndarray, shape (n_outputs, n_time)
    x : ndarray, shape (n_states, n_time), or None unless ``return_states``
    """
    from ..kernels.modal import Simulator
    sim = Simulator.from_discrete(dm, x0=x0, states=return_states)
    return sim.run(u)


_UNIFORM = 1e-6  # relative tolerance of a uniform time step


def _time_step(t: np.ndarray) -> float:
    """The step of a uniform time vector from its ends; every step is
    checked against it inside the compiled loop (:func:`_raise_time`)."""
    if t.ndim != 1 or len(t) < 2:
        raise ParameterError(f"time vector must be 1-D with at least 2 samples, got shape "
                             f"{t.shape}")
    dt = float((t[-1] - t[0]) / (len(t) - 1))
    if not np.isfinite(dt) or dt <= 0:
        _raise_time(t, dt, 0.0)
    return dt


def _raise_time(t: np.ndarray, dt: float, tol: float) -> None:
    """The error for a time vector the loop found off its grid: a
    non-finite or non-increasing sample if any, else the step farthest from
    the mean (in chunks, without full-size temporaries)."""
    chunk = 1 << 16
    worst, worst_dev = 0, -1.0
    for a in range(0, len(t) - 1, chunk):
        tc = t[a:a + chunk + 1]
        if not np.all(np.isfinite(tc)):
            i = a + int(np.argmax(~np.isfinite(tc)))
            raise ParameterError(f"time vector holds non-finite values (t[{i}] = "
                                 f"{float(t[i])!r} s)")
        d = np.diff(tc)
        if np.any(d <= 0):
            i = a + int(np.argmax(d <= 0))
            raise ParameterError(f"time must increase: t[{i + 1}] = {float(t[i + 1])!r} s "
                                 f"follows t[{i}] = {float(t[i])!r} s")
        dev = np.abs(d - dt)
        j = int(np.argmax(dev))
        if dev[j] > worst_dev:
            worst, worst_dev = a + j, float(dev[j])
    raise ParameterError(f"time is not uniformly sampled: step {worst} is "
                         f"{float(t[worst + 1] - t[worst])!r} s, the mean step is {dt!r} s "
                         f"(steps must agree within {_UNIFORM:g} relative)")


def _output_rows(model: LinearModel, outputs) -> list[int]:
    if outputs is None:
        return list(range(model.n_outputs))
    if isinstance(outputs, str):
        raise ParameterError(f"outputs = {outputs!r} must be a list of output names, "
                             f"e.g. [{outputs!r}]")
    rows = [model.output_index(o) for o in outputs]
    if not rows:
        raise ParameterError("outputs = [] selects no output")
    return rows


_RECENT: OrderedDict = OrderedDict()  # simulators of recent models, by content
_RECENT_LOCK = threading.Lock()
_RECENT_COUNT = 32  # simulators kept
_RECENT_STATES = 128  # larger models are not kept (their matrices are large)


def simulator(model: LinearModel, dt: float, rows, *, states: bool = False):
    """A :class:`~piezocantilever.kernels.modal.Simulator` of ``model``
    sampled every ``dt`` [s], from rest, computing the output rows ``rows``
    (then the states when ``states``).

    The discretisation and the modal form of the models met most recently
    are kept and shared (:meth:`~piezocantilever.kernels.modal.Simulator.fresh`
    gives each caller its own state), so repeated runs of one model, such
    as Monte-Carlo draws or the records of a stream, pay for them once. A
    model is known by the values of its matrices, not by its identity: a
    model whose arrays were changed in place is a new model.
    """
    from ..kernels.modal import Simulator
    rows = list(rows)
    C, D = model.C[rows], model.D[rows]
    key = (model.A.shape, model.B.shape, C.shape, float(dt), bool(states),
           model.A.tobytes(), model.B.tobytes(), C.tobytes(), D.tobytes())
    with _RECENT_LOCK:
        sim = _RECENT.get(key)
        if sim is not None:
            _RECENT.move_to_end(key)
    if sim is None:
        dm = model.discretize(dt)
        sim = Simulator(Ad=dm.Ad, Bd=dm.Bd, C=dm.C[rows], D=dm.D[rows], states=states)
        if model.n_states <= _RECENT_STATES:
            with _RECENT_LOCK:
                _RECENT[key] = sim
                while len(_RECENT) > _RECENT_COUNT:
                    _RECENT.popitem(last=False)
    return sim.fresh()


def simulate_linear(model: LinearModel, t, u, *, outputs=None, x0=None,
                    return_states: bool = False, out=None) -> SimulationResult:
    """Simulate any :class:`LinearModel` on uniform samples ``t`` with ZOH inputs.

    The model is discretised exactly (docs/theory.md section 10.1) and run
    in modal coordinates by one compiled loop, which also checks, as it
    goes, that the inputs are finite and the time steps uniform (no
    full-size temporaries).

    Parameters
    ----------
    model : LinearModel
    t : array_like, shape (n_time,)
        Uniform sample instants [s] (steps equal within 1e-6 relative).
    u : array_like, shape (n_inputs, n_time), or a sequence of n_inputs
        arrays of shape (n_time,)
        Inputs held over each sample. Separate arrays are read in place,
        never stacked.
    outputs : sequence of str, optional
        Names of the outputs to compute, in this order (all when omitted);
        an output left out costs nothing.
    x0 : array_like, shape (n_states,), optional
        Initial state (zero when omitted).
    return_states : bool
        Also return the states.
    out : ndarray, shape (n_outputs [+ n_states], n_time), optional
        float64, C-ordered: the outputs (then the states) are written
        there, and ``y`` (and ``x``) of the result are views of it.

    Returns
    -------
    SimulationResult

    Examples
    --------
    >>> import numpy as np
    >>> from piezocantilever import presets
    >>> from piezocantilever.models import dpm
    >>> m = dpm(presets.prc400(), 2).realization
    >>> t = np.arange(1000) * 1e-7
    >>> r = simulate_linear(m, t, [np.zeros(1000), np.full(1000, 1e-7)],
    ...                     outputs=["voltage"])
    >>> r.y.shape
    (1, 1000)
    """
    from ..kernels.modal import Simulator, _as_inputs
    t = np.ascontiguousarray(t, dtype=float)
    dt = _time_step(t)
    n = len(t)
    rows = _output_rows(model, outputs)
    inputs = _as_inputs(u, model.n_inputs)
    if inputs and inputs[0].shape[0] != n:
        raise ParameterError(f"inputs have {inputs[0].shape[0]} samples, the time vector "
                             f"{n}")
    if x0 is None:
        sim = simulator(model, dt, rows, states=return_states)
    else:
        dm = model.discretize(dt)
        sim = Simulator(Ad=dm.Ad, Bd=dm.Bd, C=dm.C[rows], D=dm.D[rows], x0=x0,
                        states=return_states)
    y = sim.output_buffer(n, out)
    tol = _UNIFORM * dt
    bad_u, bad_t = sim.advance(inputs, y, t=t, dt=dt, tol=tol)
    if bad_t >= 0:
        _raise_time(t, dt, tol)
    if bad_u >= 0:
        j = next(j for j, r in enumerate(inputs) if not np.isfinite(r[bad_u]))
        raise ParameterError(f"input {model.input_names[j]!r} holds a non-finite value "
                             f"{inputs[j][bad_u]!r} at sample {bad_u} (t = {t[bad_u]!r} s)")
    p = len(rows)
    return SimulationResult(
        t=t, y=y[:p], inputs=inputs, x=y[p:] if return_states else None,
        output_names=tuple(model.output_names[r] for r in rows),
        input_names=model.input_names,
        output_units=tuple(model.output_units[r] for r in rows) if model.output_units else (),
        input_units=model.input_units, model_name=model.name)


def simulate(model, t, *, force=None, base_acceleration=None, outputs=None, x0=None,
             return_states: bool = False, field_points=None, out=None) -> SimulationResult:
    """Simulate a :class:`~piezocantilever.models.CantileverModel`.

    The force and base acceleration are held constant over each sample
    interval (ZOH), which the two-input realisation treats exactly
    (module docstring of :mod:`piezocantilever.models.cantilever`). An
    input left out is zero and costs nothing; the ones given are read in
    place (no copy when they are float64 and contiguous).

    Parameters
    ----------
    model : CantileverModel
    t : array_like, shape (n_time,)
        Uniform sample instants [s].
    force : array_like, shape (n_time,), optional
        Tip force f [N]; zero when omitted.
    base_acceleration : array_like, shape (n_time,), optional
        Base acceleration S'' [m/s^2]; zero when omitted.
    outputs : sequence of str, optional
        Outputs to compute (``voltage``, ``tip_deflection``, ``w@x``; all
        when omitted), as in :func:`simulate_linear`.
    x0 : array_like, shape (n_states,), optional
        Initial state of :attr:`~CantileverModel.realization`.
    return_states : bool
    field_points : array_like, shape (n_x,), optional
        Positions x [m]: adds ``extra["w_field"]`` of shape (n_x, n_time),
        the deflection field w(x, t).
    out : ndarray, optional
        Output buffer, as in :func:`simulate_linear`.

    Returns
    -------
    SimulationResult
        Outputs ``voltage`` [V], ``tip_deflection`` [m], ``w@x`` [m] (or
        those asked for); inputs ``base_acceleration`` [m/s^2] and
        ``force`` [N].
    """
    t = np.ascontiguousarray(t, dtype=float)
    n = len(t) if t.ndim == 1 else 0
    real = model.realization
    given = {}
    for name, v in (("base_acceleration", base_acceleration), ("force", force)):
        if v is not None:
            v = np.asarray(v, dtype=float)
            if v.ndim == 0:
                v = np.full(n, float(v))
            if v.shape != (n,):
                raise ParameterError(f"{name} has shape {v.shape}, expected ({n},) like "
                                     "the time vector")
            given[name] = v
    if not given:  # the free response: one zero input keeps the loop's shapes
        given["force"] = np.zeros(n)
    if outputs is not None and not isinstance(outputs, str):
        from .cantilever import _output_key
        outputs = [_output_key(o) for o in outputs]
    want_states = return_states or field_points is not None
    sub = real.select(inputs=list(given))
    res = simulate_linear(sub, t, list(given.values()), outputs=outputs, x0=x0,
                          return_states=want_states, out=out)
    extra = {}
    if field_points is not None:
        f = given.get("force") if force is not None else np.zeros(n)
        extra["w_field"] = model.deflection_field(field_points, res.x, f)
    inputs = (given.get("base_acceleration") if base_acceleration is not None else None,
              given.get("force") if force is not None else None)
    return SimulationResult(t=res.t, y=res.y, inputs=inputs,
                            x=res.x if return_states else None,
                            output_names=res.output_names, input_names=real.input_names,
                            output_units=res.output_units, input_units=real.input_units,
                            model_name=model.name, extra=extra)


@dataclass(frozen=True)
class BatchSimulation(Result):
    """Many records simulated on one time grid (:func:`simulate_many`).

    Attributes
    ----------
    t : ndarray, shape (n_time,)
        Sample instants [s].
    y : ndarray, shape (n_records, n_outputs, n_time)
        Outputs of each record.
    output_names, output_units : tuple of str
    model_names : tuple of str, one per record
    """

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
        cols = {"time": self.t}
        for i in range(self.n_records):
            for o, name in enumerate(self.output_names):
                cols[f"{name}_{i}"] = self.y[i, o]
        return cols

    def column_units(self) -> dict:
        units = {"time": "s"}
        for i in range(self.n_records):
            for name, unit in zip(self.output_names, self.output_units or ()):
                units[f"{name}_{i}"] = unit
        return units

    def plot(self, *, record: int = 0, outputs=None, ax=None):
        """One record's outputs against time (as :meth:`SimulationResult.plot`)."""
        one = SimulationResult(t=self.t, y=self.y[record], inputs=(), x=None,
                               output_names=self.output_names, input_names=(),
                               output_units=self.output_units,
                               model_name=self.model_names[record])
        return one.plot(outputs=outputs, ax=ax)


def _linear(model) -> LinearModel:
    real = getattr(model, "realization", None)
    model = real if real is not None else model
    if not isinstance(model, LinearModel):
        raise ParameterError(f"a model to simulate must be a LinearModel or a "
                             f"CantileverModel, got {type(model).__name__}")
    return model


def simulate_many(models, t, u, *, outputs=None, workers: int | None = None,
                  scheduler=None, records_per_task: int | None = None,
                  out=None) -> BatchSimulation:
    """Simulate many records, or many sensors, in parallel on all cores.

    Each record is one :func:`simulate_linear` run from rest, by the same
    compiled loop, which releases the GIL: the records run on a pool of
    threads, and the results are the same bits whatever the number of
    workers or tasks (each record is computed alone, in the same order).
    One model is discretised and diagonalised once for all its records.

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
    from ..kernels.modal import _as_inputs, _first_nonuniform
    t = np.ascontiguousarray(t, dtype=float)
    dt = _time_step(t)
    tol = _UNIFORM * dt
    if _first_nonuniform(t, dt, tol) >= 0:
        _raise_time(t, dt, tol)
    n = len(t)
    many = isinstance(models, (list, tuple))
    lin = [_linear(m) for m in models] if many else None
    if isinstance(u, np.ndarray) and u.ndim == 3:
        records = list(u)
    elif isinstance(u, (list, tuple)):
        records = list(u)
    else:
        raise ParameterError(f"u must be an array of shape (n_records, n_inputs, n_time) or "
                             f"a sequence of records, got {type(u).__name__} of shape "
                             f"{np.shape(u)}")
    n_rec = len(records)
    if many and len(lin) != n_rec:
        raise ParameterError(f"{len(lin)} models for {n_rec} records; give one model, or "
                             "one per record")
    first = lin[0] if many else _linear(models)
    rows = _output_rows(first, outputs)
    names = tuple(first.output_names[r] for r in rows)
    units = tuple(first.output_units[r] for r in rows) if first.output_units else ()
    model_of = lin if many else [first] * n_rec
    for m in model_of:
        if m.n_inputs != first.n_inputs or any(nm not in m.output_names for nm in names):
            raise ParameterError(f"model {m.name!r} does not have the inputs "
                                 f"{list(first.input_names)} and outputs {list(names)} of "
                                 "the first")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)
                                or workers < 1):
        raise ParameterError(f"workers = {workers!r} must be an integer >= 1")
    if records_per_task is not None and (isinstance(records_per_task, bool)
                                         or not isinstance(records_per_task, int)
                                         or records_per_task < 1):
        raise ParameterError(f"records_per_task = {records_per_task!r} must be an integer >= 1")
    if out is None:
        out = np.empty((n_rec, len(rows), n))
    elif not isinstance(out, np.ndarray) or out.dtype != np.float64 \
            or not out.flags.c_contiguous or not out.flags.writeable \
            or out.shape != (n_rec, len(rows), n):
        raise ParameterError(f"out must be a writeable C-ordered float64 array of shape "
                             f"({n_rec}, {len(rows)}, {n})")
    result = BatchSimulation(t=t, y=out, output_names=names, output_units=units,
                             model_names=tuple(m.name for m in model_of))
    if n_rec == 0:
        return result
    if scheduler is not None:
        size = records_per_task or max(1, -(-n_rec // 16))
        _many_on_dask(scheduler, model_of, t, records, list(names), out, size)
        return result
    inputs = []
    for i, r in enumerate(records):
        try:
            rec = _as_inputs(r, first.n_inputs)
        except ParameterError as exc:
            raise ParameterError(f"record {i}: {exc}") from None
        if rec and rec[0].shape[0] != n:
            raise ParameterError(f"record {i}: inputs have {rec[0].shape[0]} samples, the "
                                 f"time vector {n}")
        inputs.append(rec)
    templates = {}  # one discretisation and diagonalisation per distinct model
    for m in model_of:
        if id(m) not in templates:
            templates[id(m)] = simulator(m, dt, [m.output_index(nm) for nm in names])
    sims = [templates[id(m)] for m in model_of]
    total = float(n_rec * n)  # the batch decides whether to compile, not one record

    def run(lo: int, hi: int) -> tuple[int, int]:
        for i in range(lo, hi):
            bad, _ = sims[i].fresh().advance(inputs[i], out[i], work=total)
            if bad >= 0:
                return i, bad
        return -1, -1

    if workers is None:
        from ..cluster import usable_cores
        workers = usable_cores()
    workers = min(workers, n_rec)
    size = records_per_task or max(1, -(-n_rec // (4 * workers)))
    spans = [(lo, min(n_rec, lo + size)) for lo in range(0, n_rec, size)]
    if workers == 1:
        bad = [run(lo, hi) for lo, hi in spans]
    else:
        from concurrent.futures import ThreadPoolExecutor
        with ThreadPoolExecutor(max_workers=workers) as pool:
            bad = list(pool.map(lambda span: run(*span), spans))
    for i, k in bad:
        if i >= 0:
            j = next(j for j, r in enumerate(inputs[i]) if not np.isfinite(r[k]))
            raise ParameterError(f"record {i}: input {model_of[i].input_names[j]!r} holds a "
                                 f"non-finite value at sample {k} (t = {t[k]!r} s)")
    return result


def _many_piece(models, t, records, outputs):
    """One Dask task of :func:`simulate_many`: its records on the worker's cores."""
    return simulate_many(list(models), t, list(records), outputs=outputs).y


def _many_on_dask(scheduler, models, t, records, outputs, out, size) -> None:
    from ..cluster import dask_client
    with dask_client(scheduler, what="simulate_many") as (_, client):
        spans = [(lo, min(len(records), lo + size)) for lo in range(0, len(records), size)]
        futures = [client.submit(_many_piece, models[lo:hi], t, records[lo:hi], outputs,
                                 pure=False) for lo, hi in spans]
        for (lo, hi), part in zip(spans, client.gather(futures)):
            out[lo:hi] = part
