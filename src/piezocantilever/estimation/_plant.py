"""The sensor model the estimators invert: DPM-n in its static-correction
realisation (MODEL.md section 3), inputs [force, base], sampled.

Force channel: ``x' = A x + B_f f``, ``V = C x + D_res f`` with the residual
flexibility D_res of the modes left out, so the model is exact in the static
limit for every n. The force is taken as held over each sample (ZOH).

Base channel. For base acceleration S'' the model is used as is (ZOH in S'').
For base position S, the beam is driven by S'' = s^2 S. Because C reads
positions only and B_S drives accelerations only, C B_S = 0 (the very
product the paper divides by, MODEL.md section 6), so

    C (sI - A)^{-1} B_S s^2 = C A^2 (sI - A)^{-1} B_S + C A B_S + s C B_S
                            = C A^2 (sI - A)^{-1} B_S + C A B_S,

a proper realisation (A, A^2 B_S, C, C A B_S) of the S -> V map; it uses the
identity s^2 (sI - A)^{-1} = s I + A + A^2 (sI - A)^{-1}. A sampled position
is smooth, so this channel is discretised with a first-order (triangle)
hold, which is exact for piecewise-linear S; a ZOH in S would lag by half a
sample, 8 % of the base-induced voltage at 25 kHz and 1 MHz sampling. The
FOH is made causal by the state shift xi = x - Gamma_2 S (Franklin, Powell
and Workman, Digital Control of Dynamic Systems, 3rd ed., section 6.3.2).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.signal

from ..models import dpm
from ..models.statespace import DiscreteModel, LinearModel, zoh
from ..parameters import Sensor

__all__ = ["Plant", "sampled_plant", "continuous_plant"]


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


def continuous_plant(sensor: Sensor, n_modes: int, base_input: str) -> tuple[LinearModel,
                                                                              np.ndarray]:
    """The continuous model with inputs [force, base] (see module docstring)."""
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


def sampled_plant(sensor: Sensor, n_modes: int, base_input: str, dt: float) -> Plant:
    """The sampled model the estimators use; see the module docstring."""
    lm, omega = continuous_plant(sensor, n_modes, base_input)
    A, C = lm.A, lm.C
    Ad, Bdf = zoh(A, lm.B[:, [0]], dt)
    if base_input == "position":
        # FOH: x[k+1] = Ad x + G1 S[k] + G2 S[k+1]; with xi = x - G2 S it is causal
        # scipy returns the causal form B = G1 + Ad G2, D + C G2
        _, Bdb, _, Ddb, _ = scipy.signal.cont2discrete((A, lm.B[:, [1]], C, lm.D[:, [1]]),
                                                       dt, method="foh")
    else:
        _, Bdb = zoh(A, lm.B[:, [1]], dt)
        Ddb = lm.D[:, [1]]
    dm = DiscreteModel(Ad=Ad, Bd=np.hstack([Bdf, Bdb]), C=C.copy(),
                       D=np.hstack([lm.D[:, [0]], Ddb]), dt=float(dt))
    return Plant(discrete=dm, continuous=lm, base_input=base_input, n_modes=n_modes,
                 omega=omega)
