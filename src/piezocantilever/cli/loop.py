"""``piezocantilever loop``: closed-loop force control of the paper's Fig. 4
(docs/theory.md section 8) on a simulated sample.

``--out`` writes every signal as a CSV column with its SI unit suffix
(``time_s``, ``desired_force_n``, ``true_force_n``, ``stage_command_v``, ...;
``dropout`` is 1 where the voltage sensor dropped out, else 0).
"""

from __future__ import annotations

import argparse

import numpy as np

from ..errors import LoopError, ParameterError
from ..limits import check_memory
from ..signals import SPEC_HELP
from ..io.naming import snake_keys
from ._data import add_columns_argument, data_inputs, read_trajectory, trajectory_columns
from .common import (TABLE_SUFFIXES, add_flags, add_modes_argument, add_output_arguments,
                     add_quantity, command, commit, declare_outputs, finish, load_sensor, note,
                     quantity)

_SIGNALS = 20  # recorded signals per controller step, with the loop's working arrays
MAX_PLANT_STEPS = 2e9  # plant sub-steps of 1 us: half an hour of simulated time
MIN_DURATION = 1e-3  # s: twice the smoothing window of LoopResult.metrics


def _window(text: str) -> tuple[float, float]:
    a, sep, b = str(text).partition(":")
    if not sep:
        raise argparse.ArgumentTypeError(f"{text[:40]!r} is not START:STOP in seconds")
    t = quantity("s", minimum=0.0, inclusive=True, what="--dropout")
    return t(a.strip()), t(b.strip())


def add_loop_arguments(p, *, sample_required: bool = True) -> None:
    """Options the loop and characterize commands share."""
    add_flags(p, "--sample", required=sample_required)
    p.add_argument("--controller", default="mrcpe", choices=["mrcpe", "pi"],
                   help="stage controller (default mrcpe)")
    p.add_argument("--estimator", default="kalman",
                   choices=["kalman", "lpm", "inverse", "observer"],
                   help="force estimator (default kalman; the DPM-based ones invert the "
                        "static-correction form)")
    add_flags(p, "--rate")
    add_modes_argument(p, flag="--plant-modes", default=8,
                       help="modes of the simulated cantilever (the plant)")
    add_modes_argument(p, default=4, help="modes of the estimator's DPM")
    p.add_argument("--no-hysteresis", action="store_true", help="stage without hysteresis")
    p.add_argument("--no-noise", action="store_true", help="noiseless sensors")
    add_quantity(p, "--noise-scale", "", "multiply both sensor noises (fault injection; "
                 "default 1)", inclusive=True, default=1.0)
    add_flags(p, "--surface")
    p.add_argument("--drift", default=None, metavar="SPEC",
                   help="surface drift signal [m], e.g. ramp:1e-8 (10 nm/s)")
    add_flags(p, "--assumed-stiffness", "--integral-rate")
    p.add_argument("--dropout", type=_window, action="append", default=[],
                   metavar="START:STOP", help="voltage sensor returns NaN in this window [s]")
    add_flags(p, "--seed", help="noise seed (default 0)")


def loop_setup(args, duration: float) -> dict:
    """Keyword arguments of :func:`simulate_loop` from the parsed options, a run
    whose recorded signals or plant steps are beyond the limits refused."""
    from ..control import Acquisition, Faults, Numerics, Stage, Surface, parse_sample
    from ..control.sample import parse_drift
    steps, plant = duration * args.rate, duration / 1e-6
    check_memory(8.0 * _SIGNALS * steps, what=f"{steps:.3g} controller steps of recorded "
                 "signals", flag="--duration", hint="shorten the run or lower --rate")
    if plant > MAX_PLANT_STEPS:
        raise ParameterError(f"--duration {duration:g} s is {plant:.3g} plant steps of 1 us, "
                             f"more than {MAX_PLANT_STEPS:.0e} (hours of work); shorten the run")
    sample = parse_sample(args.sample)
    return dict(sample=sample, controller=args.controller, estimator=args.estimator,
                stage=Stage(hysteresis=None) if args.no_hysteresis else Stage(),
                numerics=Numerics(plant_modes=args.plant_modes, estimator_modes=args.modes),
                surface=Surface(position=args.surface,
                                drift=parse_drift(args.drift, duration=duration)),
                reference=force_reference(args, sample),
                acquisition=Acquisition(rate_hz=args.rate, noise=not args.no_noise),
                faults=Faults(dropouts=tuple(args.dropout), noise_scale=args.noise_scale),
                seed=args.seed)


def force_reference(args, sample):
    """The :class:`~piezocantilever.control.ForceReference` of the flags: the assumed
    stiffness (default: the sample's at 100 nN) and the outer integral's rate."""
    from ..control import ForceReference
    return ForceReference(**{"assumed_stiffness": args.assumed_stiffness
                             or sample.nominal_stiffness(100e-9),
                             **({} if args.integral_rate is None
                                else {"integral_rate": args.integral_rate})})


def register(sub) -> None:
    p = command(sub, "loop", run, help="closed-loop force control on a simulated sample")
    add_loop_arguments(p)
    p.add_argument("--trajectory", required=True, metavar="SPEC",
                   help=f"desired force [N]: {SPEC_HELP}; or a file (.csv, .h5, .npy) with "
                        "time and force columns")
    add_flags(p, "--duration")
    add_quantity(p, "--metrics-start", "s", "judge the tracking from this time on [s] (default: "
                 "after the 10 ms settling window, counted from the step of a step trajectory; "
                 "docs/theory.md section 21)", inclusive=True)
    add_columns_argument(p)
    p.add_argument("--strict", action="store_true",
                   help="refuse (status 2, nothing written) a run whose tracking carries a "
                        "warning: error beyond the limits of docs/theory.md section 21, "
                        "contact lost, the stage saturated or the loop diverged")
    add_output_arguments(p, out="write every signal as a CSV", plot="draw the forces, the base "
                                                                    "motion and the command")


def run(args) -> int:
    from ..control import simulate_loop
    traj_file = args.trajectory if args.trajectory.lower().endswith(TABLE_SUFFIXES) else None
    outs, out, plot = declare_outputs(args, inputs=data_inputs(traj_file))
    if args.duration < MIN_DURATION:
        raise ParameterError(f"--duration {args.duration:g} s is shorter than "
                             f"{MIN_DURATION:g} s, the window the settling-time figure "
                             "averages over")
    if args.metrics_start is not None and args.metrics_start >= args.duration:
        raise ParameterError(f"--metrics-start {args.metrics_start:g} s is not before the end "
                             f"of the run (--duration {args.duration:g} s)")
    sensor = load_sensor(args)
    kw = loop_setup(args, args.duration)
    columns = trajectory_columns(args, traj_file)  # without a file, a --columns flag is refused
    trajectory = read_trajectory(traj_file, columns=columns) if traj_file else args.trajectory
    res = simulate_loop(sensor, trajectory=trajectory, duration=args.duration, **kw)
    body = snake_keys(res.to_dict(start=args.metrics_start))
    if args.strict and body["warnings"]:
        raise LoopError(f"--strict: {body['warnings'][0]}"
                        + (f" (and {len(body['warnings']) - 1} more)"
                           if len(body["warnings"]) > 1 else ""))
    # every signal a column with its unit suffix (``dropout`` is 1 in a dropout)
    commit(outs, out=out, columns=lambda: (res.columns(), res.column_units()), plot=plot,
           figure=res.plot)
    note(*body["warnings"], prefix="warning: ")
    return finish(args, body, sensor=sensor, out=out, plot=plot,
                  text=lambda: _print(body, res.diverged))


def _print(body, diverged: bool) -> None:
    st = body["settling_time_s"]
    print(f"rms error {_nano(body['rms_error_n'])}, max error {_nano(body['max_error_n'])}"
          + (f", settling time {st * 1e3:.4g} ms" if st is not None else "")
          + f", stage saturated: {'yes' if body['saturated'] else 'no'}"
          + (", diverged: yes" if diverged else ""))
    tr = body["tracking"]
    rel = tr["rms_error_relative"]
    print(f"tracking from {tr['window_start_s'] * 1e3:.4g} ms: "
          + (f"rms error {100 * rel:.3g} % of the demand" if rel is not None
             else "not determined")
          + f", contact losses {tr['contact_loss_count']}"
          + (", within limits" if tr["ok"] else ", see the warnings"))


def _nano(v) -> str:
    return f"{v * 1e9:.4g} nN" if v is not None and np.isfinite(v) else "not finite"
