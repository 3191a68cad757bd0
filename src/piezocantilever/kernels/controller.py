"""The controller period of the closed loop, compiled (docs/theory.md sections
8.4-8.6 and 14.3): the desired-motion block with its outer integral, the
observers a -> a' -> a'', the MRC-PE or PI law with the amplifier clip, and
the controller's safe state. :func:`piezocantilever.kernels.loop.run_loop`
calls :func:`controller_period` once per period; the exported C step
(``piezocantilever.export``, templates/controller_step.c) is the same
statements in the same order.
"""

from __future__ import annotations

import math

from .jit import kernel
from .observers import vso_step

__all__ = ["MRCPE", "PI", "controller_period", "desired_motion", "stage_law"]

MRCPE, PI = 0, 1  # Controller.law (kernels.loop.Controller)


@kernel(inline=True)
def desired_motion(act, ref, fd, fh, am, u, cs, dt):  # pragma: no cover - compiled
    """The desired advance a_d (paper Fig. 4, docs/theory.md section 8.4),
    clamped to the travel, and the outer integral ``cs[0]`` of the force
    error, frozen while the command is clamped or the stage is far from a_d
    (anti-windup). Returns (a_d, frozen)."""
    a_d = ref.surface + fd / ref.k_assumed + fh / ref.k_c + cs[0]
    clamp = False
    if a_d > act.travel_hi:
        a_d = act.travel_hi
        clamp = True
    elif a_d < act.travel_lo:
        a_d = act.travel_lo
        clamp = True
    ferr = fd - fh
    sat_prev = (u >= act.u_hi and ferr > 0.0) or (u <= act.u_lo and ferr < 0.0)
    frozen = clamp or sat_prev or abs(am - a_d) > ref.tol_track
    if not frozen:
        cs[0] += dt * ref.omega_i * ferr / ref.k_assumed
    return a_d, frozen


@kernel(inline=True)
def stage_law(ctrl, act, am, a_d, a_d1, a_d2, vel, accel, u_prev, cs,
               dt):  # pragma: no cover - compiled
    """The MRC-PE or PI law (docs/theory.md sections 8.5-8.6; PI integrator
    ``cs[1]``) and the amplifier clip. Returns (u, clipped)."""
    if ctrl.law == MRCPE:
        lam = ctrl.slope
        e = am - a_d
        ed = vel - a_d1
        sv = ed + lam * e
        fn = -ctrl.damp * vel - ctrl.omega_sq * am
        psi = accel - fn - ctrl.b_hat * u_prev
        sat = sv / ctrl.boundary
        if sat > 1.0:
            sat = 1.0
        elif sat < -1.0:
            sat = -1.0
        u = (a_d2 - fn - psi - lam * ed - ctrl.gain * sat) / ctrl.b_hat
    else:
        e = a_d - am
        # anti-windup by conditional integration (no integration into a clamped output)
        ui = cs[1] + dt * ctrl.ki * e
        u = ctrl.kp * e + ui
        if not ((u > act.u_hi and e > 0.0) or (u < act.u_lo and e < 0.0)):
            cs[1] = ui
    clipped = False
    if u > act.u_hi:
        u = act.u_hi
        clipped = True
    elif u < act.u_lo:
        u = act.u_lo
        clipped = True
    if not math.isfinite(u):
        u = u_prev
    return u, clipped


@kernel(entry=True, inline=True)
def controller_period(ctrl, act, ref, fd, fd1, fd2, fh, am, position_missing, u, cs, obs1, obs2,
               dt, comp, external, u_ext):  # pragma: no cover - compiled
    """One controller period after the force estimate (docs/theory.md sections
    8.4-8.6 and 14.3): :func:`desired_motion`, the observers a -> a' -> a'',
    :func:`stage_law`. ``cs`` = [outer integral, PI integrator, last a_d,
    a', a'']. ``external``: the command is ``u_ext`` (software in the loop);
    the blocks still run for the record. A missing position sample or a
    non-finite demand enters the safe state of section 14.3 (``held``).

    Returns (u, frozen, clipped, held).
    """
    if position_missing or not (math.isfinite(fd) and math.isfinite(fd1)
                                and math.isfinite(fd2)):
        return (u_ext if external else u), False, False, True
    a_d, frozen = desired_motion(act, ref, fd, fh, am, u, cs, dt)
    po = ctrl.position
    vo = ctrl.velocity
    vel = vso_step(obs1, am, dt, po.k0, po.k1, po.k2)
    accel = vso_step(obs2, vel, dt, vo.k0, vo.k1, vo.k2)
    cs[2] = a_d
    cs[3] = vel
    cs[4] = accel
    if external:
        return u_ext, frozen, u_ext >= act.u_hi or u_ext <= act.u_lo, False
    u, clipped = stage_law(ctrl, act, am, a_d, fd1 * comp, fd2 * comp, vel, accel, u, cs,
                            dt)
    return u, frozen, clipped, False
