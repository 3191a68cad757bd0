"""The loop's plant: the stage and the DPM cantilever as one linear system,
sampled over a plant sub-step (docs/theory.md section 8.7).

:func:`stage_and_beam` assembles the continuous system, :func:`sample_plant`
samples it with :func:`~piezocantilever.models.statespace.hold_integrals`,
the one discretisation of the package (docs/theory.md section 10.1): the
amplifier drive held (ZOH), the contact force linear over the sub-step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import LoopError
from ..models import dpm
from ..models.statespace import LinearModel, hold_integrals
from ..parameters import Sensor
from .stage import Stage

__all__ = ["SampledPlant", "stage_and_beam", "sample_plant", "row_compressed"]


@dataclass(frozen=True)
class SampledPlant:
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
    A: np.ndarray  # the continuous system matrix (for its sparsity pattern)


def stage_and_beam(sensor: Sensor, stage: Stage, *, n_modes: int) -> LinearModel:
    """Stage and DPM-n cantilever as one continuous linear system.

    State [eta (n), eta' (n), a, a'] with ``x_b' = A x_b + B_S S'' + B_f f``
    (the static-correction realisation of :func:`~piezocantilever.models.dpm`),
    ``S'' = omega^2 a + 2 zeta omega a' - omega^2 v`` and ``a'' = -S''``
    (stage of :mod:`.stage`, drive v = g_s u - h). Inputs [drive v [m], force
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


def sample_plant(sensor: Sensor, stage: Stage, *, n_modes: int, h: float) -> SampledPlant:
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
    return SampledPlant(Phi=np.ascontiguousarray(Phi), gv=gv.copy(), g0=(Ga - Gb).copy(),
                        g1=g1.copy(), cV=cV.copy(), DV=DV, cW=cW.copy(), DW=DW,
                        cWd=np.ascontiguousarray(cWd), alpha=alpha, beta=beta, ia=ia,
                        iad=iad, h=h, n_modes=n_modes, A=A)


def row_compressed(M: np.ndarray, A: np.ndarray):
    """(indptr, indices, values) of M = expm(A h) on the structural pattern
    of the exponential: entry (i, l) is kept when state l reaches state i
    through the graph of A (its transitive closure); every other entry is
    zero in exact arithmetic."""
    R = (A != 0) | np.eye(A.shape[0], dtype=bool)
    while True:
        R2 = R | ((R.astype(np.int64) @ R.astype(np.int64)) > 0)
        if np.array_equal(R2, R):
            break
        R = R2
    ptr = np.concatenate([[0], np.cumsum(R.sum(axis=1))]).astype(np.int64)
    idx = np.nonzero(R)[1].astype(np.int64)
    return ptr, idx, np.ascontiguousarray(M[R])
