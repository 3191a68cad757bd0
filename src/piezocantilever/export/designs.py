"""The export designs: everything one export of an estimator or of the whole
force controller writes, assembled from what the Python objects run
(docs/theory.md section 14; the readers are in :mod:`.realization`)."""

from __future__ import annotations

import contextlib
import math
import warnings

from ..control import (MRCPE, Acquisition, ForceReference, Numerics, Sample, Stage, Surface,
                       make_controller)
from ..control.controllers import pi_observers
from ..control.loop import loop_estimator
from ..errors import ExportError
from ..estimation import EstimationError, NyquistWarning, make_estimator
from ..io.jsonio import to_jsonable
from ..parameters import Sensor
from ..readout.noise import bridge_johnson_density
from ..validation import number, positive
from .precision import single_precision_criterion, vso_recursion
from .realization import (Design, check_estimator_name, const,
                          hold_assumptions, linear_parts, paper_parts)

__all__ = ["design_estimator", "design_controller"]


def _estimator(name: str, sensor, *, dt: float, n_modes: int, options,
               base_input: str = "position", stage=None):
    """The estimator the design exports, built as :func:`design_estimator`
    builds it or, given the loop's ``stage`` and no ``options``, as the loop
    does (:func:`~piezocantilever.control.loop.loop_estimator`). Returns
    (estimator, constants, precision model, the Design fields of its
    realisation) (:mod:`.realization`)."""
    try:
        if stage is not None and not options:
            est = loop_estimator(name, sensor, dt=dt, n_modes=n_modes,
                                 voltage_sigma_density=bridge_johnson_density(sensor),
                                 position_rms=stage.sensor.noise_rms)
        else:
            est = make_estimator(name, sensor, dt=dt, n_modes=n_modes, base_input=base_input,
                                 **options)
    except (EstimationError, TypeError) as exc:
        raise ExportError(f"estimator {name!r}: {exc}") from None
    form, consts, extra, pm = paper_parts(est) if name == "observer" else linear_parts(est)
    n = (est.inverse_filter if name == "observer" else est.discrete_filter()).Ad.shape[0]
    return est, consts, pm, dict(form=form, predictor=any(c.name == "PA" for c in consts),
                                 n_states=int(n), extra=tuple(extra), estimator_object=est)


@contextlib.contextmanager
def _noted(notes: list, *, loop: bool):
    """The warnings of the block appended to ``notes``: every one, NyquistWarning
    always shown (an estimator); every UserWarning, each shown (the loop)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", Warning if loop else NyquistWarning)
        yield
    notes += [str(w.message) for w in caught
              if issubclass(w.category, UserWarning if loop else Warning)]


def _info(est, notes, **more) -> dict:
    """The description of a design: the estimator's notes and info, the warnings."""
    return {"notes": list(est.notes), "estimator_info": to_jsonable(getattr(est, "info", {})),
            "warnings": notes, **more}


def _rate(estimator: str, rate_hz) -> float:
    check_estimator_name(estimator)
    return positive(rate_hz, where="rate", unit="Hz", error=ExportError)


def design_estimator(sensor: Sensor, *, estimator: str = "kalman", n_modes: int = 4,
                     rate_hz: float = 100e3, base_input: str = "position",
                     **options) -> Design:
    """The export design of a causal force estimator.

    Parameters
    ----------
    sensor : Sensor
    estimator : {"kalman", "inverse", "lpm", "observer"}
        ``offline`` is refused: it has no causal step.
    n_modes : int
        Modes of the DPM it inverts (ignored by ``lpm``).
    rate_hz : float
        Sample rate [Hz].
    base_input : {"position", "acceleration"}
    **options
        Passed to :func:`~piezocantilever.estimation.make_estimator`
        (``bandwidth_hz``, ...).

    Returns
    -------
    Design

    Examples
    --------
    >>> from piezocantilever import presets
    >>> d = design_estimator(presets.prc400(), estimator="kalman", rate_hz=100e3)
    >>> d.form, d.predictor, d.n_states
    ('modal', True, 10)
    """
    rate_hz = _rate(estimator, rate_hz)
    dt, notes = 1.0 / rate_hz, []
    with _noted(notes, loop=False):
        est, consts, pm, parts = _estimator(estimator, sensor, dt=dt, n_modes=n_modes,
                                            options=options, base_input=base_input)
    info = _info(est, notes, hold_assumptions=hold_assumptions(sensor, estimator, n_modes,
                                                               base_input, dt, in_loop=False))
    if estimator != "observer":
        info["output_names"] = list(est.output_names)
    info["single_precision"] = single_precision_criterion(pm)
    opts = {"estimator": estimator, "n_modes": int(n_modes), "rate_hz": rate_hz,
            "base_input": base_input, **{k: to_jsonable(v) for k, v in options.items()}}
    est.reset()
    return Design(kind="estimator", estimator=estimator, controller=None,
                  base_input=base_input, dt=dt,
                  constants=tuple([const("DT", dt, "s", "sample time")] + consts), info=info,
                  sensor=sensor, options=opts, **parts)


# ---------------------------------------------------------------------------
# controller

def _check_surface(stage, surface_position: float) -> None:
    number(surface_position, where="surface position", unit="m", error=ExportError)
    lo_v, hi_v = stage.voltage_limits
    lo_t, hi_t = stage.travel
    u0 = surface_position / stage.gain
    if not (lo_v <= u0 <= hi_v and lo_t <= surface_position <= hi_t):
        raise ExportError(f"surface position {surface_position!r} m is outside the stage's "
                          "reach")


def _reference_constants(sensor, reference, stage, surface_position: float) -> list:
    """The desired-motion block, the outer integral and the stage limits."""
    lo_v, hi_v = stage.voltage_limits
    lo_t, hi_t = stage.travel
    return [
        const("K_C", sensor.stiffness, "N/m", "cantilever tip stiffness k = 3 EI / L^3 "
              "(tip deflection w_L = f_hat / k)"),
        const("K_ASSUMED", reference.assumed_stiffness, "N/m", "assumed sample stiffness "
              "k_a (desired indentation f_d / k_a)"),
        const("COMP", 1.0 / reference.assumed_stiffness + 1.0 / sensor.stiffness, "m/N",
              "compliance 1/k_a + 1/k: desired advance per newton (feed-forward of f_d' and "
              "f_d'')"),
        const("OMEGA_I", reference.integral_rate, "rad/s", "outer force-integral crossover "
              "omega_I"),
        const("TOL_TRACK", reference.tracking_tolerance, "m", "the outer integral freezes "
              "while |a_meas - a_d| exceeds this"),
        const("TRAVEL_LO", lo_t, "m", "lower travel limit of the advance (a_d clamp)"),
        const("TRAVEL_HI", hi_t, "m", "upper travel limit of the advance (a_d clamp)"),
        const("U_LO", lo_v, "V", "lowest amplifier command"),
        const("U_HI", hi_v, "V", "highest amplifier command"),
        const("STAGE_GAIN", stage.gain, "m/V", "stage gain g_s (initial command = position / "
              "g_s)"),
        const("INITIAL_POSITION", surface_position, "m", "surface position along the advance "
              "at start (NAME_init)")]


def _law_constants(ctrl, stage, *, dt: float, dt_loop: float) -> tuple[list, list, dict]:
    """(constants, precision model, observers' description) of the MRC-PE or PI law."""
    cr = ctrl.record(stage, dt=dt)
    if not isinstance(ctrl, MRCPE):
        po, vo = pi_observers(dt)
        obs = {"note": "the loop's observers beside a PI only feed its recorded estimates; "
                       "the exported PI step leaves them out",
               "position_observer": vars(po), "velocity_observer": vars(vo)}
        return ([const("KP", cr.kp, "V/m", "PI proportional gain kp"),
                 const("KI", cr.ki, "V/(m s)", "PI integral gain ki")], [], obs)
    consts = [
        const("K0_POS", cr.position.k0, "1/s", "position observer (a -> a') gain k0"),
        const("K1_POS", cr.position.k1, "m/s^2", "position observer switching gain k1"),
        const("K2_POS", cr.position.k2, "1/s^2", "position observer gain k2"),
        const("K0_VEL", cr.velocity.k0, "1/s", "velocity observer (a' -> a'') gain k0"),
        const("K1_VEL", cr.velocity.k1, "m/s^3", "velocity observer switching gain k1"),
        const("K2_VEL", cr.velocity.k2, "1/s^2", "velocity observer gain k2"),
        const("SLOPE", cr.slope, "1/s", "sliding-surface slope lambda"),
        const("GAIN", cr.gain, "m/s^2", "switching gain K"),
        const("BOUNDARY", cr.boundary, "m/s", "boundary layer Phi of sat(s / Phi)"),
        const("B_HAT", cr.b_hat, "m/s^2/V", "input gain b_hat used by the law"),
        const("DAMP", cr.damp, "1/s", "stage model 2 zeta_s omega_s in f_n"),
        const("OMEGA_SQ", cr.omega_sq, "1/s^2", "stage model omega_s^2 in f_n")]
    pm = [("position observer", *vso_recursion(cr.position.k0, cr.position.k2, dt_loop)),
          ("velocity observer", *vso_recursion(cr.velocity.k0, cr.velocity.k2, dt_loop))]
    obs = {"position_observer": vars(ctrl.position_observer),
           "velocity_observer": vars(ctrl.velocity_observer)}
    return consts, pm, obs


def design_controller(sensor: Sensor, *, controller: str = "mrcpe", sample,
                      estimator: str = "kalman", n_modes: int = 4, rate_hz: float = 100e3,
                      stage=None, surface_position: float = 2e-6, reference=None,
                      estimator_options: dict | None = None,
                      plant_step: float = 1e-6) -> Design:
    """The export design of the whole force controller of the loop
    (docs/theory.md section 8): estimator, desired-motion block with its
    outer integral, the two cascaded observers and the MRC-PE or PI law,
    with the amplifier clip.

    Parameters
    ----------
    sensor : Sensor
    controller : {"mrcpe", "pi"}
        Designed for ``stage`` at ``rate_hz`` as the loop designs it
        (:func:`~piezocantilever.control.make_controller`).
    sample : Sample
        The sample of the test record; its stiffness at 100 nN is the
        assumed k_a unless ``reference`` is given.
    estimator : {"kalman", "inverse", "lpm", "observer"}
        Built as :func:`~piezocantilever.control.simulate_loop` builds it
        (base position input), unless ``estimator_options`` are given.
    n_modes : int
        Modes of the estimator's DPM.
    rate_hz : float
        Controller rate [Hz].
    stage : Stage, optional
        Default :class:`~piezocantilever.control.Stage`.
    surface_position : float
        Surface position along the advance found on approach [m]; the
        state that ``NAME_init`` starts from.
    reference : ForceReference, optional
    estimator_options : dict, optional
        Options of :func:`~piezocantilever.estimation.make_estimator`.
    plant_step : float
        The loop's plant sub-step [s] (``simulate_loop``'s default). The
        loop's controller period is h n_sub with n_sub = ceil(dt / plant_step)
        and h = dt / n_sub, which may differ from 1 / rate in the last bit;
        the observers and the outer integral use it, so the export does too.

    Returns
    -------
    Design
    """
    rate_hz = _rate(estimator, rate_hz)
    dt = 1.0 / rate_hz
    if controller not in ("mrcpe", "pi"):
        raise ExportError(f"controller = {controller!r} must be 'mrcpe' or 'pi'")
    if not isinstance(sample, Sample):
        raise ExportError(f"sample must be a Sample, got {type(sample).__name__}")
    stage = stage or Stage()
    _check_surface(stage, surface_position)
    positive(plant_step, where="plant_step", unit="s", error=ExportError)
    if reference is None:
        reference = ForceReference(assumed_stiffness=sample.nominal_stiffness(100e-9))
    notes = []
    with _noted(notes, loop=True):
        est, ec, pm, parts = _estimator(estimator, sensor, dt=dt, n_modes=n_modes,
                                        options=estimator_options or {}, stage=stage)
        ctrl = make_controller(controller, stage, dt=dt)
    n_sub = max(1, int(math.ceil(dt / plant_step - 1e-9)))
    dt_loop = (dt / n_sub) * n_sub
    law, pm_law, obs = _law_constants(ctrl, stage, dt=dt, dt_loop=dt_loop)
    consts = ([const("DT", dt_loop, "s", "controller period (the loop's h n_sub) of the "
                     "observers and the outer integral")] + ec
              + _reference_constants(sensor, reference, stage, surface_position) + law)
    pm = pm + pm_law
    info = _info(
        est, notes, controller=to_jsonable(ctrl.to_dict()), observers=to_jsonable(obs),
        reference={"assumed_stiffness_n_per_m": reference.assumed_stiffness,
                   "integral_rate_rad_s": reference.integral_rate,
                   "tracking_tolerance_m": reference.tracking_tolerance},
        stage={"resonance_hz": stage.resonance_hz, "damping_ratio": stage.damping_ratio,
               "gain_m_per_v": stage.gain, "travel_m": list(stage.travel),
               "voltage_limits_v": list(stage.voltage_limits),
               "hysteresis": stage.hysteresis is not None},
        sample=to_jsonable(sample.to_dict()),
        hold_assumptions=hold_assumptions(sensor, estimator, n_modes, "position", dt,
                                          in_loop=True),
        # the outer integral and the PI integrator or the law's time-delay form
        single_precision=single_precision_criterion(pm, integrators=2))
    opts = {"controller": controller, "estimator": estimator, "n_modes": int(n_modes),
            "rate_hz": rate_hz, "surface_position_m": float(surface_position),
            "plant_step_s": float(plant_step),
            "sample": to_jsonable(sample.to_dict()),
            "estimator_options": to_jsonable(estimator_options or {})}
    loop = dict(sample=sample, controller=ctrl, estimator=est, stage=stage,
                surface=Surface(position=float(surface_position)), reference=reference,
                acquisition=Acquisition(rate_hz=rate_hz),
                numerics=Numerics(estimator_modes=int(n_modes), plant_step=float(plant_step)))
    est.reset()
    return Design(kind="controller", estimator=estimator, controller=controller,
                  base_input="position", dt=dt, constants=tuple(consts), info=info,
                  sensor=sensor, options=opts, loop=loop, **parts)
