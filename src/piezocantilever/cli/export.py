"""``piezocantilever export``: a designed force estimator, or the whole force
controller, as code a real-time target runs (docs/theory.md section 14).

Writes NAME.h / NAME.c / check.c (``c``), NAME.json (``json``), NAME.mat
(``mat``), and always test_vectors.csv and manifest.json, all or nothing.
``--verify DIR`` compiles and runs the C code DIR holds (in a child
process): status 0 when the port agrees to the documented tolerance and
check.c passes, 1 when not or when it does not compile or run, 2 for a
folder that is not an export.
"""

from __future__ import annotations

import warnings
from pathlib import Path

from .common import (add_flags, add_modes_argument, add_output_arguments, command, config_dict,
                     emit_json, load_description, load_sensor, note)

ESTIMATORS = ("kalman", "inverse", "lpm", "observer", "offline")


def register(sub) -> None:
    p = command(sub, "export", run, help="export a force estimator or the force controller to "
                                         "C, JSON or MAT for a real-time target")
    p.add_argument("--estimator", choices=ESTIMATORS, default="kalman",
                   help="force estimator (default kalman; offline has no causal step and is "
                        "refused)")
    add_modes_argument(p, default=4, help="modes of the estimator's DPM (ignored by lpm)")
    add_flags(p, "--rate")
    p.add_argument("--base-input", choices=("position", "acceleration"), default="position",
                   help="the estimator's base signal (default position; a controller reads "
                        "the stage position)")
    add_flags(p, "--bandwidth")
    p.add_argument("--controller", choices=("mrcpe", "pi"), default=None,
                   help="export the whole force controller with this stage law")
    add_flags(p, "--sample", "--surface", "--assumed-stiffness", "--integral-rate")
    p.add_argument("--target", type=lambda text: [t.strip() for t in text.split(",") if t.strip()],
                   default=["c"], metavar="c|json|mat",
                   help="what to write: c, json, mat, or several separated by commas "
                        "(default c)")
    p.add_argument("--precision", choices=("double", "single"), default="double",
                   help="arithmetic of the C port (default double)")
    p.add_argument("--name", default="pc_force",
                   help="C identifier prefixing the symbols and naming the files "
                        "(default pc_force)")
    p.add_argument("--verify", default=None, metavar="DIR",
                   help="instead of exporting: compile, replay and time the export in DIR "
                        "(this compiles and runs the C code DIR holds, in a child process)")
    p.add_argument("--strict", action="store_true",
                   help="refuse (status 2, nothing written) an export that carries a "
                        "warning: single precision not enough, a test record too short for "
                        "the slowest pole, a first mode above Nyquist")
    add_output_arguments(p, out="output folder (written all or nothing)", metavar="DIR")


def _check_arguments(args) -> None:
    """The refusals that need no design (before any slow import or design)."""
    from ..errors import ExportError
    if args.verify is not None:
        if args.config or args.preset or args.out:
            raise ExportError("--verify DIR takes no CONFIG, --preset or --out")
        return
    if args.out is None:
        raise ExportError("give --out DIR (or --verify DIR)")
    if args.controller is None and args.sample is not None:
        raise ExportError("--sample needs --controller (it sets the controller's test record)")
    if args.controller is not None and args.sample is None:
        raise ExportError("--controller needs --sample SPEC (the sample of its test record "
                          "and, by default, its assumed stiffness)")
    if args.controller is not None and args.base_input != "position":
        raise ExportError("the controller reads the stage position: --base-input "
                          "acceleration applies to an estimator export only")
    from ..export import check_name
    check_name(args.name)


def run(args) -> int:
    _check_arguments(args)
    return _verify(args) if args.verify is not None else _export(args)


def _design(args, sensor):
    from ..control import parse_sample
    from ..export import design_controller, design_estimator
    from .loop import force_reference
    options = {} if args.bandwidth is None else {"bandwidth_hz": args.bandwidth}
    if args.estimator == "kalman":  # the filter assumes the config's noise, as estimate-force
        from ..readout.records import white_voltage_density
        options["voltage_noise_density"] = white_voltage_density(
            sensor, load_description(args).noise)
    if args.controller is None:
        return design_estimator(sensor, estimator=args.estimator, n_modes=args.modes,
                                rate_hz=args.rate, base_input=args.base_input, **options)
    sample = parse_sample(args.sample)
    given = args.assumed_stiffness is not None or args.integral_rate is not None
    ref = force_reference(args, sample) if given else None
    return design_controller(sensor, controller=args.controller, sample=sample,
                             estimator=args.estimator, n_modes=args.modes, rate_hz=args.rate,
                             surface_position=args.surface, reference=ref,
                             estimator_options=options or None)


def _export(args) -> int:
    from ..estimation import NyquistWarning
    from ..export import ExportError, export
    from ..export.vectors import record_length
    from ..export.writer import export_warnings
    sensor = load_sensor(args)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", NyquistWarning)
        design = _design(args, sensor)
    found = [str(w.message) for w in caught]
    pending = export_warnings(design, precision=args.precision,
                              record_info=record_length(design))
    if args.strict and (found or pending):
        raise ExportError(f"--strict: {(found + pending)[0]}")
    source = f"preset {args.preset}" if args.preset else Path(args.config).name
    inputs = [args.config] if args.config else []
    res = export(design, out=args.out, targets=args.target, precision=args.precision,
                 name=args.name, inputs=inputs, source=source)
    messages = list(dict.fromkeys(found + res.manifest["warnings"]))
    note(*messages, prefix="warning: ")
    sp = res.manifest["single_precision"]
    if args.json:
        emit_json({**res.to_dict(), "warnings": messages}, config=config_dict(args))
    else:
        what = (f"{args.controller.upper()} controller with a {args.estimator} estimator"
                if args.controller else f"{args.estimator} estimator")
        print(f"{args.name}: {what}, {design.form} realisation, {design.n_states} states, "
              f"{args.rate:g} Hz, {args.precision} precision; wrote {', '.join(res.files)} "
              f"to {args.out}")
        print(f"  {sp['message']}")
        print(f"  {res.manifest['record']['message']}")
    return 0


def _check_summary(ck: dict) -> str:
    """check.c's outcome in a few words: its error and status, or why it failed."""
    if not ck:
        return "not run"
    if ck.get("status") == 0 and ck.get("max_rel_error") is not None:
        return f"{ck['max_rel_error']:.3g}, exit 0"
    return f"FAIL ({ck.get('reason') or 'exit status ' + str(ck.get('status'))})"


def _verify(args) -> int:
    from ..export import verify
    from ..export.c_host import CompileError, ReplayError
    try:
        rep = verify(args.verify)
    except (CompileError, ReplayError) as exc:
        print(f"piezocantilever export: verification failed: {exc}", flush=True)
        return 1
    note(*rep.warnings, prefix="warning: ")
    note(*rep.failures, prefix="verification failed: ")
    if args.json:
        emit_json(rep.to_dict())
    else:
        what = (f"{rep.controller} controller, {rep.estimator} estimator" if rep.controller
                else f"{rep.estimator} estimator")
        print(f"{rep.name} ({what}, {rep.precision} precision): {rep.samples} samples")
        for col, o in rep.outputs.items():
            print(f"  {col}: max abs error {o['max_abs_error']:.3g}, full scale "
                  f"{o['full_scale']:.3g}, relative {o['max_rel_error']:.3g}")
        print(f"  agreement {'PASS' if rep.passed else 'FAIL'} (tolerance {rep.tolerance:g} of "
              f"full scale); check.c: {_check_summary(rep.check_c)}")
        if rep.precision == "single" and rep.single_precision:
            print(f"  {rep.single_precision['message']}")
        print(f"  step: {rep.ns_per_step:.1f} ns (median of {len(rep.ns_per_step_batches)} "
              f"batches), {rep.compiler}")
    return 0 if rep.passed else 1
