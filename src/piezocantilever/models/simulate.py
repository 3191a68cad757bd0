"""Time simulation of cantilever models by exact zero-order-hold
discretisation (no adaptive ODE solver): x[k+1] = Ad x[k] + Bd u[k] run in
its modal coordinates by a compiled loop (:mod:`piezocantilever.kernels`),
or densely when the modal basis is ill-conditioned (docs/theory.md section 10).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Callable

import numpy as np

from ..kernels.modal import Simulator, as_inputs
from ..errors import ParameterError
from ..results import Result
from .modal import output_key
from .statespace import DiscreteModel, LinearModel

__all__ = ["SimulationResult", "simulate", "simulate_linear", "run_discrete",
           "signal_inputs", "checked_inputs", "time_step", "raise_time", "output_rows", "UNIFORM"]


@dataclass(frozen=True)
class SimulationResult(Result):
    """Signals of one simulation run: ``t`` (n_time,) [s], outputs ``y``
    (n_outputs, n_time) named by ``output_names`` (SI, ``output_units``),
    ``inputs`` as given, one (n_time,) array per input held over each sample
    (ZOH; None for an input left out, zero), and the states ``x``
    (n_states, n_time) when requested, else None."""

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
        return {"time": self.t, **{n: self.y[i] for i, n in enumerate(self.output_names)},
                **{n: self._input(i) for i, n in enumerate(self.input_names)}, **self.extra}

    def column_units(self) -> dict:
        """SI unit of each column (as the model names them)."""
        return {"time": "s", **dict(zip(self.output_names, self.output_units)),
                **dict(zip(self.input_names, self.input_units))}

    def to_dict(self) -> dict:
        """The run's facts: model, samples, sample time, and each output's
        final value and largest magnitude, in SI units."""
        n = len(self.t)
        units = self.output_units or ("",) * len(self.output_names)
        outputs = {name: {"unit": unit, "final": float(y[-1]) if n else None,
                          "max_abs": float(np.max(np.abs(y))) if n else None}
                   for name, unit, y in zip(self.output_names, units, self.y)}
        return {"model": self.model_name, "n_samples": n,
                "sample_time_s": float(self.t[1] - self.t[0]) if n > 1 else None,
                "duration_s": float(self.t[-1] - self.t[0]) if n else 0.0,
                "inputs": [name for name, v in zip(self.input_names, self.inputs)
                           if v is not None], "outputs": outputs}

    def plot(self, *, outputs=None, ax=None):
        """Plot the named outputs against time (matplotlib); returns the figure."""
        from ..plotting import plot_simulation
        return plot_simulation(self, outputs=outputs, ax=ax)


def run_discrete(dm: DiscreteModel, u, *, x0=None,
                 return_states: bool = False) -> tuple[np.ndarray, np.ndarray | None]:
    """(y (n_outputs, n_time), x (n_states, n_time) or None unless
    ``return_states``) of a discrete model over inputs ``u`` (n_inputs, n_time),
    by the compiled modal or dense loop (:mod:`piezocantilever.kernels.modal`):
    the recursion x[k+1] = Ad x[k] + Bd u[k], y[k] = C x[k] + D u[k] to round-off."""
    return Simulator.from_discrete(dm, x0=x0, states=return_states).run(u)


UNIFORM = 1e-6  # relative tolerance of a uniform time step


def time_step(t: np.ndarray) -> float:
    """The step of a uniform time vector from its ends; every step is
    checked against it inside the compiled loop (:func:`raise_time`)."""
    if t.ndim != 1 or len(t) < 2:
        raise ParameterError(f"time vector must be 1-D with at least 2 samples, got shape "
                             f"{t.shape}")
    dt = float((t[-1] - t[0]) / (len(t) - 1))
    if not np.isfinite(dt) or dt <= 0:
        raise_time(t, dt, 0.0)
    return dt


def raise_time(t: np.ndarray, dt: float, tol: float, *, error=ParameterError) -> None:
    """The error (``error``) for a time vector found off its grid of step
    ``dt`` by more than ``tol`` [s]: a non-finite or non-increasing sample if
    any, else the step farthest from the mean (in chunks, without full-size
    temporaries)."""
    chunk = 1 << 16
    worst, worst_dev = 0, -1.0
    for a in range(0, len(t) - 1, chunk):
        tc = t[a:a + chunk + 1]
        if not np.all(np.isfinite(tc)):
            i = a + int(np.argmax(~np.isfinite(tc)))
            raise error(f"time vector holds non-finite values (t[{i}] = {float(t[i])!r} s)")
        d = np.diff(tc)
        if np.any(d <= 0):
            i = a + int(np.argmax(d <= 0))
            raise error(f"time must increase: t[{i + 1}] = {float(t[i + 1])!r} s follows "
                        f"t[{i}] = {float(t[i])!r} s")
        dev = np.abs(d - dt)
        j = int(np.argmax(dev))
        if dev[j] > worst_dev:
            worst, worst_dev = a + j, float(dev[j])
    raise error(f"time is not uniformly sampled: step {worst} is "
                f"{float(t[worst + 1] - t[worst])!r} s, the mean step is {dt!r} s "
                f"(steps must agree within {tol / dt:g} relative)")


def output_rows(model: LinearModel, outputs) -> list[int]:
    if outputs is None:
        return list(range(model.n_outputs))
    if isinstance(outputs, str):
        raise ParameterError(f"outputs = {outputs!r} must be a list of output names, "
                             f"e.g. [{outputs!r}]")
    rows = [model.output_index(o) for o in outputs]
    if not rows:
        raise ParameterError("outputs = [] selects no output")
    return rows


def checked_inputs(u, n_inputs: int, n: int) -> list:
    """``u`` as :func:`~piezocantilever.kernels.modal.as_inputs` gives it, each
    input checked to hold the ``n`` samples of the time vector."""
    inputs = as_inputs(u, n_inputs)
    if inputs and inputs[0].shape[0] != n:
        raise ParameterError(f"inputs have {inputs[0].shape[0]} samples, the time vector {n}")
    return inputs


def simulate_linear(model: LinearModel, t, u, *, outputs=None, x0=None,
                    return_states: bool = False, out=None) -> SimulationResult:
    """Simulate any :class:`LinearModel` on uniform samples ``t`` with ZOH inputs.

    Discretised exactly (docs/theory.md section 10.1) and run by one
    compiled loop, which also checks the inputs finite and the steps uniform.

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
    t = np.ascontiguousarray(t, dtype=float)
    dt = time_step(t)
    n = len(t)
    rows = output_rows(model, outputs)
    inputs = checked_inputs(u, model.n_inputs, n)
    sim = Simulator.from_discrete(model.discretize(dt), rows, x0=x0, states=return_states)
    y = sim.output_buffer(n, out)
    tol = UNIFORM * dt
    bad_u, bad_t = sim.advance(inputs, y, t=t, dt=dt, tol=tol)
    if bad_t >= 0:
        raise_time(t, dt, tol)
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

    The inputs given are held over each sample (ZOH), which the two-input
    realisation treats exactly (:mod:`piezocantilever.models.cantilever`),
    and read in place; an input left out is zero and costs nothing.

    Parameters
    ----------
    model : CantileverModel
    t : array_like, shape (n_time,)
        Uniform sample instants [s].
    force, base_acceleration : array_like, shape (n_time,), optional
        Tip force f [N] and base acceleration S'' [m/s^2].
    outputs, x0, return_states, out
        As in :func:`simulate_linear` (``x0`` a state of
        :attr:`~CantileverModel.realization`).
    field_points : array_like, shape (n_x,), optional
        Positions x [m]: adds ``extra["w_field"]`` (n_x, n_time), w(x, t).

    Returns
    -------
    SimulationResult
    """
    t = np.ascontiguousarray(t, dtype=float)
    n = len(t) if t.ndim == 1 else 0
    real = model.realization
    given = {}
    for name, v in (("base_acceleration", base_acceleration), ("force", force)):
        if v is not None:
            v = np.full(n, float(v)) if np.ndim(v) == 0 else np.asarray(v, dtype=float)
            if v.shape != (n,):
                raise ParameterError(f"{name} has shape {v.shape}, expected ({n},) like "
                                     "the time vector")
            given[name] = v
    if not given:  # the free response: one zero input keeps the loop's shapes
        given["force"] = np.zeros(n)
    if outputs is not None and not isinstance(outputs, str):
        outputs = [output_key(o) for o in outputs]
    res = simulate_linear(real.select(inputs=list(given)), t, list(given.values()),
                          outputs=outputs, x0=x0, out=out,
                          return_states=return_states or field_points is not None)
    extra = {} if field_points is None else {"w_field": model.deflection_field(
        field_points, res.x, given["force"] if "force" in given else np.zeros(n))}
    return SimulationResult(t=res.t, y=res.y, inputs=(given.get("base_acceleration"),
                                                      force if force is None else given["force"]),
                            x=res.x if return_states else None,
                            output_names=res.output_names, input_names=real.input_names,
                            output_units=res.output_units, input_units=real.input_units,
                            model_name=model.name, extra=extra)


def signal_inputs(model: LinearModel, *, force=None, base_acceleration=None) -> Callable:
    """``inputs(t)`` -> (n_inputs, len(t)): the inputs of ``model`` (any of
    ``base_acceleration`` [m/s^2], ``force`` [N], ``force_rate`` [N/s],
    ``force_acceleration`` [N/s^2], the paper's U) from the signals ``force``
    and ``base_acceleration`` (``sig(t, derivative)`` as
    :class:`piezocantilever.signals.Signal`, zero when omitted), for a record
    run in chunks."""
    sources = {"base_acceleration": (base_acceleration, 0), "force": (force, 0),
               "force_rate": (force, 1), "force_acceleration": (force, 2)}
    for name in model.input_names:
        if name not in sources:
            raise ParameterError(f"model input {name!r} has no signal; inputs must be among "
                                 "base_acceleration, force, force_rate, force_acceleration")
    plan = [sources[name] for name in model.input_names]

    def inputs(t: np.ndarray) -> np.ndarray:
        u = np.zeros((len(plan), len(t)))
        for row, (sig, der) in enumerate(plan):
            if sig is not None:
                u[row] = sig(t, der)
        return u

    return inputs
