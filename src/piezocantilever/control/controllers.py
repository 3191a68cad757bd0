"""Stage controllers and the desired-motion block of the force loop (paper
section IV and Fig. 4), as derived in docs/theory.md sections 8.4-8.6:

- :class:`ForceReference`, the desired base motion
  ``a_d = z_s0 + f_d / k_a + f_hat / k + z_I`` with the slow integral
  ``z_I' = omega_I (f_d - f_hat) / k_a`` (our addition to Fig. 4), clamped to
  the travel with anti-windup (section 8.4);
- :class:`MRCPE`, sliding-mode control with perturbation estimation (Elmali
  and Olgac, Int. J. Control 56, 1992), a time-delay law stable for
  b_hat > b/2, its derivatives from two cascaded variable-structure
  observers (section 7), designed by :func:`design_mrcpe` (section 8.5);
- :class:`PI`, the commercial PI servo with conditional integration, tuned
  fairly by :func:`tune_pi` (section 8.6).
"""

from __future__ import annotations

import itertools
import math
import warnings
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..errors import ParameterError
from ..estimation.kalman import stationary_covariance
from ..validation import nonnegative, positive
from .stage import Stage

__all__ = ["ObserverGains", "MRCPE", "PI", "ForceReference", "tune_pi", "design_mrcpe",
           "mrcpe_linear_loop", "pi_observers",
           "make_controller", "CONTROLLERS"]

CONTROLLERS = ("mrcpe", "pi")


@dataclass(frozen=True)
class ObserverGains:
    """Gains of one variable-structure observer ``q_hat' = p + k0 q~``,
    ``p' = k1 sgn(q~) + k2 q~`` (docs/theory.md section 7: k1 above the bound
    of |q''|, and near it, as the chattering grows as k1 dt);
    :meth:`from_bandwidth` places both roots of s^2 + k0 s + k2 at -omega_o.
    """

    k0: float  # [1/s]
    k1: float  # [unit of q / s^2]
    k2: float  # [1/s^2]

    def __post_init__(self) -> None:
        positive(self.k0, where="observer.k0", unit="1/s")
        nonnegative(self.k1, where="observer.k1")
        positive(self.k2, where="observer.k2", unit="1/s^2")

    def vso(self):
        """The gains as the compiled observer step takes them
        (:class:`piezocantilever.kernels.observers.VSO`)."""
        from ..kernels.observers import VSO
        return VSO(k0=float(self.k0), k1=float(self.k1), k2=float(self.k2))

    @classmethod
    def from_bandwidth(cls, omega: float, switching: float) -> "ObserverGains":
        """Double pole at -omega [rad/s], switching gain k1 = ``switching``."""
        positive(omega, where="observer.bandwidth", unit="rad/s")
        return cls(k0=2.0 * omega, k1=float(switching), k2=omega ** 2)


@dataclass(frozen=True)
class MRCPE:
    """Sliding-mode control with perturbation estimation; the gains and what
    they mean: docs/theory.md section 8.5."""

    slope: float  # lambda [1/s]
    gain: float  # K [m/s^2]
    boundary: float  # Phi [m/s]
    position_observer: ObserverGains  # on the measured advance a -> a'
    velocity_observer: ObserverGains  # on the estimated a' -> a''
    b_hat: float | None = None  # input gain used [m/s^2/V]; None: the stage's b

    name = "mrcpe"

    def __post_init__(self) -> None:
        positive(self.slope, where="mrcpe.slope", unit="1/s")
        positive(self.gain, where="mrcpe.gain", unit="m/s^2")
        positive(self.boundary, where="mrcpe.boundary", unit="m/s")
        if self.b_hat is not None:
            positive(self.b_hat, where="mrcpe.b_hat", unit="m/s^2/V")

    def record(self, stage: Stage, *, dt: float, integrator: float = 0.0):
        """The loop kernel's :class:`~piezocantilever.kernels.loop.Controller`
        record for ``stage`` (``dt`` and ``integrator`` are unused: MRC-PE has
        its own observers and no integrator)."""
        from ..kernels.loop import MRCPE as LAW
        b = stage.input_gain if self.b_hat is None else self.b_hat
        return _record(stage, LAW, self.position_observer, self.velocity_observer,
                       slope=self.slope, gain=self.gain, boundary=self.boundary, b_hat=b)

    def to_dict(self) -> dict:
        return {"name": self.name, "slope_per_s": self.slope, "gain_m_per_s2": self.gain,
                "boundary_m_per_s": self.boundary, "b_hat": self.b_hat,
                "position_observer": vars(self.position_observer),
                "velocity_observer": vars(self.velocity_observer)}


def _record(stage: Stage, law: int, position: ObserverGains, velocity: ObserverGains,
            **gains):
    """The :class:`~piezocantilever.kernels.loop.Controller` of ``law`` on
    ``stage``: ``gains`` over the neutral values of the law that has none."""
    from ..kernels.loop import Controller
    values = dict(slope=0.0, gain=0.0, boundary=1.0, b_hat=1.0, kp=0.0, ki=0.0,
                  integrator=0.0) | {k: float(v) for k, v in gains.items()}
    return Controller(law=law, damp=2 * stage.damping_ratio * stage.omega,
                      omega_sq=stage.omega ** 2, position=position.vso(),
                      velocity=velocity.vso(), **values)


def _stage_zoh(stage: Stage, dt: float):
    """Exact ZOH sample of the linear stage (:meth:`.Stage.linear_model`
    discretised): (Phi (2, 2), Gamma (2,)) per metre of drive g_s u."""
    dm = stage.linear_model(input_="drive").discretize(dt)
    return dm.Ad, dm.Bd[:, 0]


def mrcpe_linear_loop(stage: Stage, ctrl: MRCPE, *, dt: float, _zoh=None):
    """The sampled MRC-PE position loop, linearised (sat() inside its
    boundary layer, k1 = 0, no hysteresis): state X = [a, a', q_hat1, p1,
    q_hat2, p2, u_prev], the stage sampled exactly (ZOH), the observers and
    the law as the loop runs them (forward Euler; a_d = 0). Returns (M (7, 7),
    B_noise (7,), B_drive (7,)): X[k+1] = M X[k] + B_noise n[k] + B_drive d[k]
    for a position-sensor noise n [m] and a drive disturbance d [m] added to
    g_s u (as hysteresis enters, -h).
    """
    Ps, Gs = _stage_zoh(stage, dt) if _zoh is None else _zoh
    c = ctrl.record(stage, dt=dt)
    lam, kphi, bh = c.slope, c.gain / c.boundary, c.b_hat
    k0a, k2a, k0b, k2b = c.position.k0, c.position.k2, c.velocity.k0, c.velocity.k2
    # rows over [X (7), n, d]: every signal of one step as a linear form
    e = np.eye(9)
    ia, iad, iq1, ip1, iq2, ip2, iu, i_n, i_d = range(9)
    y = e[ia] + e[i_n]
    e1 = y - e[iq1]
    vel = e[ip1] + k0a * e1
    e2 = vel - e[iq2]
    acc = e[ip2] + k0b * e2
    u = e[iu] + (-acc - lam * vel - kphi * (vel + lam * y)) / bh
    drive = stage.gain * u + e[i_d]
    rows = np.vstack([Ps[:, :1] * e[ia] + Ps[:, 1:] * e[iad] + Gs[:, None] * drive,
                      e[iq1] + dt * vel, e[ip1] + dt * k2a * e1, e[iq2] + dt * acc,
                      e[ip2] + dt * k2b * e2, u])
    return rows[:, :7].copy(), rows[:, 7].copy(), rows[:, 8].copy()


def _noise_gain(stage, M, Bn, dt):
    """RMS true position per RMS position-sensor noise of a stable loop:
    sqrt(P[0, 0]) of P = sum_k M^k Bn Bn' M'^k (:func:`stationary_covariance`;
    at fast rates the states' scales differ by powers of 1/dt), on states
    scaled to comparable sizes."""
    T = np.diag([1.0, 1 / dt, 1.0, 1 / dt, 1 / dt, 1 / dt ** 2, 1 / stage.gain])
    Bs = np.linalg.solve(T, Bn)
    P00 = stationary_covariance(np.linalg.solve(T, M @ T), np.outer(Bs, Bs))[0, 0]
    return math.sqrt(max(P00, 0.0)) if np.isfinite(P00) else math.inf


_SLOW_RADIUS = 0.995


class SlowDesignWarning(UserWarning):
    """The controller is stable at this rate but slow."""


def design_mrcpe(stage: Stage, *, dt: float, reject_hz: float = 10.0,
                 max_radius: float = 0.98, max_noise_gain: float = 1.0) -> MRCPE:
    """MRC-PE gains for ``stage`` at controller sample time ``dt`` [s].

    The grid search of docs/theory.md section 8.5 on the linearised sampled
    loop (:func:`mrcpe_linear_loop`): the designs of spectral radius below
    ``max_radius`` and rms position noise at most ``max_noise_gain`` times
    the sensor's, the best at rejecting a drive disturbance (hysteresis) at
    ``reject_hz``; boundary layer Phi = lambda x 50 nm, observer switching
    gains 1 m/s^2 and 1e4 m/s^3. A few-kHz stage needs about 50 kHz or more
    for a fast loop (``benchmarks/bench_loop.py --figures``). When no design
    meets the radius bound the search accepts spectral radius < 0.995 and
    warns (:class:`SlowDesignWarning`); ParameterError only if even that fails.
    """
    positive(dt, where="mrcpe.dt", unit="s")
    # the linear design depends on these only
    return _design_mrcpe(stage.resonance_hz, stage.damping_ratio, stage.gain, float(dt),
                         reject_hz, max_radius, max_noise_gain)


@lru_cache(maxsize=None)
def _design_mrcpe(resonance_hz, damping_ratio, gain, dt, reject_hz, max_radius,
                  max_noise_gain) -> MRCPE:
    stage = Stage(resonance_hz=resonance_hz, damping_ratio=damping_ratio, gain=gain)
    zoh = _stage_zoh(stage, dt)
    zz = np.exp(2j * math.pi * reject_hz * dt)
    candidates = []
    for wof, lamf, kf, bf in itertools.product(  # omega_o dt, lambda / omega_o, K / Phi / lambda,
            (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.8),  # b_hat / b
            (1 / 2, 1 / 3, 1 / 4, 1 / 6, 1 / 8, 1 / 12, 1 / 16),
            (0.5, 1.0, 2.0, 4.0, 8.0), (1, 1.5, 2, 3, 4, 6, 8, 12, 16, 32, 64, 128)):
        wo = wof / dt
        lam = wo * lamf
        phi = lam * 50e-9
        c = MRCPE(slope=lam, gain=kf * lam * phi, boundary=phi,
                  position_observer=ObserverGains.from_bandwidth(wo, 1.0),
                  velocity_observer=ObserverGains.from_bandwidth(wo, 1e4),
                  b_hat=bf * stage.input_gain)
        M, Bn, Bd = mrcpe_linear_loop(stage, c, dt=dt, _zoh=zoh)
        if float(np.max(np.abs(np.linalg.eigvals(M)))) < max_radius:
            # |error / drive disturbance| at reject_hz
            rej = abs(np.linalg.solve(zz * np.eye(7) - M, Bd)[0])
            candidates.append((rej, len(candidates), c, M, Bn))
    for rej, _, c, M, Bn in sorted(candidates, key=lambda r: (r[0], r[1])):
        if _noise_gain(stage, M, Bn, dt) <= max_noise_gain:
            return c
    if max_radius >= _SLOW_RADIUS:
        raise ParameterError(
            f"no MRC-PE design is stable (spectral radius < {max_radius}) at dt = {dt!r} s "
            f"for a stage resonance of {resonance_hz!r} Hz; sample faster")
    # no fast design at this rate: accept a slow one, and say so
    c = _design_mrcpe(resonance_hz, damping_ratio, gain, dt, reject_hz, _SLOW_RADIUS,
                      max_noise_gain)
    M, _, _ = mrcpe_linear_loop(stage, c, dt=dt)
    rho = float(np.max(np.abs(np.linalg.eigvals(M))))
    warnings.warn(
        f"MRC-PE at {1 / dt:.4g} Hz on a {resonance_hz:.4g} Hz stage: no design "
        f"reaches spectral radius < {max_radius}; using one with {rho:.4f} (slowest "
        f"time constant {-dt / math.log(rho) * 1e3:.3g} ms). Sample faster for a fast "
        "loop (>= 50 kHz for a few-kHz stage).", SlowDesignWarning, stacklevel=3)
    return c


@dataclass(frozen=True)
class PI:
    """The PI position servo of a commercial piezo controller."""

    kp: float  # proportional gain [V/m]
    ki: float  # integral gain [V/(m s)]

    name = "pi"

    def __post_init__(self) -> None:
        nonnegative(self.kp, where="pi.kp", unit="V/m")
        positive(self.ki, where="pi.ki", unit="V/(m s)")

    def record(self, stage: Stage, *, dt: float, integrator: float = 0.0):
        """The loop kernel's :class:`~piezocantilever.kernels.loop.Controller`
        record: kp, ki, the integrator's initial state [V], and the observers
        that give the recorded velocity and acceleration estimates
        (:func:`pi_observers`; the law does not use them)."""
        from ..kernels.loop import PI as LAW
        return _record(stage, LAW, *pi_observers(dt), kp=self.kp, ki=self.ki,
                       integrator=integrator)

    def to_dict(self) -> dict:
        return {"name": self.name, "kp_v_per_m": self.kp, "ki_v_per_m_s": self.ki}


def pi_observers(dt: float) -> tuple[ObserverGains, ObserverGains]:
    """The observers the loop runs beside a PI, for its recorded velocity and
    acceleration estimates: a double pole at 0.4 / dt, switching gains
    1 m/s^2 and 1e4 m/s^3."""
    return (ObserverGains.from_bandwidth(0.4 / dt, 1.0),
            ObserverGains.from_bandwidth(0.4 / dt, 1e4))


def _stage_frequency_response(stage: Stage, dt: float, w: np.ndarray) -> np.ndarray:
    """The ZOH-sampled linear stage (:meth:`.Stage.linear_model`) at
    z = exp(j w dt), shape (n_w,) [m/V]."""
    dm = stage.linear_model(input_="voltage").discretize(dt)
    z = np.exp(1j * np.asarray(w, float) * dt)
    zI = z[:, None, None] * np.eye(2)
    h = np.linalg.solve(zI - dm.Ad, np.broadcast_to(dm.Bd, (z.size, 2, 1)))
    return (dm.C @ h)[:, 0, 0] + dm.D[0, 0]


def _margins(L: np.ndarray) -> tuple[float, float]:
    """(gain margin [dB], phase margin [deg]) of a loop response sampled on a
    dense increasing grid: the worst over all -180 deg and 0 dB crossings."""
    neg = L.real < 0
    cross = np.flatnonzero((np.sign(L.imag[:-1]) != np.sign(L.imag[1:])) & neg[:-1])
    gm = min((-20 * math.log10(abs(L[i])) for i in cross), default=math.inf)
    mag = np.abs(L)
    unity = np.flatnonzero(np.sign(mag[:-1] - 1) != np.sign(mag[1:] - 1))
    pm = min((180.0 - abs(math.degrees(np.angle(L[i]))) for i in unity), default=180.0)
    return gm, pm


def tune_pi(stage: Stage, *, dt: float, gain_margin_db: float = 6.0,
            phase_margin_deg: float = 45.0) -> PI:
    """The fairly tuned PI baseline: the widest closed-loop -3 dB bandwidth of
    the discrete loop C(z) z^-1 G(z) with both margins met, over a grid of kp
    and ki (docs/theory.md section 8.6)."""
    positive(dt, where="pi.dt", unit="s")
    return _tune_pi(stage.resonance_hz, stage.damping_ratio, stage.gain, float(dt),
                    gain_margin_db, phase_margin_deg)


@lru_cache(maxsize=None)
def _tune_pi(resonance_hz, damping_ratio, gain, dt, gain_margin_db, phase_margin_deg) -> PI:
    stage = Stage(resonance_hz=resonance_hz, damping_ratio=damping_ratio, gain=gain)
    w = np.geomspace(2 * math.pi * 1.0, math.pi / dt * 0.999, 4000)
    G = _stage_frequency_response(stage, dt, w)
    z = np.exp(1j * w * dt)
    best = None
    for kp_frac, ki_frac in itertools.product(np.linspace(0.0, 0.8, 17),
                                              np.geomspace(0.02, 4.0, 80)):
        kp = kp_frac / gain
        ki = ki_frac * 2 * damping_ratio * stage.omega / gain
        L = (kp + ki * dt * z / (z - 1)) * G / z
        gm, pm = _margins(L)
        if gm < gain_margin_db or pm < phase_margin_deg:
            continue
        below = np.flatnonzero(np.abs(L / (1 + L)) < 1 / math.sqrt(2))
        bw = w[below[0]] if below.size else w[-1]
        if best is None or bw > best[0]:
            best = (bw, kp, ki)
    if best is None:
        raise ParameterError("no PI gains meet the requested margins on this stage")
    return PI(kp=float(best[1]), ki=float(best[2]))


@dataclass(frozen=True)
class ForceReference:
    """The desired-motion block of Fig. 4 (docs/theory.md section 8.4): k_a the
    sample stiffness the controller believes, omega_I the outer-loop crossover
    (0 turns the integral off, leaving the paper's pure Fig. 4)."""

    assumed_stiffness: float  # k_a [N/m]
    integral_rate: float = 2 * math.pi * 20.0  # omega_I [rad/s]
    tracking_tolerance: float = 50e-9  # freeze z_I while |a_meas - a_d| exceeds it [m]

    def __post_init__(self) -> None:
        positive(self.assumed_stiffness, where="reference.assumed_stiffness", unit="N/m")
        nonnegative(self.integral_rate, where="reference.integral_rate", unit="rad/s")
        positive(self.tracking_tolerance, where="reference.tracking_tolerance", unit="m")


def make_controller(name: str, stage: Stage, *, dt: float):
    """``"mrcpe"`` (:func:`design_mrcpe`) or ``"pi"`` (:func:`tune_pi`)."""
    if name == "mrcpe":
        return design_mrcpe(stage, dt=dt)
    if name == "pi":
        return tune_pi(stage, dt=dt)
    raise ParameterError(f"controller = {name!r} must be one of {list(CONTROLLERS)}")
