"""Time simulation of cantilever models by exact zero-order-hold
discretisation (no adaptive ODE solver).

The discrete system x[k+1] = Ad x[k] + Bd u[k] is run in its modal
coordinates: Ad = V diag(mu) V^{-1}, each modal coordinate a first-order
recursion z[k+1] = mu z[k] + (V^{-1} Bd u)[k], in a compiled loop
(:mod:`piezocantilever.kernels`). When V is ill-conditioned (nearly
coincident modes) the dense recursion runs instead (docs/theory.md section 10).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from ..parameters import ParameterError
from .statespace import DiscreteModel, LinearModel

__all__ = ["SimulationResult", "simulate", "simulate_linear", "run_discrete"]

@dataclass(frozen=True)
class SimulationResult:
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

    def to_frame(self):
        """The signals as a ``pandas.DataFrame`` (pandas is optional)."""
        from ..io import to_frame
        return to_frame(self.columns())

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
    dt = (t[-1] - t[0]) / (len(t) - 1)
    if not np.isfinite(dt):
        raise ParameterError("time vector holds non-finite values")
    if dt <= 0:
        _raise_time(t, dt, 0.0)
    return float(dt)


def _raise_time(t: np.ndarray, dt: float, tol: float) -> None:
    from ..kernels.modal import _first_nonuniform
    i = _first_nonuniform(t, dt, tol)
    i = max(i, 0)
    d = t[i + 1] - t[i]
    if not np.isfinite(t[i]) or not np.isfinite(t[i + 1]):
        raise ParameterError(f"time vector holds non-finite values (t[{i}] = {t[i]!r} s, "
                             f"t[{i + 1}] = {t[i + 1]!r} s)")
    if d <= 0 or dt <= 0:
        raise ParameterError(f"time must increase: t[{i + 1}] = {t[i + 1]!r} s follows "
                             f"t[{i}] = {t[i]!r} s")
    raise ParameterError(f"time is not uniformly sampled: step {i} is {d!r} s, "
                         f"the mean step is {dt!r} s")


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
