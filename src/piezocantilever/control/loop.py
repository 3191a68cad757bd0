"""The closed force loop of the paper's Fig. 4 (docs/theory.md section 8), as one
deterministic, seeded simulation: :func:`simulate_loop`.

Sign convention (docs/theory.md section 8.1): the axis points from the sample
toward the cantilever; the contact force on the tip is f >= 0 along +w
(section 2). The stage *advance* toward the sample is ``a = -S`` (S the base
displacement of section 2), so the indentation is ``d = a - w_L - z_s`` (z_s
the surface position along the advance; the paper's S - w_L, its S being the
advance), the beam's base-acceleration input is ``S'' = -a''``, a contact
gives V_o > 0 (the preset's resistor is in tension under positive tip force),
and the estimators receive ``base = -(a_meas - a_meas(0))``: S referred to its
start (only S'' acts on the beam).

Blocks and sampling
-------------------
plant
    DPM-n_p (static-correction realisation, n_p above the estimator's n) and
    the second-order stage of :mod:`.stage`, one linear system
    (:mod:`piezocantilever.models.plant`) integrated exactly over sub-steps of
    at most ``numerics.plant_step`` (docs/theory.md section 8.7): the drive
    held, the Bouc-Wen state jumping only with u
    (:func:`piezocantilever.kernels.loop.bouc_wen_jump`), the contact force
    linear over the sub-step and solved implicitly at its end from the sample
    law (:meth:`.sample.Sample.solve`); hard stops clip the advance.
sensors
    V_o and the advance sampled at the controller rate with white noise and
    quantised (section 8.8). A missing sample (a dropout, NaN) reaches the
    estimator as NaN (:mod:`piezocantilever.kernels.filters`); a missing
    position (or a non-finite demand) also puts the controller in its safe
    state, the command held (section 14.3), flagged in ``dropout`` and
    ``safe_hold``.
estimator, observer, controller
    Any force estimator of :mod:`piezocantilever.estimation`; the desired
    motion block, MRC-PE with its observers, or PI (:mod:`.controllers`).
    The amplifier clips u to its range (counted; MRC-PE uses the clipped u
    in its perturbation estimate, PI stops integrating).

Below about 50 kHz both the force estimate (the first mode lies far above
the Nyquist frequency) and the MRC-PE design degrade;
``benchmarks/bench_loop.py --rates`` prints the tracking error against the rate.

Stages: :func:`simulate_loop` checks and completes the arguments (a
:class:`LoopProblem`), :func:`solve_loop` runs the loop (a :class:`LoopRun`),
:func:`report_loop` makes the :class:`~.result.LoopResult` (tracking figures:
:mod:`.tracking`, docs/theory.md section 21). One loop body,
:func:`piezocantilever.kernels.loop.run_loop`: ``Numerics.engine="compiled"``
runs it compiled for the built-in samples and linear estimators, ``"python"``
uncompiled with Python callables (a user's sample law, a nonlinear estimator,
an external ``controller_step``), ``"auto"`` the first that applies.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from ..errors import LoopError
from ..parameters import Sensor
from ..readout.noise import bridge_johnson_density
from ..kernels import filters
from ..kernels import loop as kloop
from ..kernels.jit import python
from .config import Acquisition, Faults, Numerics
from .controllers import MRCPE, PI, ForceReference, make_controller
from ..models.plant import loop_plant
from .result import LoopResult
from .sample import CALLABLE, Sample, Surface
from .stage import Stage
from .trajectory import load_trajectory

__all__ = ["simulate_loop", "LoopProblem", "LoopRun", "solve_loop", "report_loop",
           "loop_estimator"]


@dataclass(frozen=True)
class LoopProblem:
    """A closed-loop run, checked and with every default filled in: the first
    stage of :func:`simulate_loop` (the parameters are documented there).
    ``estimator`` is built for :attr:`dt` and reset, ``controller`` designed,
    ``engine`` resolved to "compiled" or "python", ``voltage_density`` the
    V_o noise density the run samples [V/sqrt(Hz)]."""

    sensor: Sensor
    sample: Sample
    trajectory: object  # f_d(t, order) [N, N/s, N/s^2]
    duration: float  # [s]
    controller: MRCPE | PI
    estimator: object
    estimator_name: str
    stage: Stage
    surface: Surface
    reference: ForceReference
    acquisition: Acquisition
    faults: Faults
    numerics: Numerics
    seed: int
    engine: str
    controller_step: object
    voltage_density: float  # [V/sqrt(Hz)]

    def __post_init__(self) -> None:
        if self.n_steps < 2:
            raise LoopError(f"duration {self.duration!r} s holds fewer than 2 controller "
                            "periods")
        z0 = float(self.surface.at(np.zeros(1))[0][0])
        lo_v, hi_v = self.stage.voltage_limits
        if not lo_v <= z0 / self.stage.gain <= hi_v or \
                not self.stage.travel[0] <= z0 <= self.stage.travel[1]:
            raise LoopError(f"surface position {z0!r} m is outside the stage's reach")

    @property
    def dt(self) -> float:
        """Controller period [s]."""
        return 1.0 / self.acquisition.rate_hz

    @property
    def n_steps(self) -> int:
        return int(round(self.duration * self.acquisition.rate_hz))

    @property
    def n_sub(self) -> int:
        """Plant sub-steps per controller period (each at most ``plant_step``)."""
        return max(1, int(math.ceil(self.dt / self.numerics.plant_step - 1e-9)))


@dataclass(frozen=True)
class LoopRun:
    """What :func:`solve_loop` returns: the controller instants ``t`` [s]
    (n_steps,), every recorded signal (``desired_force`` first), the event
    counts, the engine that ran, the wall and CPU (thread) seconds of the loop
    itself, the sampled sensor noises (V_o [V] and position [m] rms) and the
    surface position at the start [m]."""

    t: np.ndarray
    signals: dict
    events: dict
    engine: str
    seconds: float
    cpu_seconds: float
    voltage_noise_rms: float
    position_noise_rms: float
    surface_position: float


def _check_arguments(sensor, sample, duration, acquisition, faults, numerics) -> None:
    for name, v, cls in (("sensor", sensor, Sensor), ("sample", sample, Sample),
                         ("duration", duration, None), ("acquisition", acquisition, Acquisition),
                         ("faults", faults, Faults), ("numerics", numerics, Numerics)):
        if cls is None and not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise LoopError(f"duration = {v!r} s must be positive and finite")
        if cls is not None and not isinstance(v, cls):
            raise LoopError(f"{name} must be a {cls.__name__}, got {type(v).__name__}")


def loop_estimator(name: str, sensor: Sensor, *, dt: float, n_modes: int,
                   voltage_sigma_density: float, position_rms: float):
    """The force estimator ``name`` as the loop builds it, for the base
    position input: the Kalman filter designed for the sensors' nominal noise
    (V_o density [V/sqrt(Hz)], position rms [m]) at a 20 kHz band (at most
    fs/5), the others with their defaults."""
    from ..estimation import make_estimator
    if name == "kalman":
        # designed for the nominal sensor noise (a fault that scales the noise is
        # then a noise the filter did not expect, as in an experiment)
        return make_estimator("kalman", sensor, dt=dt, n_modes=n_modes, base_input="position",
                              bandwidth_hz=min(20e3, 0.2 / dt),
                              voltage_noise_density=max(voltage_sigma_density, 1e-12),
                              base_noise_std=max(position_rms, 1e-13))
    return make_estimator(name, sensor, dt=dt, n_modes=n_modes, base_input="position")


def _estimator_for(estimator, sensor, *, dt, n_modes, density, position_rms):
    """(estimator built for dt and reset, its name)."""
    name = estimator if isinstance(estimator, str) else getattr(estimator, "name", "custom")
    if isinstance(estimator, str):
        estimator = loop_estimator(estimator, sensor, dt=dt, n_modes=n_modes,
                                   voltage_sigma_density=density, position_rms=position_rms)
    if abs(getattr(estimator, "dt", dt) - dt) > 1e-12 * dt:
        raise LoopError(f"estimator sample time {estimator.dt!r} s differs from the "
                        f"controller period {dt!r} s")
    estimator.reset()
    return estimator, name


def _controller_for(controller, stage, dt):
    if isinstance(controller, str):
        controller = make_controller(controller, stage, dt=dt)
    if not isinstance(controller, (MRCPE, PI)):
        raise LoopError(f"controller must be 'mrcpe', 'pi', MRCPE or PI; got {controller!r}")
    return controller


def _engine_for(engine, sample, estimator, controller_step) -> str:
    """The engine that runs: "compiled" needs a built-in sample, a linear
    estimator and no external controller step; "auto" takes it when it can."""
    compilable = sample.code != CALLABLE and estimator.discrete_filter() is not None
    if engine == "auto":
        return "compiled" if compilable and controller_step is None else "python"
    if engine == "compiled" and controller_step is not None:
        raise LoopError("an external controller_step runs in the python engine only")
    if engine == "compiled" and not compilable:
        raise LoopError("the compiled engine needs a built-in sample and a linear estimator "
                        "(discrete_filter() is None or the sample is a callable); use "
                        "numerics=Numerics(engine='python')")
    return engine


def simulate_loop(sensor: Sensor, *, sample: Sample, trajectory, duration: float,
                  controller="mrcpe", estimator="kalman", stage: Stage | None = None,
                  surface: Surface | None = None, reference: ForceReference | None = None,
                  acquisition: Acquisition | None = None, faults: Faults | None = None,
                  numerics: Numerics | None = None, seed: int = 0,
                  controller_step=None) -> LoopResult:
    """Simulate the force loop of Fig. 4 (module docstring for the model).

    Parameters
    ----------
    sensor : Sensor
        The cantilever (its DPM-``numerics.plant_modes`` is the plant).
    sample : Sample
        The true sample (:mod:`.sample`).
    trajectory : Signal, TabulatedTrajectory, Approach or str
        Desired force f_d(t) [N]; a string goes through :func:`load_trajectory`.
        The run starts at rest touching the surface, or, for f_d(0) < 0, off
        it by |f_d(0)| / k_a (docs/theory.md section 8.4; an approach at
        constant speed: :class:`~piezocantilever.control.Approach`).
    duration : float
        Length of the run [s].
    controller : {"mrcpe", "pi"} or MRCPE or PI
        Stage controller; by name it is designed for the stage and rate.
    estimator : str or ForceEstimator
        Force estimator by name (``make_estimator``) or an instance built
        for dt = 1 / ``acquisition.rate_hz`` with ``base_input="position"``. An instance is
        reset, then stepped by the loop itself (a linear estimator's
        ``recursion``), so that it holds the state of the run's end.
    stage : Stage, optional
        Default :func:`.stage.p753_like` (with hysteresis).
    surface : Surface, optional
        Default: surface at 2 um of advance, no drift.
    reference : ForceReference, optional
        Default: the sample's own stiffness at 100 nN as k_a (a controller
        that knows its sample), omega_I = 2 pi 20 rad/s.
    acquisition : Acquisition, optional
        The sensors' sampling: the controller rate (``rate_hz``, default
        100 kHz), the V_o noise and ADC step.
    faults : Faults, optional
    numerics : Numerics, optional
        The plant's and the estimator's modes (default 8 and 4), the largest
        plant sub-step (1 us) and the engine.
    seed : int
        Seed of the sensor noise (numpy ``default_rng``).
    controller_step : callable, optional
        Software in the loop, run by the python engine:
        ``controller_step(voltage_measured, position_measured, fd, fd1, fd2)
        -> (u, f_hat)`` replaces the estimator step and the control law once
        per period, given the sampled V_o [V] and advance [m] (NaN where
        missing) and f_d, f_d', f_d'' [N, N/s, N/s^2]; the loop applies and
        records its clipped command u [V] and force estimate [N], and runs its
        own desired-motion block and observers on that f_hat for the records
        and event counts (a command at an amplifier limit counts as clipped).

    Returns
    -------
    LoopResult

    Examples
    --------
    >>> from piezocantilever import presets
    >>> from piezocantilever.control import simulate_loop, Spring
    >>> r = simulate_loop(presets.prc400(), sample=Spring(5.0), trajectory="step:1e-7",
    ...                   duration=0.02)
    >>> bool(abs(r.signals["true_force"][-200:].mean() - 1e-7) < 2e-9)
    True
    """
    acquisition = acquisition or Acquisition()
    faults = faults or Faults()
    numerics = numerics or Numerics()
    _check_arguments(sensor, sample, duration, acquisition, faults, numerics)
    stage = stage or Stage()
    if isinstance(trajectory, str):
        trajectory = load_trajectory(trajectory, duration=duration)
    if reference is None:
        reference = ForceReference(assumed_stiffness=sample.nominal_stiffness(100e-9))
    dt = 1.0 / acquisition.rate_hz
    density = acquisition.voltage_noise_density
    if density is None:
        density = bridge_johnson_density(sensor)
    est, name = _estimator_for(estimator, sensor, dt=dt, n_modes=numerics.estimator_modes,
                               density=density, position_rms=stage.sensor.noise_rms)
    problem = LoopProblem(
        sensor=sensor, sample=sample, trajectory=trajectory, duration=float(duration),
        controller=_controller_for(controller, stage, dt), estimator=est,
        estimator_name=name, stage=stage, surface=surface or Surface(), reference=reference,
        acquisition=acquisition, faults=faults, numerics=numerics, seed=int(seed),
        engine=_engine_for(numerics.engine, sample, est, controller_step),
        controller_step=controller_step, voltage_density=float(density))
    return report_loop(problem, solve_loop(problem))


def _sensors(p: LoopProblem, t: np.ndarray, stage: Stage):
    """The sampled sensors' record (noise, ADC steps, dropouts) and the two
    noise rms values (V_o [V], position [m])."""
    # one stream per sensor, so that runs of any length share their noise prefix
    rng_v = np.random.default_rng([p.seed, 0])
    rng_a = np.random.default_rng([p.seed, 1])
    scale = p.faults.noise_scale if p.acquisition.noise else 0.0
    sig_v = p.voltage_density * math.sqrt(1.0 / (2 * p.dt)) * scale
    sig_a = stage.sensor.noise_rms * scale
    v_noise = rng_v.standard_normal(t.shape[0]) * sig_v
    a_noise = rng_a.standard_normal(t.shape[0]) * sig_a
    mask = np.zeros(t.shape, dtype=np.bool_)
    for a, b in p.faults.dropouts:
        mask |= (t >= a) & (t < b)
    none = np.zeros_like(mask)
    drop_v = mask if p.faults.dropout_sensor in ("voltage", "both") else none
    drop_a = mask if p.faults.dropout_sensor in ("position", "both") else none
    rec = kloop.Sensors(v_noise=v_noise, a_noise=a_noise, v_lsb=float(p.acquisition.voltage_lsb),
                        a_lsb=float(stage.sensor.resolution), drop_v=drop_v, drop_a=drop_a)
    return rec, sig_v, sig_a


def _demand(p: LoopProblem, t: np.ndarray) -> kloop.Demand:
    """The desired force and its two derivatives at the controller instants,
    the surface position and rate at every sub-step boundary."""
    fd, fd1, fd2 = (np.asarray(p.trajectory(t, d), float) for d in range(3))
    if not all(np.all(np.isfinite(x)) for x in (fd, fd1, fd2)):
        raise LoopError("the force trajectory is not finite over the run")
    ts = np.arange(p.n_steps * p.n_sub + 1) * (p.dt / p.n_sub)
    zs, zsd = p.surface.at(ts)
    return kloop.Demand(fd=fd, fd1=fd1, fd2=fd2, zs=np.ascontiguousarray(zs, float),
                        zsd=np.ascontiguousarray(zsd, float))


def _start_advance(p: LoopProblem, zs0: float, fd0: float) -> float:
    """Where the stage starts, at rest [m]: the desired advance of the first
    instant with no force on the tip, ``z_s0 + min(f_d(0), 0) / k_a``
    (docs/theory.md section 8.4), within the travel. A demand that starts at
    or above zero starts touching the surface; a negative one (a retraction
    by |f_d| / k_a, e.g. before an approach at a ramp) starts that far off
    it, an exact equilibrium of the free cantilever."""
    a0 = zs0 + min(fd0, 0.0) / p.reference.assumed_stiffness
    return float(np.clip(a0, *p.stage.travel))


def _blocks(p: LoopProblem, zs0: float, a0: float):
    """The loop kernel's actuator, contact and reference records (``a0`` the
    stage's start, to which the estimators' base input is referred)."""
    stage, sample, reference = p.stage, p.sample, p.reference
    ag, bb, gg = stage.hysteresis_parameters()
    # every scalar a float, whatever the user gave: one compiled signature
    act = kloop.Actuator(gain=float(stage.gain), u_lo=float(stage.voltage_limits[0]),
                         u_hi=float(stage.voltage_limits[1]),
                         travel_lo=float(stage.travel[0]), travel_hi=float(stage.travel[1]),
                         bw_alpha_g=float(ag), bw_beta=float(bb), bw_gamma=float(gg))
    builtin = sample.code != CALLABLE
    sp = sample.parameters() if builtin else np.zeros(2)
    contact = kloop.Contact(law=int(sample.code) if builtin else 0, p0=float(sp[0]),
                            p1=float(sp[1]))
    ref = kloop.Reference(k_c=float(p.sensor.stiffness),
                          k_assumed=float(reference.assumed_stiffness),
                          omega_i=float(reference.integral_rate), surface=float(zs0),
                          tol_track=float(reference.tracking_tolerance), base_ref=float(a0))
    return act, contact, ref


def _recursion(estimator):
    """(the recursion the loop steps, the estimator's ``update`` or None).

    The estimator's own recursion (the same record its ``update`` steps), or
    one built from a duck-typed estimator's discrete_filter() and
    discrete_predictor() (without the latter it holds on a missing voltage);
    for a nonlinear estimator a placeholder, and its ``update`` is called."""
    filt = estimator.discrete_filter()
    own = getattr(estimator, "recursion", None)
    if isinstance(own, filters.Recursion):
        return own, None
    if filt is None:
        return filters.build(np.zeros((1, 1)), np.zeros((1, 2)), np.zeros((1, 1)),
                             np.zeros((1, 2)), form="dense")[0], estimator.update
    predictor = getattr(estimator, "discrete_predictor", None)
    pred = predictor() if predictor is not None else None
    p = None if pred is None else (pred.Ad, pred.Bd, pred.C, pred.D)
    return filters.build(filt.Ad, filt.Bd, filt.C, filt.D, predictor=p, form="dense")[0], None


def solve_loop(problem: LoopProblem) -> LoopRun:
    """Sample the plant (:func:`~piezocantilever.models.plant.loop_plant`), the
    sensors and the demand, and run the loop kernel
    (:func:`piezocantilever.kernels.loop.run_loop`) from rest at the desired
    advance of the first instant (:func:`_start_advance`): touching the
    surface with zero force, or off it for a negative demand."""
    p = problem
    t = np.arange(p.n_steps) * p.dt
    plant = loop_plant(p.sensor, p.stage, n_modes=p.numerics.plant_modes, h=p.dt / p.n_sub)
    sensors, sig_v, sig_a = _sensors(p, t, p.stage)
    demand = _demand(p, t)
    zs0 = float(demand.zs[0])
    a0 = _start_advance(p, zs0, float(demand.fd[0]))
    u0 = a0 / p.stage.gain
    ctrl = p.controller.record(p.stage, dt=p.dt, integrator=u0)
    act, contact, ref = _blocks(p, zs0, a0)
    records = (kloop.plant_record(plant, p.n_sub, a0), act, contact, sensors, demand, ref)
    rec = kloop.Recording(*(np.zeros(p.n_steps) for _ in kloop.SIGNALS))
    est_rec, user_estimate = _recursion(p.estimator)
    t_run, c_run = time.perf_counter(), time.thread_time()
    if p.engine == "compiled":
        events = kloop.run_loop(*records, ctrl, est_rec, u0, rec)
    else:
        user_contact = p.sample.solve if p.sample.code == CALLABLE else None
        events = python(kloop.run_loop)(*records, ctrl, est_rec, u0, rec, user_estimate,
                                        p.controller_step, user_contact)
    t_run, c_run = time.perf_counter() - t_run, time.thread_time() - c_run
    return LoopRun(t=t, signals={"desired_force": demand.fd, **rec._asdict()},
                   events={name: int(v) for name, v in events._asdict().items()},
                   engine=p.engine, seconds=t_run, cpu_seconds=c_run, voltage_noise_rms=sig_v,
                   position_noise_rms=sig_a, surface_position=zs0)


def report_loop(problem: LoopProblem, run: LoopRun) -> LoopResult:
    """The :class:`~.result.LoopResult` of a run: the signals (NaN after a
    divergence, where the run stopped: the rest is not a result, and is said
    so) and the JSON-ready description of the set-up."""
    p = problem
    sig = run.signals
    k = run.events["diverged_step"]
    if k >= 0:
        for v in sig.values():
            v[k + 1:] = np.nan
    kind = getattr(p.trajectory, "kind", "csv")
    args = getattr(p.trajectory, "args", ())
    info = {"controller": p.controller.to_dict(), "estimator": p.estimator_name,
            "estimator_modes": p.numerics.estimator_modes,
            "plant_modes": p.numerics.plant_modes, "sample": p.sample.to_dict(),
            "rate_hz": p.acquisition.rate_hz, "substeps": p.n_sub,
            "duration_s": p.duration, "seed": p.seed, "engine": run.engine,
            "trajectory": getattr(p.trajectory, "spec", ""), "trajectory_kind": kind,
            "step_time": args[1] if kind == "step" and len(args) > 1 else 0.0,
            "assumed_stiffness_n_per_m": p.reference.assumed_stiffness,
            "integral_rate_rad_s": p.reference.integral_rate,
            "hysteresis": p.stage.hysteresis is not None,
            "voltage_noise_rms_v": run.voltage_noise_rms,
            "position_noise_rms_m": run.position_noise_rms,
            "surface_position_m": run.surface_position, "loop_seconds": run.seconds,
            "loop_cpu_seconds": run.cpu_seconds,
            "external_controller": p.controller_step is not None}
    return LoopResult(t=run.t, signals=sig, events=dict(run.events), info=info)
