"""The plants of the package, sampled: what the estimators invert and what
the closed loop integrates. One home for both (docs/theory.md sections 3,
6 and 8.7); each is sampled with the one discretisation of the package,
:mod:`piezocantilever.models.statespace` (docs/theory.md section 10.1).

The sensor plant (:func:`sensor_plant`, :class:`SensorPlant`)
    DPM-n in its static-correction realisation (docs/theory.md section 3),
    inputs [force, base], sampled. Force channel: ``x' = A x + B_f f``,
    ``V = C x + D_res f`` with the residual flexibility D_res of the modes
    left out, exact in the static limit for every n. A base acceleration S''
    is held (ZOH); a sampled base position S drives the beam through
    S'' = s^2 S with the hold of docs/theory.md section 6.9: a triangle hold
    (Franklin, Powell and Workman, Digital Control of Dynamic Systems, 3rd ed.,
    section 6.3.2) through the proper realisation (A, A^2 B_S, C, C A B_S)
    (C B_S = 0: the product the paper divides by, section 6) for the modes
    below fs/10 (:data:`FOH_LIMIT`), and for the faster ones, which a triangle
    hold's kinks would ring, the centred second difference
    (S[k+1] - 2 S[k] + S[k-1]) / dt^2 made causal by a state shift
    (:func:`position_input`).

The loop plant (:func:`loop_plant`, :class:`LoopPlant`)
    The stage and the DPM cantilever as one linear system
    (:func:`stage_and_beam`), sampled over a plant sub-step with
    :func:`~piezocantilever.models.statespace.hold_integrals`: the amplifier
    drive held (ZOH), the contact force linear over the sub-step
    (docs/theory.md section 8.7). :meth:`LoopPlant.predicted` writes its
    sub-step as the package's one recursion, which the closed-loop kernel
    steps in the realisation of :func:`piezocantilever.kernels.filters.build`.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from ..errors import LoopError, ParameterError
from ..parameters import Sensor
from .cantilever import dpm
from .statespace import DiscreteModel, LinearModel, hold_integrals

__all__ = ["SensorPlant", "sensor_plant", "sensor_model", "position_input", "FOH_LIMIT",
           "LoopPlant", "loop_plant", "stage_and_beam"]


@dataclass(frozen=True)
class SensorPlant:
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


def sensor_model(sensor: Sensor, *, n_modes: int,
                 base_input: str) -> tuple[LinearModel, np.ndarray]:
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
            raise ParameterError("the position-input plant needs a realisation without S'' "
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


def sensor_plant(sensor: Sensor, *, n_modes: int, base_input: str, dt: float,
                 force_hold: str = "zoh") -> SensorPlant:
    """The sampled model the estimators use (module docstring).

    ``force_hold`` is how the force is taken between samples (docs/theory.md
    section 6.10): ``"zoh"``, held over [t_k, t_{k+1}) (the estimate is the
    force over that interval, for the causal estimators), or ``"foh"``,
    piecewise linear (the estimate is the force at t_k; a ZOH model drives the
    modes near fs/2 with the staircase's steps), made causal by the state shift
    of the position input (Franklin, Powell and Workman, section 6.3.2).
    """
    if force_hold not in ("zoh", "foh"):
        raise ParameterError(f"force_hold = {force_hold!r} must be 'zoh' or 'foh'")
    lm, omega = sensor_model(sensor, n_modes=n_modes, base_input=base_input)
    # force and acceleration inputs: LinearModel.discretize (docs/theory.md section 10.1)
    hold = ("triangle" if force_hold == "foh" else "zoh", "zoh")
    if base_input == "position":
        force = lm.select(inputs=["force"]).discretize(dt, hold=hold[0])
        dm = _position_plant(sensor, n_modes, omega, dt, force)
    else:
        dm = lm.discretize(dt, hold=hold)
    return SensorPlant(discrete=dm, continuous=lm, base_input=base_input, n_modes=n_modes,
                       omega=omega)


def _position_plant(sensor, n_modes, omega, dt, force: DiscreteModel) -> DiscreteModel:
    """Inputs [force, S]: triangle hold for the slow modes, second difference for
    the fast ones (docs/theory.md section 6.9), the sampled force channel
    ``force`` kept as it is. States: modal [q; q'], then the memory state when
    any mode takes the second difference. The S'' column is split by rows into
    the slow and the fast modes' parts (each state belongs to one mode), each
    sampled through the whole A with its hold: by superposition right whatever
    couples the modes (a fluid with a tip mass, section 16.4).
    """
    acc, _ = sensor_model(sensor, n_modes=n_modes, base_input="acceleration")
    Ad = force.Ad
    A, C, Bs = acc.A, acc.C, acc.B[:, 1]
    slow = omega * dt / (2 * np.pi) < FOH_LIMIT
    on_slow = slow[_state_modes(acc.state_names)]
    Bb = np.zeros(len(Bs))
    Db = np.zeros(C.shape[0])
    if np.any(on_slow):
        Bslow = np.where(on_slow, Bs, 0.0)
        # C B_S = 0 (C reads positions, B_S drives accelerations): s^2 C (sI - A)^-1 B_S
        # is proper, with the realisation (A, A^2 B_S, C, C A B_S)
        slow_model = LinearModel(A=A, B=(A @ A @ Bslow)[:, None], C=C,
                                 D=(C @ A @ Bslow)[:, None], input_names=("base",),
                                 output_names=acc.output_names, state_names=acc.state_names)
        sd = slow_model.discretize(dt, hold="triangle")
        Bb, Db = sd.Bd[:, 0], Db + sd.D[:, 0]
    dm = DiscreteModel(Ad=Ad, Bd=np.column_stack([force.Bd[:, 0], Bb]), C=C.copy(),
                       D=np.column_stack([force.D[:, 0], Db]), dt=float(dt))
    if np.all(on_slow):
        return dm
    # the fast modes: their S'' column, turned into a position input
    fast = LinearModel(A=A, B=np.where(on_slow, 0.0, Bs)[:, None], C=C,
                       D=np.zeros((C.shape[0], 1)), input_names=("base",),
                       output_names=acc.output_names, state_names=acc.state_names)
    with_acc = DiscreteModel(Ad=Ad, Bd=np.column_stack([dm.Bd, fast.discretize(dt).Bd[:, 0]]),
                             C=dm.C, D=np.column_stack([dm.D, np.zeros(C.shape[0])]),
                             dt=float(dt))
    two = position_input(with_acc, base_column=2)
    # both base columns carry the same S: add them
    return DiscreteModel(Ad=two.Ad, Bd=np.column_stack([two.Bd[:, 0],
                                                        two.Bd[:, 1] + two.Bd[:, 2]]),
                         C=two.C, D=np.column_stack([two.D[:, 0], two.D[:, 1] + two.D[:, 2]]),
                         dt=float(dt))


def _state_modes(names) -> np.ndarray:
    """The mode index of each state from its name ``q<i>...`` (0-based)."""
    return np.array([int(re.match(r"q(\d+)", name).group(1)) - 1 for name in names],
                    dtype=int)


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
        raise ParameterError("a base-position input needs a model without base-acceleration "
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


@dataclass(frozen=True)
class LoopPlant:
    """The discretised stage + cantilever of one sub-step (docs/theory.md section 8.7).

    ``x1 = Phi x0 + gv v + g0 f0 + g1 f1`` over a sub-step of ``h`` [s] with the
    drive v held and the force linear from f0 to f1; ``cV x + DV f`` is the
    voltage, ``cW x + DW f`` the tip deflection and ``cWd x`` its rate; alpha,
    beta the deflection and rate per unit of end force (the implicit contact
    solve, section 8.3). State [eta (n), eta' (n), a, a'].
    """

    Phi: np.ndarray  # (N, N)
    gv: np.ndarray  # (N,) per metre of drive g_s u - h
    g0: np.ndarray  # (N,) per newton of force at the start of the sub-step
    g1: np.ndarray  # (N,) per newton of force at its end
    cV: np.ndarray  # (N,) [V per unit of state]
    DV: float  # [V/N]
    cW: np.ndarray  # (N,)
    DW: float  # [m/N]
    cWd: np.ndarray  # (N,)
    alpha: float  # [m/N]
    beta: float  # [m/s/N]
    ia: int  # index of the advance a
    iad: int  # index of its rate a'
    h: float  # sub-step [s]
    n_modes: int

    def predicted(self):
        """(Ad, Bd, C, D, rate, rate_f): the sub-step as one recursion
        x+ = Ad x + Bd u of the *predicted* state p = x - g1 f (the state
        before the contact correction), inputs u = [v, f] with f the force at
        the start of the sub-step (the end force of the one before), whose
        outputs y = C x + D u of the state before the update are those of
        the state after it (C Ad, C Bd as the output rows); and the row
        ``rate . p + rate_f f`` of the state after the update.

        From ``x1 = Phi x0 + gv v + g0 f0 + g1 f1`` and x0 = p0 + g1 f0:
        ``p1 = Phi p0 + gv v + (Phi g1 + g0) f0``, so the correction folds
        into the force column. The outputs are the advance a and the tip
        deflection w_L of p1, so that the implicit contact's
        d* = a - z_s - w_L; the row gives d'* + z_s' = a' + DW f0 / h - w_L'
        (docs/theory.md section 8.3), which only a rate-dependent law reads.
        """
        Bd = np.column_stack([self.gv, self.Phi @ self.g1 + self.g0])
        C = np.zeros((2, self.Phi.shape[0]))
        C[0, self.ia] = 1.0
        C[1] = self.cW
        rate = -self.cWd
        rate[self.iad] += 1.0
        return self.Phi, Bd, C @ self.Phi, C @ Bd, rate, self.DW / self.h


def stage_and_beam(sensor: Sensor, stage, *, n_modes: int) -> LinearModel:
    """Stage and DPM-n cantilever as one continuous linear system.

    State [eta (n), eta' (n), a, a'] with ``x_b' = A x_b + B_S S'' + B_f f``
    (the static-correction realisation of :func:`~piezocantilever.models.dpm`),
    ``S'' = omega^2 a + 2 zeta omega a' - omega^2 v`` and ``a'' = -S''``
    (``stage``: a :class:`piezocantilever.control.Stage`, or any record with
    ``omega`` [rad/s] and ``damping_ratio``; drive v = g_s u - h). Inputs [drive v [m], force
    f [N]]; outputs [voltage, tip_deflection] of the cantilever (their state
    rows padded with zeros for the stage states), N = 2 n + 2 states.
    """
    rz = dpm(sensor, n_modes, form="static-correction").realization
    nb = rz.n_states
    N = nb + 2
    ia, iad = nb, nb + 1
    w, z = stage.omega, stage.damping_ratio
    A = np.zeros((N, N))
    A[:nb, :nb] = rz.A
    BS, Bf = rz.B[:, 0], rz.B[:, 1]
    A[:nb, ia] += BS * w ** 2
    A[:nb, iad] += BS * 2 * z * w
    A[ia, iad] = 1.0
    A[iad, ia] = -w ** 2
    A[iad, iad] = -2 * z * w
    B = np.zeros((N, 2))
    B[:nb, 0] = -BS * w ** 2
    B[iad, 0] = w ** 2
    B[:nb, 1] = Bf
    iv, iw = rz.output_index("voltage"), rz.output_index("tip_deflection")
    C = np.zeros((2, N))
    C[:, :nb] = rz.C[[iv, iw]]
    D = np.zeros((2, 2))
    D[:, 1] = rz.D[[iv, iw], 1]
    if np.any(rz.D[[iv, iw], 0] != 0):
        raise LoopError("the cantilever's outputs must not feed through S''")
    return LinearModel(A=A, B=B, C=C, D=D, input_names=("drive", "force"),
                       output_names=("voltage", "tip_deflection"),
                       state_names=tuple(rz.state_names) + ("advance", "advance_rate"),
                       input_units=("m", "N"), output_units=("V", "m"),
                       name=f"stage+{rz.name}")


def loop_plant(sensor: Sensor, stage, *, n_modes: int, h: float) -> LoopPlant:
    """:func:`stage_and_beam` sampled over a sub-step h [s]: ZOH for the
    amplifier drive, a linear (triangle) force.

    For f(t) = f0 + (f1 - f0) t / h the exact sample is
    ``x1 = Phi x0 + Gamma1 [v, f0] + Gamma2_f (f1 - f0)``
    (:func:`~piezocantilever.models.statespace.hold_integrals`), kept in the
    state x, not the causal state of ``LinearModel.discretize``: the end force
    f1 is solved implicitly from the contact law at the end of the sub-step.
    """
    m = stage_and_beam(sensor, stage, n_modes=n_modes)
    A = m.A
    N = A.shape[0]
    ia, iad = N - 2, N - 1
    Phi, G1, G2 = hold_integrals(A, m.B, h)
    gv, Ga, Gb = G1[:, 0], G1[:, 1], G2[:, 1]
    cV, cW = m.C[0], m.C[1]
    if np.max(np.abs(cW @ m.B)) > 0:
        raise LoopError("tip deflection must not depend on the inputs directly")
    cWd = cW @ A
    DV, DW = float(m.D[0, 1]), float(m.D[1, 1])
    g1 = Gb
    alpha = float(cW @ g1 + DW - g1[ia])
    beta = float(cWd @ g1 + DW / h - g1[iad])
    return LoopPlant(Phi=np.ascontiguousarray(Phi), gv=gv.copy(), g0=(Ga - Gb).copy(),
                     g1=g1.copy(), cV=cV.copy(), DV=DV, cW=cW.copy(), DW=DW,
                     cWd=np.ascontiguousarray(cWd), alpha=alpha, beta=beta, ia=ia,
                     iad=iad, h=h, n_modes=n_modes)

