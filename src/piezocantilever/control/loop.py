"""The closed force loop of the paper's Fig. 4 (docs/theory.md section 8), as one
deterministic, seeded simulation: :func:`simulate_loop`.

Sign convention
---------------
The axis points from the sample toward the cantilever. The contact force on
the tip is f >= 0 along +w (docs/theory.md section 2). The stage *advance* toward
the sample is ``a = -S`` (S the base displacement of section 2), so

* the indentation is ``d = a - w_L - z_s`` (z_s the surface position along
  the advance; docs/theory.md section 8 writes it S - w_L),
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
    is the second-order model of :mod:`.stage`. Both are one linear system,
    coupled through S'' = -a''. It is integrated exactly (matrix exponential)
    over sub-steps of at most ``plant_step`` inside each controller period:
    the amplifier drive g_s u - h is held (ZOH; the Bouc-Wen state changes
    only when u jumps, :func:`.stage.bouc_wen_jump`), the contact force is
    interpolated linearly over the sub-step (first-order hold) and solved
    implicitly at its end from the sample law (:meth:`.sample.Sample.solve`).
    Free flight is exact; contact is second-order accurate in the sub-step,
    and unconditionally stable for a passive contact. Hard stops clip the
    advance at the end of a sub-step and stop the stage (an inelastic stop;
    its impulse on the beam base is not modelled). The cantilever's
    reaction on the (much heavier) stage is neglected.
sensors
    V_o and the advance are sampled at the controller rate with white
    Gaussian noise (V_o: the bridge's Johnson density e_n, variance
    e_n^2 / (2 dt); advance: the position sensor's rms) and quantised
    (ADC step). A missing voltage sample (a dropout, NaN) runs the estimator's
    prediction step where it has one (the Kalman filter, without a
    measurement update), else the last valid sample is held; a missing
    position sample is held. Both are counted and flagged in ``dropout``.
estimator, observer, controller
    Any force estimator of :mod:`piezocantilever.estimation`; the desired
    motion block, MRC-PE with its observers, or PI (:mod:`.controllers`).
    The amplifier clips u to its range (counted; MRC-PE uses the clipped u
    in its perturbation estimate, PI stops integrating).

Sample rate
-----------
Measured on the study's case (PRC-400 preset, 5 N/m spring, 3 kHz stage
with hysteresis, 10 Hz sine, DPM-4 Kalman estimate), relative RMS error of
the true force for MRC-PE / PI: 0.35 / 13 % at 100 kHz, 0.63 / 13 % at
50 kHz, 11 / 9 % at 20 kHz, 65 / 239 % at 10 kHz. Below about 50 kHz both
the force estimate (the cantilever's first mode, 30 kHz free and about
64 kHz in contact, lies far above the Nyquist frequency) and the MRC-PE
design (:func:`.controllers.design_mrcpe`) degrade: the loop runs at 10 kHz
but is not useful there.

Engines: ``"compiled"`` (:mod:`._kernel`, numba) for the built-in samples and
linear estimators; ``"python"``, the same loop in plain Python, which also
runs user callables and nonlinear estimators. ``"auto"`` picks the first
that applies.
"""

from __future__ import annotations

import math
import time

import numpy as np

from ..errors import LoopError
from ..parameters import Sensor
from ..readout.noise import bridge_johnson_density
from . import _kernel
from .config import Acquisition, Faults
from .controllers import MRCPE, PI, ForceReference, ObserverGains, make_controller
from .plant import row_compressed, sample_plant
from .result import LoopResult
from .sample import CALLABLE, Sample, Surface
from .stage import Stage
from .trajectory import load_trajectory

__all__ = ["simulate_loop"]


def _windows_mask(t: np.ndarray, windows) -> np.ndarray:
    mask = np.zeros(t.shape, dtype=np.bool_)
    for a, b in windows:
        mask |= (t >= a) & (t < b)
    return mask


def _make_estimator(name, sensor, *, dt, n_modes, voltage_sigma_density, position_rms):
    from ..estimation import make_estimator
    if name == "kalman":
        # designed for the nominal sensor noise (a fault that scales the noise is
        # then a noise the filter did not expect, as in an experiment)
        return make_estimator("kalman", sensor, dt=dt, n_modes=n_modes, base_input="position",
                              bandwidth_hz=min(20e3, 0.2 / dt),
                              voltage_noise_density=max(voltage_sigma_density, 1e-12),
                              base_noise_std=max(position_rms, 1e-13), warn_nyquist=False)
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
        for dt = 1 / rate_hz with ``base_input="position"``.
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
        estimator = _make_estimator(estimator, sensor, dt=dt, n_modes=int(estimator_modes),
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
    cp = controller.parameters(stage)
    ctrl_code = _kernel.MRCPE if isinstance(controller, MRCPE) else _kernel.PI
    if ctrl_code == _kernel.PI:
        # the PI does not use them; they give the recorded velocity and
        # acceleration estimates (double pole at 0.4 / dt)
        obs = ObserverGains.from_bandwidth(0.4 / dt, 1.0)
        obs2 = ObserverGains.from_bandwidth(0.4 / dt, 1e4)
        cp[4:10] = (obs.k0, obs.k1, obs.k2, obs2.k0, obs2.k1, obs2.k2)
        cp[10:12] = (2 * stage.damping_ratio * stage.omega, stage.omega ** 2)

    # initial state: at rest, tip touching the surface with zero force
    x0 = np.zeros(plant.Phi.shape[0])
    x0[plant.ia] = zs[0]
    u0 = zs[0] / stage.gain
    if ctrl_code == _kernel.PI:
        cp[2] = u0
    lo_v, hi_v = stage.voltage_limits
    if not lo_v <= u0 <= hi_v or not stage.travel[0] <= zs[0] <= stage.travel[1]:
        raise LoopError(f"surface position {zs[0]!r} m is outside the stage's reach")
    ag, bb, gg = stage.hysteresis_parameters()
    base_ref = float(zs[0])

    use_compiled = engine == "compiled" or (
        engine == "auto" and sample.code != CALLABLE and filt is not None
        and controller_step is None)
    if use_compiled and controller_step is not None:
        raise LoopError("an external controller_step runs in the python engine only")
    if use_compiled and (sample.code == CALLABLE or filt is None):
        raise LoopError("the compiled engine needs a built-in sample and a linear estimator "
                        "(discrete_filter() is None or the sample is a callable); use "
                        "engine='python'")
    rec = np.zeros((len(_kernel.REC_NAMES), n_steps))
    events = np.zeros(len(_kernel.EVENT_NAMES), dtype=np.int64)
    sp = sample.parameters() if sample.code != CALLABLE else np.zeros(2)
    common = dict(plant=plant, zs=zs, zsd=zsd, stage=stage, sample=sample, v_noise=v_noise,
                  a_noise=a_noise, v_lsb=acquisition.voltage_lsb,
                  a_lsb=stage.sensor.resolution, drop_v=drop_v, drop_a=drop_a,
                  base_ref=base_ref, fd=fd, fd1=fd1, fd2=fd2, k_c=sensor.stiffness,
                  reference=reference, ctrl_code=ctrl_code, cp=cp, x0=x0, u0=u0, rec=rec,
                  events=events)
    t_run = time.perf_counter()
    if use_compiled:
        Ae = np.ascontiguousarray(filt.Ad, float)
        Be = np.ascontiguousarray(filt.Bd, float)
        ce = np.ascontiguousarray(filt.C[0], float)
        de = np.ascontiguousarray(filt.D[0], float)
        pd = pred if pred is not None else filt
        Ap = np.ascontiguousarray(pd.Ad, float)
        Bp = np.ascontiguousarray(pd.Bd, float)
        cpr = np.ascontiguousarray(pd.C[0], float)
        dpr = np.ascontiguousarray(pd.D[0], float)
        _kernel.run_loop(plant.Phi, *row_compressed(plant.Phi, plant.A), plant.gv, plant.g0,
                         plant.g1, plant.cV, plant.DV,
                         plant.cW, plant.DW, plant.cWd, plant.alpha, plant.beta, n_sub, h,
                         plant.ia, plant.iad, stage.travel[0], stage.travel[1], zs, zsd,
                         stage.gain, lo_v, hi_v, ag, bb, gg, sample.code, sp[0], sp[1],
                         v_noise, a_noise, acquisition.voltage_lsb, stage.sensor.resolution,
                         drop_v, drop_a, Ae, Be, ce, de, pred is not None, Ap, Bp, cpr,
                         dpr, base_ref, fd, fd1, fd2,
                         sensor.stiffness, reference.assumed_stiffness,
                         reference.integral_rate, float(zs[0]),
                         reference.tracking_tolerance, ctrl_code, cp, x0, u0,
                         rec, events)
        engine_used = "compiled"
    else:
        _python_loop(n_sub=n_sub, estimator=estimator, filt=filt, pred=pred,
                     controller_step=controller_step, **common)
        engine_used = "python"
    t_run = time.perf_counter() - t_run
    sig = {name: rec[i] for i, name in enumerate(_kernel.REC_NAMES)}
    sig = {"desired_force": fd, **sig}
    ev = {name: int(events[i]) for i, name in enumerate(_kernel.EVENT_NAMES)}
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
            "external_controller": controller_step is not None}
    return LoopResult(t=t, signals=sig, events=ev, info=info)


def _python_loop(*, plant, n_sub, zs, zsd, stage, sample, v_noise, a_noise, v_lsb, a_lsb,
                 drop_v, drop_a, estimator, filt, pred=None, base_ref, fd, fd1, fd2, k_c,
                 reference, ctrl_code, cp, x0, u0, rec, events, controller_step=None):
    """The loop of :func:`._kernel.run_loop` in plain Python, statement for
    statement. A linear estimator (``filt``, its DiscreteModel) runs with
    numpy; otherwise the estimator's ``update`` is called. The contact,
    hysteresis and observer steps are the interpreted versions
    (``py_func``) of the compiled functions, so that nothing compiled
    remains in the loop for built-in samples and linear estimators."""
    P = plant
    h_sub = P.h
    dt = h_sub * n_sub
    N = P.Phi.shape[0]
    ia, iad = P.ia, P.iad
    travel_lo, travel_hi = stage.travel
    u_lo, u_hi = stage.voltage_limits
    bw = stage.hysteresis_parameters()
    k_assumed, omega_i = reference.assumed_stiffness, reference.integral_rate
    tol_track = reference.tracking_tolerance
    surface_est = float(zs[0])
    jump = _kernel.bouc_wen_jump.py_func if hasattr(_kernel.bouc_wen_jump, "py_func") \
        else _kernel.bouc_wen_jump
    from ..estimation._kernels import vso_run
    vso_py = vso_run.py_func
    q1 = np.empty(1)
    o1 = np.empty((1, 2))

    def vso(state, q, dt, k0, k1, k2):
        q1[0] = q
        vso_py(q1, state, dt, k0, k1, k2, o1)
        return o1[0, 1]
    if sample.code == CALLABLE:
        solve = sample.solve
    else:
        sp = sample.parameters()
        solve_c = _kernel.solve_contact.py_func

        def solve(ds, rs, al, be):
            return solve_c(sample.code, sp[0], sp[1], ds, rs, al, be)
    if filt is not None:
        Ae, Be, ce, de = filt.Ad, filt.Bd, filt.C[0], filt.D[0]
        xe = np.zeros(Ae.shape[0])
    if pred is not None:
        Ap, Bp, cpr, dpr = pred.Ad, pred.Bd, pred.C[0], pred.D[0]
    x = x0.copy()
    obs1 = np.zeros(2)
    obs2 = np.zeros(2)
    f = 0.0
    u = u0
    h = 0.0
    z_int = 0.0
    v_hold = 0.0
    a_hold = x[ia]
    obs1[0] = x[ia]
    in_contact = False
    for k in range(fd.shape[0]):
        vtrue = P.DV * f + float(P.cV @ x)
        wl = P.DW * f + float(P.cW @ x)
        a_true = x[ia]
        vm = vtrue + v_noise[k]
        if v_lsb > 0.0:
            vm = v_lsb * math.floor(vm / v_lsb + 0.5)
        am = a_true + a_noise[k]
        if a_lsb > 0.0:
            am = a_lsb * math.floor(am / a_lsb + 0.5)
        drop = 0.0
        v_missing = drop_v[k] or not math.isfinite(vm)
        if v_missing:
            vm = v_hold
            events[2] += 1
            drop = 1.0
        else:
            v_hold = vm
        a_missing = drop_a[k] or not math.isfinite(am)
        if a_missing:
            am = a_hold
            events[3] += 1
            drop = 1.0
        else:
            a_hold = am
        sb = -(am - base_ref)
        if controller_step is not None:
            u_ext, fh = controller_step(math.nan if v_missing else vm,
                                        math.nan if a_missing else am, fd[k], fd1[k], fd2[k])
            fh = float(fh)
        elif filt is not None and v_missing and pred is not None:
            fh = float(dpr[1] * sb + cpr @ xe)
            xe = Ap @ xe + Bp[:, 1] * sb
        elif filt is not None:
            fh = float(de[0] * vm + de[1] * sb + ce @ xe)
            xe = Ae @ xe + Be[:, 0] * vm + Be[:, 1] * sb
        else:
            fh = float(estimator.update(vm, sb))
        comp = 1.0 / k_assumed + 1.0 / k_c
        a_d = surface_est + fd[k] / k_assumed + fh / k_c + z_int
        clamp = False
        if a_d > travel_hi:
            a_d = travel_hi
            clamp = True
        elif a_d < travel_lo:
            a_d = travel_lo
            clamp = True
        a_d1 = fd1[k] * comp
        a_d2 = fd2[k] * comp
        ferr = fd[k] - fh
        sat_prev = (u >= u_hi and ferr > 0.0) or (u <= u_lo and ferr < 0.0)
        if clamp or sat_prev or abs(am - a_d) > tol_track:
            events[7] += 1
        else:
            z_int += dt * omega_i * ferr / k_assumed
        vel = vso(obs1, am, dt, cp[4], cp[5], cp[6])
        accel = vso(obs2, vel, dt, cp[7], cp[8], cp[9])
        u_prev = u
        if controller_step is not None:
            u = float(u_ext)
            if u >= u_hi or u <= u_lo:
                events[0] += 1
        elif ctrl_code == _kernel.MRCPE:
            lam = cp[0]
            e = am - a_d
            ed = vel - a_d1
            s = ed + lam * e
            fn = -cp[10] * vel - cp[11] * am
            psi = accel - fn - cp[3] * u_prev
            sat = min(max(s / cp[2], -1.0), 1.0)
            u = (a_d2 - fn - psi - lam * ed - cp[1] * sat) / cp[3]
        else:
            e = a_d - am
            ui = cp[2] + dt * cp[1] * e
            u = cp[0] * e + ui
            if not ((u > u_hi and e > 0.0) or (u < u_lo and e < 0.0)):
                cp[2] = ui
        if u > u_hi:
            u = u_hi
            events[0] += 1
        elif u < u_lo:
            u = u_lo
            events[0] += 1
        if not math.isfinite(u):
            u = u_prev
        h = jump(h, u - u_prev, *bw)
        v_drive = stage.gain * u - h
        rec[:, k] = (f, fh, a_true, am, u, wl, a_d, vm, h, drop, a_true - wl - zs[k * n_sub],
                     vel, accel, vtrue)
        if fd[k] > 0.0 and f <= 0.0:
            events[5] += 1
        for j in range(n_sub):
            m = k * n_sub + j
            xs = P.Phi @ x + P.gv * v_drive + P.g0 * f
            dstar = xs[ia] - zs[m + 1] - float(P.cW @ xs)
            rstar = xs[iad] - zsd[m + 1] + P.DW * f / h_sub - float(P.cWd @ xs)
            f_new = float(solve(dstar, rstar, P.alpha, P.beta))
            x = xs + P.g1 * f_new
            if in_contact and f_new <= 0.0 and fd[k] > 0.0:
                events[4] += 1
            in_contact = f_new > 0.0
            f = f_new
            if x[ia] > travel_hi:
                x[ia] = travel_hi
                if x[iad] > 0.0:
                    x[iad] = 0.0
                events[1] += 1
            elif x[ia] < travel_lo:
                x[ia] = travel_lo
                if x[iad] < 0.0:
                    x[iad] = 0.0
                events[1] += 1
        if not (math.isfinite(f) and math.isfinite(fh) and np.all(np.isfinite(x))):
            events[6] = k
            return
    events[6] = -1
