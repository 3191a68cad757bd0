"""The closed force loop, one body (numba, cached on disk; docs/theory.md section 8).

:func:`run_loop` runs the whole sampled loop of
:func:`piezocantilever.control.simulate_loop`: sensors, the force estimate
(a :class:`~piezocantilever.kernels.filters.Recursion`, the very one the
streaming estimator steps), the desired-motion block, the observers, the
MRC-PE or PI law, the hysteresis and the plant sub-steps with the implicit
contact (:func:`advance_plant`; the plant is one more filter recursion,
:func:`plant_record`), its inputs in the small records below. Run as Python
(``jit.python(run_loop)``) it takes Python callables for the estimator step,
the control law (software in the loop) or the contact law; compiled, each
branch is removed when its argument is None. The evaluation order is that of
docs/theory.md section 14.2: with sliding-mode terms a different order is a
different trajectory (section 10.5), hence one body. The equations are
documented with the Python objects (:mod:`piezocantilever.control`).
"""

from __future__ import annotations

import math
from collections import namedtuple
from typing import NamedTuple

import numpy as np

from ..contact import HERTZ, KELVIN_VOIGT, SPRING  # Contact.law: the laws' codes
from .controller import MRCPE, PI, controller_period
from .filters import MODAL, Recursion, build, dense_advance, modal_advance, step as filter_step
from .jit import kernel, python
from .observers import VSO

__all__ = ["MRCPE", "PI", "SPRING", "KELVIN_VOIGT", "HERTZ", "Plant", "Actuator",
           "Contact", "Sensors", "Demand", "Reference", "Controller", "Recording",
           "Events", "SIGNALS", "plant_record", "solve_contact", "bouc_wen_jump", "advance_plant",
           "run_loop"]


class Plant(NamedTuple):
    """The sampled stage + cantilever (:class:`piezocantilever.models.plant.LoopPlant`)
    as the one recursion of :mod:`.filters`: its sub-step in the predicted
    state p (:meth:`~piezocantilever.models.plant.LoopPlant.predicted`), in
    the realised coordinates s of :func:`.filters.build` (p = T s; the
    physical state is x = T s + g1 f), with the rows that read s."""

    recursion: Recursion  # inputs [drive, force]; y = [a, w_L] after the update
    slip: np.ndarray  # (N,) d'* + z_s' of s after the update (a rate-dependent law's input)
    slip_f: float  # its term per newton of the force the update took
    volt: np.ndarray  # (N,) the voltage of s
    volt_f: float  # its term per newton of the present force
    a_f: float  # the advance's term per newton of the present force (g1[ia])
    w_f: float  # the tip deflection's (cW g1 + DW)
    rate: np.ndarray  # (N,) the advance rate a' of s
    rate_f: float  # its term per newton of the present force
    stop_a: np.ndarray  # (N,) the s of a unit advance (T^-1 e_a)
    stop_ad: np.ndarray  # (N,) the s of a unit advance rate (T^-1 e_a')
    T: np.ndarray  # (N, N) p = T s
    alpha: float
    beta: float
    h: float  # sub-step [s]
    n_sub: int  # sub-steps per controller period


def plant_record(plant, n_sub: int, a0: float, *, form: str = "auto") -> Plant:
    """The :class:`Plant` of a :class:`~piezocantilever.models.plant.LoopPlant`
    with ``n_sub`` sub-steps a period, at rest at the advance ``a0`` [m] with
    no force: its predicted-state recursion in the one realisation
    (:func:`.filters.build` with ``form``, p = T s) and the rows that read
    x = T s + g1 f."""
    Ad, Bd, C, D, slip, slip_f = plant.predicted()
    rec, T = build(Ad, Bd, C, D, form=form)
    N = plant.Phi.shape[0]
    T = np.eye(N) if T is None else T
    stop = np.linalg.solve(T, np.eye(N)[:, [plant.ia, plant.iad]])
    g1 = plant.g1
    rec.x[:] = a0 * stop[:, 0]
    return Plant(recursion=rec, slip=slip @ T, slip_f=float(slip_f),
                 volt=plant.cV @ T, volt_f=float(plant.cV @ g1 + plant.DV),
                 a_f=float(g1[plant.ia]), w_f=float(plant.cW @ g1 + plant.DW),
                 rate=np.ascontiguousarray(T[plant.iad]), rate_f=float(g1[plant.iad]),
                 stop_a=stop[:, 0].copy(), stop_ad=stop[:, 1].copy(), T=T,
                 alpha=float(plant.alpha), beta=float(plant.beta), h=float(plant.h),
                 n_sub=int(n_sub))


class Actuator(NamedTuple):
    """Amplifier, travel and hysteresis of the stage."""

    gain: float  # g_s [m/V]
    u_lo: float  # [V]
    u_hi: float  # [V]
    travel_lo: float  # [m]
    travel_hi: float  # [m]
    bw_alpha_g: float  # Bouc-Wen alpha g_s [m/V] (0: no hysteresis)
    bw_beta: float  # [1/V]
    bw_gamma: float  # [1/V]


class Contact(NamedTuple):
    """A built-in sample law: SPRING (p0 = k), KELVIN_VOIGT (p0 = k, p1 = c),
    HERTZ (p0 = (4/3) E* sqrt(R))."""

    law: int
    p0: float
    p1: float


class Sensors(NamedTuple):
    """Sensor noise, ADC steps and dropout masks, each array (n_steps,)."""

    v_noise: np.ndarray  # [V]
    a_noise: np.ndarray  # [m]
    v_lsb: float  # [V], 0: not quantised
    a_lsb: float  # [m]
    drop_v: np.ndarray  # bool
    drop_a: np.ndarray  # bool


class Demand(NamedTuple):
    """Desired force and its derivatives (n_steps,) and the true surface at
    t = 0 and at the end of every sub-step (n_steps n_sub + 1,)."""

    fd: np.ndarray  # [N]
    fd1: np.ndarray  # [N/s]
    fd2: np.ndarray  # [N/s^2]
    zs: np.ndarray  # [m]
    zsd: np.ndarray  # [m/s]


class Reference(NamedTuple):
    """The desired-motion block (docs/theory.md section 8.4)."""

    k_c: float  # cantilever tip stiffness [N/m]
    k_assumed: float  # k_a [N/m]
    omega_i: float  # outer-integral crossover [rad/s]
    surface: float  # z_s0 [m]
    tol_track: float  # freeze z_I beyond this tracking error [m]
    base_ref: float  # stage position at t = 0 [m]: S = -(a - base_ref)


class Controller(NamedTuple):
    """The stage controller (docs/theory.md sections 8.5-8.6)."""

    law: int  # MRCPE or PI
    slope: float  # lambda [1/s]
    gain: float  # K [m/s^2]
    boundary: float  # Phi [m/s]
    b_hat: float  # [m/s^2/V]
    damp: float  # 2 zeta_s omega_s of f_n [1/s]
    omega_sq: float  # omega_s^2 of f_n [1/s^2]
    kp: float  # PI [V/m]
    ki: float  # PI [V/(m s)]
    integrator: float  # PI integrator at t = 0 [V]
    position: VSO  # observer a -> a'
    velocity: VSO  # observer a' -> a''


SIGNALS = ("true_force", "estimated_force", "base_position", "base_measured",
           "stage_command", "tip_deflection", "base_desired", "voltage_measured",
           "hysteresis", "dropout", "indentation", "velocity_estimate",
           "acceleration_estimate", "voltage", "safe_hold")


# every recorded signal, each (n_steps,), filled in place
# (units: :data:`piezocantilever.control.result.SIGNAL_UNITS`)
Recording = namedtuple("Recording", SIGNALS)
# what happened in a run (counts; ``diverged_step`` is -1 when it stayed finite)
Events = namedtuple("Events", (
    "voltage_limit_steps", "travel_limit_substeps", "voltage_dropouts", "position_dropouts",
    "contact_loss_events", "no_contact_steps", "diverged_step", "integral_frozen_steps",
    "safe_hold_steps"))


@kernel(entry=True)
def solve_contact(law, p0, p1, d_star, rate_star, alpha, beta):  # pragma: no cover
    """Contact force f >= 0 with f = F(d* - alpha f, d'* - beta f)
    (docs/theory.md section 8.3) for the laws of :mod:`piezocantilever.contact`
    the loop compiles, keyed by their codes.

    The spring and Kelvin-Voigt laws are linear in f and solved in closed
    form; Hertz by safeguarded Newton on the monotone residual
    g(f) = f - p0 (d* - alpha f)^1.5.
    """
    if d_star <= 0.0:
        return 0.0
    if law == SPRING:
        return p0 * d_star / (1.0 + p0 * alpha)
    if law == KELVIN_VOIGT:
        f = (p0 * d_star + p1 * rate_star) / (1.0 + p0 * alpha + p1 * beta)
        if f <= 0.0 or d_star - alpha * f <= 0.0:
            return 0.0
        return f
    # Hertz: root in (0, d*/alpha)
    hi = d_star / alpha if alpha > 0.0 else p0 * d_star ** 1.5
    lo = 0.0
    f = min(p0 * d_star ** 1.5, hi)
    for _ in range(60):
        d = d_star - alpha * f
        if d <= 0.0:
            g = f
            dg = 1.0
        else:
            sd = math.sqrt(d)
            g = f - p0 * d * sd
            dg = 1.0 + 1.5 * p0 * sd * alpha
        if g > 0.0:
            hi = f
        else:
            lo = f
        fn = f - g / dg
        if fn <= lo or fn >= hi:
            fn = 0.5 * (lo + hi)
        if abs(fn - f) <= 1e-14 * abs(f) + 1e-30:
            return fn
        f = fn
    return f


@kernel(entry=True)
def bouc_wen_jump(h0, du, alpha_g, beta, gamma):  # pragma: no cover - compiled
    """Exact Bouc-Wen state after the voltage changes by ``du`` [V]
    (docs/theory.md section 8.2).

    With u moving monotonically in direction s = sgn(du), write xi = |u - u0|;
    then dh/dxi = s alpha g_s - (beta + gamma s sgn h) h, linear in h while h
    keeps its sign, so each branch is an exponential in xi:
    h = h_eq + (h - h_eq) exp(-c xi), c = beta + gamma s sgn(h),
    h_eq = s alpha g_s / c. A branch that would cross h = 0 is stopped there
    and continued with the other sign. A zero-order-held amplifier voltage
    changes only at sample instants, so this jump is the whole hysteresis
    update of a sample interval.
    """
    if du == 0.0 or alpha_g == 0.0:
        return h0
    s = 1.0 if du > 0 else -1.0
    xi = abs(du)
    h = h0
    for _ in range(3):
        sh = s if h == 0.0 else (1.0 if h > 0 else -1.0)
        c = beta + gamma * s * sh
        heq = s * alpha_g / c
        if sh != s:
            # h runs toward heq (sign s): it crosses zero after xi0
            xi0 = math.log((h - heq) / (0.0 - heq)) / c
            if xi0 < xi:
                xi -= xi0
                h = 0.0
                continue
        return heq + (h - heq) * math.exp(-c * xi)
    return h


@kernel(entry=True, inline=True)
def advance_plant(plant, act, contact, demand, k, x, f, v_drive, in_contact, counts,
                  user_contact=None, dense=None):  # pragma: no cover - compiled
    """The plant sub-steps of controller period k (docs/theory.md section 8.7):
    exact for the stage and the beam with the drive held, the force linear
    over each sub-step and solved implicitly at its end; hard stops clip the
    advance. The realised state ``x`` is updated in place; counts =
    [contact losses, travel hits] is incremented. Returns (f, in_contact,
    advance, tip deflection) at the end of the period. ``dense`` is None for
    the modal form, else True: a type, so that the compiled loop holds one
    form only (a test of the form inside it slows it)."""
    rec = plant.recursion
    n_sub = plant.n_sub
    a = w = 0.0
    for j in range(n_sub):
        m = k * n_sub + j
        if dense is None:
            a, w = modal_advance(rec.M, x, v_drive, f)
        else:
            a, w = dense_advance(rec.M, x, v_drive, f, rec.y, rec.xn)
        dstar = a - demand.zs[m + 1] - w
        rstar = 0.0  # read by the rate-dependent laws only
        if user_contact is not None or contact.law == KELVIN_VOIGT:
            rstar = plant.slip_f * f
            for i in range(x.shape[0]):
                rstar += plant.slip[i] * x[i]
            rstar -= demand.zsd[m + 1]
        if user_contact is None:
            f_new = solve_contact(contact.law, contact.p0, contact.p1, dstar, rstar,
                                  plant.alpha, plant.beta)
        else:
            f_new = float(user_contact(dstar, rstar, plant.alpha, plant.beta))
        if in_contact and f_new <= 0.0 and demand.fd[k] > 0.0:
            counts[0] += 1
        in_contact = f_new > 0.0
        f = f_new
        a += plant.a_f * f
        if a > act.travel_hi:
            _stop(plant, x, f, act.travel_hi - a, 1.0)
            a = act.travel_hi
            counts[1] += 1
        elif a < act.travel_lo:
            _stop(plant, x, f, act.travel_lo - a, -1.0)
            a = act.travel_lo
            counts[1] += 1
    return f, in_contact, a, w + plant.w_f * f


@kernel
def _stop(plant, s, f, da, side):  # pragma: no cover - compiled
    """A hard stop on ``side`` (+1 the upper travel limit, -1 the lower):
    move the advance by ``da`` onto the limit and zero its rate if it points
    outward, in physical coordinates, through the columns of T^-1. Not
    inlined: the rare branch kept out of the sub-step loop, which it slows."""
    rate = plant.rate_f * f
    for i in range(s.shape[0]):
        rate += plant.rate[i] * s[i]
    dr = -rate if rate * side > 0.0 else 0.0
    for i in range(s.shape[0]):
        s[i] += plant.stop_a[i] * da + plant.stop_ad[i] * dr


advance_plant_python = python(advance_plant)  # the same sub-steps with a Python contact law


@kernel(inline=True)
def _quantised(value, lsb):  # pragma: no cover - compiled
    """``value`` on the ADC's steps of ``lsb`` (0: not quantised)."""
    if lsb > 0.0:
        return lsb * math.floor(value / lsb + 0.5)
    return value


@kernel(entry=True, inline=True)
def _sample(plant, sensors, k, x, f, a, v_hold, a_hold):  # pragma: no cover - compiled
    """The sensors at t_k, the true advance being ``a``: (true voltage,
    measured voltage and advance, whether each is missing); a missing one is
    the last valid sample (``v_hold``, ``a_hold``)."""
    vtrue = plant.volt_f * f
    for i in range(x.shape[0]):
        vtrue += plant.volt[i] * x[i]
    vm = _quantised(vtrue + sensors.v_noise[k], sensors.v_lsb)
    am = _quantised(a + sensors.a_noise[k], sensors.a_lsb)
    v_missing = sensors.drop_v[k] or not math.isfinite(vm)
    a_missing = sensors.drop_a[k] or not math.isfinite(am)
    if v_missing:
        vm = v_hold
    if a_missing:
        am = a_hold
    return vtrue, vm, am, v_missing, a_missing


@kernel(entry=True, inline=True)
def _seen(value, missing):  # pragma: no cover - compiled
    """What the estimator sees of a sample: NaN where it is missing."""
    return math.nan if missing else value


@kernel(entry=True, inline=True)
def _finite(x, f, fh):  # pragma: no cover - compiled
    """Whether the state, the force and its estimate are all finite."""
    if not (math.isfinite(f) and math.isfinite(fh)):
        return False
    for i in range(x.shape[0]):
        if not math.isfinite(x[i]):
            return False
    return True


@kernel(entry=True)
def run_loop(plant, act, contact, sensors, demand, ref, ctrl, est, u0, rec,
             user_estimate=None, user_controller=None,
             user_contact=None):  # pragma: no cover - compiled
    """The closed loop over ``demand.fd.shape[0]`` controller periods (module
    docstring) from the plant state ``plant.recursion.x`` (updated in place);
    fills ``rec`` and returns the :class:`Events`.

    ``est`` is the estimator's :class:`~piezocantilever.kernels.filters.Recursion`
    (stepped in place) unless ``user_estimate(voltage, base) -> f_hat`` is
    given. ``user_controller(voltage, position, fd, fd1, fd2) -> (u, f_hat)``
    replaces the estimator and the law (software in the loop);
    ``user_contact(d*, d'*, alpha, beta) -> f`` the built-in sample law.
    A missing sample reaches the estimator and ``user_controller`` as NaN; a
    missing position (or a non-finite demand) puts the controller in its safe
    state (:func:`~piezocantilever.kernels.controller.controller_period`):
    the command is held, flagged in ``safe_hold``.
    """
    n_steps = demand.fd.shape[0]
    dt = plant.h * plant.n_sub
    # the state as a local copy (an array the compiler knows no other aliases),
    # at rest at the advance ref.base_ref with no force; returned to the record
    x = plant.recursion.x.copy()
    modal = plant.recursion.form == MODAL
    obs1 = np.zeros(2)
    obs2 = np.zeros(2)
    counts = np.zeros(2, dtype=np.int64)  # contact losses, travel-limit sub-steps
    n_clip = 0
    n_vdrop = 0
    n_adrop = 0
    n_nocontact = 0
    n_frozen = 0
    f = 0.0
    fh = 0.0
    u = u0
    h = 0.0
    cs = np.zeros(5)  # outer integral, PI integrator, last a_d, a', a'' (controller_period)
    cs[1] = ctrl.integrator
    cs[2] = ref.surface
    n_hold = 0
    v_hold = 0.0  # the last valid voltage and position samples
    a_true = ref.base_ref  # the advance and the tip deflection at t_k
    wl = 0.0
    a_hold = a_true
    obs1[0] = a_true
    in_contact = False
    diverged = -1
    comp = 1.0 / ref.k_assumed + 1.0 / ref.k_c
    for k in range(n_steps):
        # ---- sample the sensors at t_k (the last valid sample where one is missing) ----
        vtrue, vm, am, v_missing, a_missing = _sample(plant, sensors, k, x, f, a_true, v_hold,
                                                      a_hold)
        v_hold = vm
        a_hold = am
        n_vdrop += v_missing
        n_adrop += a_missing
        # what the estimator and an external controller see: NaN where missing
        v_seen = _seen(vm, v_missing)
        a_seen = _seen(am, a_missing)
        # ---- force estimate (kernels.filters: prediction or hold on NaN) ----
        u_ext = 0.0
        if user_controller is not None:
            u_ext, fh = user_controller(v_seen, a_seen, demand.fd[k], demand.fd1[k],
                                        demand.fd2[k])
            fh = float(fh)
        elif user_estimate is not None:
            fh = float(user_estimate(v_seen, -(a_seen - ref.base_ref)))
        else:
            filter_step(est, v_seen, -(a_seen - ref.base_ref))
            fh = est.y[0]
        # ---- desired motion, outer integral, observers, law (safe state on a
        # missing position or a non-finite demand, docs/theory.md section 14.3) ----
        u_prev = u
        u, frozen, clipped, on_hold = controller_period(
            ctrl, act, ref, demand.fd[k], demand.fd1[k], demand.fd2[k], fh, am, a_missing, u,
            cs, obs1, obs2, dt, comp, user_controller is not None, u_ext)
        n_frozen += frozen
        n_clip += clipped
        n_hold += on_hold
        h = bouc_wen_jump(h, u - u_prev, act.bw_alpha_g, act.bw_beta, act.bw_gamma)
        v_drive = act.gain * u - h
        # ---- record at t_k ---------------------------------------------
        rec.true_force[k] = f
        rec.estimated_force[k] = fh
        rec.base_position[k] = a_true
        rec.base_measured[k] = am
        rec.stage_command[k] = u
        rec.tip_deflection[k] = wl
        rec.base_desired[k] = cs[2]
        rec.voltage_measured[k] = vm
        rec.hysteresis[k] = h
        rec.dropout[k] = v_missing | a_missing
        rec.indentation[k] = a_true - wl - demand.zs[k * plant.n_sub]
        rec.velocity_estimate[k] = cs[3]
        rec.acceleration_estimate[k] = cs[4]
        rec.voltage[k] = vtrue
        rec.safe_hold[k] = on_hold
        n_nocontact += (demand.fd[k] > 0.0) & (f <= 0.0)
        # ---- plant sub-steps -------------------------------------------
        if user_contact is not None:
            f, in_contact, a_true, wl = advance_plant_python(
                plant, act, contact, demand, k, x, f, v_drive, in_contact, counts, user_contact,
                None if modal else True)
        elif modal:
            f, in_contact, a_true, wl = advance_plant(plant, act, contact, demand, k, x, f,
                                                      v_drive, in_contact, counts)
        else:
            f, in_contact, a_true, wl = advance_plant(plant, act, contact, demand, k, x, f,
                                                      v_drive, in_contact, counts, None, True)
        if not _finite(x, f, fh):
            diverged = k
            break
    plant.recursion.x[:] = x
    return Events(n_clip, counts[1], n_vdrop, n_adrop, counts[0], n_nocontact, diverged,
                  n_frozen, n_hold)
