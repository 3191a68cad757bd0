"""The closed force loop of the paper's Fig. 4 (docs/theory.md section 8), as one
deterministic, seeded simulation: :func:`simulate_loop`.

Sign convention
---------------
As in docs/theory.md section 8.1: the axis points from the sample toward
the cantilever. The contact force on the tip is f >= 0 along +w
(docs/theory.md section 2). The stage *advance* toward the sample is
``a = -S`` (S the base displacement of section 2), so

* the indentation is ``d = a - w_L - z_s`` (z_s the surface position along
  the advance; the paper writes it S - w_L, its S being the advance),
* the beam's base-acceleration input is ``S'' = -a''``,
* a contact gives V_o > 0 (the preset's resistor offset is positive: in
  tension under positive tip force),
* the estimators receive ``base = -(a_meas - a_meas(0))``: S of section 2,
  referred to its start (only S'' acts on the beam, so the offset is free).

Blocks and sampling
-------------------
plant
    The cantilever is DPM-n_p (static-correction realisation: classical
    modal states, residual flexibility as feed-through of the voltage and
    the tip deflection), with n_p larger than the estimator's n; the stage
    is the second-order model of :mod:`.stage`. Both are one linear system
    (:mod:`.plant`), coupled through S'' = -a''. It is integrated exactly
    over sub-steps of at most ``plant_step`` inside each controller period
    (docs/theory.md section 8.7): the amplifier drive g_s u - h is held (ZOH;
    the Bouc-Wen state changes only when u jumps,
    :func:`piezocantilever.kernels.loop.bouc_wen_jump`), the contact force is
    linear over the sub-step and solved implicitly at its end from the sample
    law (:meth:`.sample.Sample.solve`). Free flight is exact; contact is
    second-order accurate in the sub-step, and unconditionally stable for a
    passive contact. Hard stops clip the advance at the end of a sub-step and
    stop the stage (an inelastic stop; its impulse on the beam base is not
    modelled). The cantilever's reaction on the (much heavier) stage is
    neglected.
sensors
    V_o and the advance are sampled at the controller rate with white
    Gaussian noise (V_o: the bridge's Johnson density e_n, variance
    e_n^2 / (2 dt); advance: the position sensor's rms) and quantised
    (ADC step). A missing sample (a dropout, NaN) reaches the estimator as
    NaN and is handled as a standalone estimator handles it
    (:mod:`piezocantilever.kernels.filters`): a missing voltage runs the
    prediction step where the estimator has one (the Kalman filter, without
    a measurement update), else the estimate is held; a missing position
    holds the estimate and puts the controller in its safe state: the
    command is held, nothing integrates, the observers wait (docs/theory.md
    section 14.3; the same for a non-finite demand). Both are counted and
    flagged in ``dropout``, the safe state in ``safe_hold``
    (docs/theory.md section 8.8).
estimator, observer, controller
    Any force estimator of :mod:`piezocantilever.estimation`; the desired
    motion block, MRC-PE with its observers, or PI (:mod:`.controllers`).
    The amplifier clips u to its range (counted; MRC-PE uses the clipped u
    in its perturbation estimate, PI stops integrating).

The sample rate matters: below about 50 kHz both the force estimate (the
cantilever's first mode lies far above the Nyquist frequency) and the MRC-PE
design (:func:`.controllers.design_mrcpe`) degrade; ``benchmarks/bench_loop.py
--rates`` prints the tracking error against the rate.

Engines: one loop body, :func:`piezocantilever.kernels.loop.run_loop`.
``"compiled"`` runs it compiled (numba) for the built-in samples and linear
estimators; ``"python"`` runs the same function uncompiled with Python
callables for a user's sample law, a nonlinear estimator or an external
``controller_step``. ``"auto"`` picks the first that applies.
"""

from __future__ import annotations

import math
import time

import numpy as np

from ..errors import LoopError
from ..parameters import Sensor
from ..readout.noise import bridge_johnson_density
from ..kernels import filters
from ..kernels import loop as kloop
from .config import Acquisition, Faults
from .controllers import MRCPE, PI, ForceReference, make_controller
from .plant import row_compressed, sample_plant
from .result import LoopResult
from .sample import CALLABLE, Sample, Surface
from .stage import Stage
from .trajectory import load_trajectory

__all__ = ["simulate_loop", "loop_estimator"]


def _records(plant, *, n_sub, stage, sample, sensor, reference, v_noise, a_noise, v_lsb,
             drop_v, drop_a, fd, fd1, fd2, zs, zsd):
    """The loop kernel's records (:mod:`piezocantilever.kernels.loop`) of one run:
    plant, actuator, contact, sensors, demand, reference."""
    ptr, idx, val = row_compressed(plant.Phi, plant.A)
    # unsigned indices: the compiled loop then needs no negative-index wraparound
    P = kloop.Plant(p_ptr=ptr.astype(np.uint64), p_idx=idx.astype(np.uint64), p_val=val,
                    gv=plant.gv, g0=plant.g0, g1=plant.g1, cV=plant.cV, DV=float(plant.DV),
                    cW=plant.cW, DW=float(plant.DW), cWd=plant.cWd,
                    iW=np.flatnonzero(plant.cW).astype(np.uint64),
                    iWd=np.flatnonzero(plant.cWd).astype(np.uint64), alpha=float(plant.alpha),
                    beta=float(plant.beta), h=float(plant.h), n_sub=int(n_sub), ia=int(plant.ia),
                    iad=int(plant.iad))
    ag, bb, gg = stage.hysteresis_parameters()
    # every scalar a float, whatever the user gave: one compiled signature
    act = kloop.Actuator(gain=float(stage.gain), u_lo=float(stage.voltage_limits[0]),
                         u_hi=float(stage.voltage_limits[1]),
                         travel_lo=float(stage.travel[0]), travel_hi=float(stage.travel[1]),
                         bw_alpha_g=float(ag), bw_beta=float(bb),
                         bw_gamma=float(gg))
    sp = sample.parameters() if sample.code != CALLABLE else np.zeros(2)
    contact = kloop.Contact(law=int(sample.code) if sample.code != CALLABLE else 0,
                            p0=float(sp[0]), p1=float(sp[1]))
    sensors = kloop.Sensors(v_noise=v_noise, a_noise=a_noise, v_lsb=float(v_lsb),
                            a_lsb=float(stage.sensor.resolution), drop_v=drop_v,
                            drop_a=drop_a)
    demand = kloop.Demand(fd=fd, fd1=fd1, fd2=fd2, zs=zs, zsd=zsd)
    ref = kloop.Reference(k_c=float(sensor.stiffness),
                          k_assumed=float(reference.assumed_stiffness),
                          omega_i=float(reference.integral_rate), surface=float(zs[0]),
                          tol_track=float(reference.tracking_tolerance),
                          base_ref=float(zs[0]))
    return P, act, contact, sensors, demand, ref


def _recursion(estimator, filt, pred):
    """The recursion the loop steps: the estimator's own one (the same record
    its ``update`` steps), or one built from a duck-typed estimator's
    discrete_filter() and discrete_predictor(); a placeholder for a nonlinear
    estimator (its ``update`` is called)."""
    own = getattr(estimator, "recursion", None)
    if isinstance(own, filters.Recursion):
        return own
    if filt is None:
        return filters.build(np.zeros((1, 1)), np.zeros((1, 2)), np.zeros((1, 1)),
                             np.zeros((1, 2)), form="dense")[0]
    p = None if pred is None else (pred.Ad, pred.Bd, pred.C, pred.D)
    return filters.build(filt.Ad, filt.Bd, filt.C, filt.D, predictor=p, form="dense")[0]


def _windows_mask(t: np.ndarray, windows) -> np.ndarray:
    mask = np.zeros(t.shape, dtype=np.bool_)
    for a, b in windows:
        mask |= (t >= a) & (t < b)
    return mask


def loop_estimator(name, sensor, *, dt, n_modes, voltage_sigma_density, position_rms):
    """The estimator ``name`` as :func:`simulate_loop` builds it (base position
    input; the Kalman filter designed for the nominal sensor noise): what an
    export of the loop's controller reads."""
    from ..estimation import make_estimator
    if name == "kalman":
        # designed for the nominal sensor noise (a fault that scales the noise is
        # then a noise the filter did not expect, as in an experiment)
        return make_estimator("kalman", sensor, dt=dt, n_modes=n_modes, base_input="position",
                              bandwidth_hz=min(20e3, 0.2 / dt),
                              voltage_noise_density=max(voltage_sigma_density, 1e-12),
                              base_noise_std=max(position_rms, 1e-13))
    return make_estimator(name, sensor, dt=dt, n_modes=n_modes, base_input="position")


def simulate_loop(sensor: Sensor, *, sample: Sample, trajectory, duration: float,
                  controller="mrcpe", estimator="kalman", stage: Stage | None = None,
                  surface: Surface | None = None, reference: ForceReference | None = None,
                  rate_hz: float = 100e3, plant_modes: int = 8, estimator_modes: int = 4,
                  plant_step: float = 1e-6, acquisition: Acquisition | None = None,
                  faults: Faults | None = None, seed: int = 0,
                  engine: str = "auto", controller_step=None) -> LoopResult:
    """Simulate the force loop of Fig. 4 (module docstring for the model).

    Parameters
    ----------
    sensor : Sensor
        The cantilever (its DPM-``plant_modes`` is the plant).
    sample : Sample
        The true sample (:mod:`.sample`).
    trajectory : Signal, TabulatedTrajectory or str
        Desired force f_d(t) [N]; a string goes through :func:`load_trajectory`.
    duration : float
        Length of the run [s].
    controller : {"mrcpe", "pi"} or MRCPE or PI
        Stage controller; by name it is designed for the stage and rate.
    estimator : str or ForceEstimator
        Force estimator by name (``make_estimator``) or an instance built
        for dt = 1 / rate_hz with ``base_input="position"``. An instance is
        reset, then stepped by the loop itself (a linear estimator's
        ``recursion``), so that it holds the state of the run's end.
    stage : Stage, optional
        Default :func:`.stage.p753_like` (with hysteresis).
    surface : Surface, optional
        Default: surface at 2 um of advance, no drift.
    reference : ForceReference, optional
        Default: the sample's own stiffness at 100 nN as k_a (a controller
        that knows its sample), omega_I = 2 pi 20 rad/s.
    rate_hz : float
        Controller rate [Hz], 1 kHz to 1 MHz (10-100 kHz intended).
    plant_modes, estimator_modes : int
        Modes of the plant's DPM and of the estimator's model;
        ``plant_modes`` must exceed ``estimator_modes`` for the DPM-based
        estimators unless they are equal on purpose.
    plant_step : float
        Largest plant sub-step [s].
    acquisition : Acquisition, optional
    faults : Faults, optional
    seed : int
        Seed of the sensor noise (numpy ``default_rng``).
    engine : {"auto", "compiled", "python"}
    controller_step : callable, optional
        Software in the loop: ``controller_step(voltage_measured,
        position_measured, fd, fd1, fd2) -> (u, f_hat)`` is called once per
        controller period, in place of the estimator step and the control
        law, with the sampled (noisy, quantised) V_o [V] and advance [m],
        NaN where the sample is missing (it holds them itself), and f_d,
        f_d', f_d'' [N, N/s, N/s^2]; it returns the clipped command u [V]
        and its force estimate [N], which the loop applies and records. The
        loop's own desired-motion block and observers still run on its
        f_hat, for the recorded ``base_desired``, velocity and acceleration
        estimates and the event counts; a command at a limit of the
        amplifier counts as clipped. Runs the python engine.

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
    if not isinstance(sensor, Sensor):
        raise LoopError(f"sensor must be a Sensor, got {type(sensor).__name__}")
    if not isinstance(sample, Sample):
        raise LoopError(f"sample must be a Sample, got {type(sample).__name__}")
    if not (isinstance(duration, (int, float)) and math.isfinite(duration) and duration > 0):
        raise LoopError(f"duration = {duration!r} s must be positive and finite")
    if not (isinstance(rate_hz, (int, float)) and 1e3 <= rate_hz <= 1e6):
        raise LoopError(f"rate_hz = {rate_hz!r} Hz must lie in [1 kHz, 1 MHz]")
    for nm, v in (("plant_modes", plant_modes), ("estimator_modes", estimator_modes)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
            raise LoopError(f"{nm} = {v!r} must be an integer >= 1")
    if not (math.isfinite(plant_step) and plant_step > 0):
        raise LoopError(f"plant_step = {plant_step!r} s must be positive")
    if engine not in ("auto", "compiled", "python"):
        raise LoopError(f"engine = {engine!r} must be 'auto', 'compiled' or 'python'")
    stage = stage or Stage()
    surface = surface or Surface()
    acquisition = acquisition or Acquisition()
    faults = faults or Faults()
    if isinstance(trajectory, str):
        trajectory = load_trajectory(trajectory, duration=duration)
    if reference is None:
        reference = ForceReference(assumed_stiffness=sample.nominal_stiffness(100e-9))
    dt = 1.0 / rate_hz
    n_steps = int(round(duration * rate_hz))
    if n_steps < 2:
        raise LoopError(f"duration {duration!r} s holds fewer than 2 controller periods")
    n_sub = max(1, int(math.ceil(dt / plant_step - 1e-9)))
    h = dt / n_sub
    t = np.arange(n_steps) * dt
    plant = sample_plant(sensor, stage, n_modes=int(plant_modes), h=h)

    # sensors
    # one stream per sensor, so that runs of any length share their noise prefix
    rng_v = np.random.default_rng([seed, 0])
    rng_a = np.random.default_rng([seed, 1])
    en = bridge_johnson_density(sensor) if acquisition.voltage_noise_density is None \
        else acquisition.voltage_noise_density
    scale = faults.noise_scale if acquisition.noise else 0.0
    sig_v = en * math.sqrt(1.0 / (2 * dt)) * scale
    sig_a = stage.sensor.noise_rms * scale
    v_noise = rng_v.standard_normal(n_steps) * sig_v
    a_noise = rng_a.standard_normal(n_steps) * sig_a
    mask = _windows_mask(t, faults.dropouts)
    drop_v = mask if faults.dropout_sensor in ("voltage", "both") else np.zeros_like(mask)
    drop_a = mask if faults.dropout_sensor in ("position", "both") else np.zeros_like(mask)

    # trajectory, surface
    fd = np.asarray(trajectory(t), float)
    fd1 = np.asarray(trajectory(t, 1), float)
    fd2 = np.asarray(trajectory(t, 2), float)
    if not (np.all(np.isfinite(fd)) and np.all(np.isfinite(fd1)) and np.all(np.isfinite(fd2))):
        raise LoopError("the force trajectory is not finite over the run")
    ts = np.arange(n_steps * n_sub + 1) * h
    zs, zsd = surface.at(ts)
    zs, zsd = np.ascontiguousarray(zs, float), np.ascontiguousarray(zsd, float)

    # estimator
    est_name = estimator if isinstance(estimator, str) else getattr(estimator, "name", "custom")
    if isinstance(estimator, str):
        estimator = loop_estimator(estimator, sensor, dt=dt, n_modes=int(estimator_modes),
                                    voltage_sigma_density=en,
                                    position_rms=stage.sensor.noise_rms)
    if abs(getattr(estimator, "dt", dt) - dt) > 1e-12 * dt:
        raise LoopError(f"estimator sample time {estimator.dt!r} s differs from the "
                        f"controller period {dt!r} s")
    estimator.reset()
    filt = estimator.discrete_filter()
    # a duck-typed user estimator may have no prediction step: it then holds
    predictor = getattr(estimator, "discrete_predictor", None)
    pred = predictor() if filt is not None and predictor is not None else None

    # controller
    if isinstance(controller, str):
        controller = make_controller(controller, stage, dt=dt)
    if not isinstance(controller, (MRCPE, PI)):
        raise LoopError(f"controller must be 'mrcpe', 'pi', MRCPE or PI; got {controller!r}")

    # initial state: at rest, tip touching the surface with zero force
    x0 = np.zeros(plant.Phi.shape[0])
    x0[plant.ia] = zs[0]
    u0 = zs[0] / stage.gain
    lo_v, hi_v = stage.voltage_limits
    if not lo_v <= u0 <= hi_v or not stage.travel[0] <= zs[0] <= stage.travel[1]:
        raise LoopError(f"surface position {zs[0]!r} m is outside the stage's reach")
    ctrl = controller.record(stage, dt=dt, integrator=u0)

    use_compiled = engine == "compiled" or (
        engine == "auto" and sample.code != CALLABLE and filt is not None
        and controller_step is None)
    if use_compiled and controller_step is not None:
        raise LoopError("an external controller_step runs in the python engine only")
    if use_compiled and (sample.code == CALLABLE or filt is None):
        raise LoopError("the compiled engine needs a built-in sample and a linear estimator "
                        "(discrete_filter() is None or the sample is a callable); use "
                        "engine='python'")
    records = _records(plant, n_sub=n_sub, stage=stage, sample=sample, sensor=sensor,
                       reference=reference, v_noise=v_noise, a_noise=a_noise,
                       v_lsb=acquisition.voltage_lsb, drop_v=drop_v, drop_a=drop_a,
                       fd=fd, fd1=fd1, fd2=fd2, zs=zs, zsd=zsd)
    rec = kloop.Recording(*(np.zeros(n_steps) for _ in kloop.SIGNALS))
    est_rec = _recursion(estimator, filt, pred)
    t_run = time.perf_counter()
    c_run = time.thread_time()
    if use_compiled:
        events = kloop.run_loop(*records, ctrl, est_rec, x0, u0, rec, work=n_steps)
        engine_used = "compiled"
    else:
        user_estimate = estimator.update if filt is None else None
        user_contact = sample.solve if sample.code == CALLABLE else None
        events = kloop.run_loop.python(*records, ctrl, est_rec, x0, u0, rec,
                                       user_estimate, controller_step, user_contact)
        engine_used = "python"
    t_run = time.perf_counter() - t_run
    c_run = time.thread_time() - c_run
    sig = {"desired_force": fd, **rec._asdict()}
    ev = {name: int(v) for name, v in events._asdict().items()}
    if ev["diverged_step"] >= 0:
        # the run stopped there: the rest is not a result, and is said so
        k = ev["diverged_step"]
        for v in sig.values():
            v[k + 1:] = np.nan
    info = {"controller": controller.to_dict(), "estimator": est_name,
            "estimator_modes": int(estimator_modes), "plant_modes": int(plant_modes),
            "sample": sample.to_dict(), "rate_hz": float(rate_hz), "substeps": n_sub,
            "duration_s": float(duration), "seed": int(seed), "engine": engine_used,
            "trajectory": getattr(trajectory, "spec", ""),
            "trajectory_kind": getattr(trajectory, "kind", "csv"),
            "step_time": (trajectory.args[1] if getattr(trajectory, "kind", "") == "step"
                          and len(trajectory.args) > 1 else 0.0),
            "assumed_stiffness_n_per_m": reference.assumed_stiffness,
            "integral_rate_rad_s": reference.integral_rate,
            "hysteresis": stage.hysteresis is not None,
            "voltage_noise_rms_v": sig_v, "position_noise_rms_m": sig_a,
            "surface_position_m": float(zs[0]), "loop_seconds": t_run,
            "loop_cpu_seconds": c_run,
            "external_controller": controller_step is not None}
    return LoopResult(t=t, signals=sig, events=ev, info=info)
