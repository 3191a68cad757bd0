"""The sensor model the estimators invert: DPM-n in its static-correction
realisation (docs/theory.md section 3), inputs [force, base], sampled.

Force channel: ``x' = A x + B_f f``, ``V = C x + D_res f`` with the residual
flexibility D_res of the modes left out, so the model is exact in the static
limit for every n. The force is taken as held over each sample (ZOH).

Base channel. For base acceleration S'' the model is used as is (ZOH in S'').
A sampled base position S drives the beam through S'' = s^2 S, and how S is
taken between samples matters:

* A first-order (triangle) hold treats S as piecewise linear. Through the
  proper realisation (A, A^2 B_S, C, C A B_S) of s^2 C (sI - A)^{-1} B_S
  (C B_S = 0: C reads positions, B_S drives accelerations; the very product
  the paper divides by, docs/theory.md section 6) it is exact for piecewise-linear S
  and misses a smooth S by (omega dt)^2 / 8. But the kinks of a piecewise-
  linear S are impulses of S'' at every sample, whose spectrum repeats at the
  sampling harmonics with the strength of the signal itself: a mode near or
  above fs/2 rings with them. At 100 kHz sampling of a PRC-400-like beam a
  triangle hold misses 90 % of the base-induced voltage of a 1 kHz motion.
* The centred second difference a[k] = (S[k+1] - 2 S[k] + S[k-1]) / dt^2,
  held over [t_k, t_{k+1}], has no such impulses; it lags S'' by half a
  sample (an error pi f dt at the motion's frequency f). Because C B_S = 0,
  V[k] = C x[k] needs only a[k-1], known at t_k: the model is causal after
  the shift xi = x - G S (G = B_S,d / dt^2) with one memory state m = S[k-1]
  (:func:`position_input`).

So each mode takes the hold that suits it: a triangle hold (Franklin, Powell
and Workman, Digital Control of Dynamic Systems, 3rd ed., section 6.3.2) for
the modes below fs/10, the second difference for the modes above, whose
share of the base-induced voltage is small and quasi-static.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..models import dpm
from ..models.statespace import DiscreteModel, LinearModel
from ..parameters import Sensor

__all__ = ["Plant", "sampled_plant", "sensor_model", "position_input"]


@dataclass(frozen=True)
class Plant:
    """Sampled sensor model, inputs [force, base], outputs [voltage, tip_deflection].

    ``discrete`` (ZOH in f; FOH in S or ZOH in S''), ``continuous`` (the
    matching LinearModel, base column in the units of ``base_input``),
    ``omega`` the modal frequencies [rad/s].
    """

    discrete: DiscreteModel
    continuous: LinearModel
    base_input: str
    n_modes: int
    omega: np.ndarray


def sensor_model(sensor: Sensor, n_modes: int, base_input: str) -> tuple[LinearModel,
                                                                          np.ndarray]:
    """The continuous sensor model the estimators invert, inputs [force, base]
    (module docstring), and the modal frequencies [rad/s]."""
    m = dpm(sensor, n_modes, form="static-correction")
    rz = m.realization.select(outputs=["voltage", "tip_deflection"])
    A = rz.A
    Bs = rz.B[:, [0]]
    Bf = rz.B[:, [1]]
    Ds = rz.D[:, [0]]
    Df = rz.D[:, [1]]
    if base_input == "position":
        if np.any(Ds != 0):  # an S'' feedthrough would make s^2 D_S improper
            raise ValueError("the position-input plant needs a realisation without S'' "
                             "feedthrough")
        Bb = A @ A @ Bs
        Db = rz.C @ A @ Bs
        unit = "m"
    else:
        Bb, Db, unit = Bs, Ds, "m/s^2"
    lm = LinearModel(A=A, B=np.hstack([Bf, Bb]), C=rz.C, D=np.hstack([Df, Db]),
                     input_names=("force", "base"), output_names=rz.output_names,
                     state_names=rz.state_names, input_units=("N", unit),
                     output_units=rz.output_units, name=f"{rz.name}-{base_input}")
    return lm, m.modes.omega


FOH_LIMIT = 0.1  # modes below this fraction of the sampling rate take a triangle hold


def sampled_plant(sensor: Sensor, n_modes: int, base_input: str, dt: float, *,
                  force_hold: str = "zoh") -> Plant:
    """The sampled model the estimators use; see the module docstring.

    ``force_hold`` is how the force is taken between samples: ``"zoh"`` (held
    over [t_k, t_{k+1}): the estimate is the force over that interval, for the
    causal estimators) or ``"foh"`` (piecewise linear through the samples: the
    estimate is the force at t_k). A smooth force seen through a ZOH model
    drives the modes near fs/2 with the steps of the staircase: at 100 kHz
    sampling the first mode (30 kHz) makes the ZOH estimate of a 1 kHz force
    0.07 % off, where the triangle hold's error is of order (f dt)^2. Made
    causal by the same state shift as the position input (Franklin, Powell
    and Workman, section 6.3.2), so the two combine.
    """
    if force_hold not in ("zoh", "foh"):
        raise ValueError(f"force_hold = {force_hold!r} must be 'zoh' or 'foh'")
    lm, omega = sensor_model(sensor, n_modes, base_input)
    # force and acceleration inputs: LinearModel.discretize (docs/theory.md section 10.1)
    hold = ("triangle" if force_hold == "foh" else "zoh", "zoh")
    if base_input == "position":
        force = lm.select(inputs=["force"]).discretize(dt, hold=hold[0])
        dm = _position_plant(sensor, n_modes, omega, dt, force)
    else:
        dm = lm.discretize(dt, hold=hold)

    return Plant(discrete=dm, continuous=lm, base_input=base_input, n_modes=n_modes,
                 omega=omega)


def _position_plant(sensor, n_modes, omega, dt, force: DiscreteModel) -> DiscreteModel:
    """Inputs [force, S]: triangle hold for the slow modes, second difference for
    the fast ones (module docstring). States: modal [q; q'], then the memory
    state when any mode takes the second difference. ``force`` is the sampled
    force channel (either hold), kept as it is."""
    acc, _ = sensor_model(sensor, n_modes, "acceleration")
    Ad = force.Ad
    A, C, Bs = acc.A, acc.C, acc.B[:, 1]
    slow = omega * dt / (2 * np.pi) < FOH_LIMIT
    # each state belongs to one mode (q_i, q_i', and in a fluid its load states,
    # docs/theory.md section 16.4), and each mode's block is decoupled from the others
    mode = _state_modes(acc.state_names)
    rows_slow = np.nonzero(slow[mode])[0]
    rows_fast = np.nonzero(~slow[mode])[0]
    Bb = np.zeros(len(mode))
    Db = np.zeros(C.shape[0])
    if len(rows_slow):
        As = A[np.ix_(rows_slow, rows_slow)]
        Bp = As @ As @ Bs[rows_slow]
        Cs = C[:, rows_slow]
        slow_model = LinearModel(A=As, B=Bp[:, None], C=Cs,
                                 D=(Cs @ As @ Bs[rows_slow])[:, None], input_names=("base",),
                                 output_names=acc.output_names,
                                 state_names=tuple(acc.state_names[i] for i in rows_slow))
        sd = slow_model.discretize(dt, hold="triangle")
        Bb[rows_slow] = sd.Bd[:, 0]
        Db += sd.D[:, 0]
    dm = DiscreteModel(Ad=Ad, Bd=np.column_stack([force.Bd[:, 0], Bb]), C=C.copy(),
                       D=np.column_stack([force.D[:, 0], Db]), dt=float(dt))
    if not len(rows_fast):
        return dm
    # the fast modes: their S'' column, turned into a position input
    BdS = acc.select(inputs=["base"]).discretize(dt).Bd
    fast_acc = np.zeros(len(mode))
    fast_acc[rows_fast] = BdS[rows_fast, 0]
    with_acc = DiscreteModel(Ad=Ad, Bd=np.column_stack([dm.Bd, fast_acc]), C=dm.C,
                             D=np.column_stack([dm.D, np.zeros(C.shape[0])]), dt=float(dt))
    two = position_input(with_acc, base_column=2)
    # both base columns carry the same S: add them
    return DiscreteModel(Ad=two.Ad, Bd=np.column_stack([two.Bd[:, 0],
                                                        two.Bd[:, 1] + two.Bd[:, 2]]),
                         C=two.C, D=np.column_stack([two.D[:, 0], two.D[:, 1] + two.D[:, 2]]),
                         dt=float(dt))


def _state_modes(names) -> np.ndarray:
    """The mode index of each state from its name ``q<i>...`` (0-based)."""
    out = []
    for name in names:
        digits = name[1:len(name) - len(name[1:].lstrip("0123456789"))]
        out.append(int(digits) - 1)
    return np.array(out, dtype=int)


def position_input(dm: DiscreteModel, *, base_column: int) -> DiscreteModel:
    """Turn the base-acceleration input of ``dm`` into a base-position input.

    ``dm`` holds the acceleration a[k] over [t_k, t_{k+1}] (ZOH) and has no
    feedthrough from it. With a[k] = (S[k+1] - 2 S[k] + S[k-1]) / dt^2, the
    shift xi = x - G S (G = the acceleration column / dt^2) and one memory
    state m[k] = S[k-1] make the model causal in S (module docstring). The
    result has one more state; its other inputs are unchanged.
    """
    j = base_column
    if np.any(dm.D[:, j] != 0):
        raise ValueError("a base-position input needs a model without base-acceleration "
                         "feedthrough")
    n = dm.Ad.shape[0]
    G = dm.Bd[:, j] / dm.dt ** 2
    Ad = np.zeros((n + 1, n + 1))
    Ad[:n, :n] = dm.Ad
    Ad[:n, n] = G
    Bd = np.zeros((n + 1, dm.Bd.shape[1]))
    Bd[:n] = dm.Bd
    Bd[:n, j] = dm.Ad @ G - 2 * G
    Bd[n, j] = 1.0
    C = np.hstack([dm.C, np.zeros((dm.C.shape[0], 1))])
    D = dm.D.copy()
    D[:, j] = dm.C @ G
    return DiscreteModel(Ad=Ad, Bd=Bd, C=C, D=D, dt=dm.dt)
