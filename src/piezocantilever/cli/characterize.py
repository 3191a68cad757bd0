"""``piezocantilever characterize``: identify a sample's law from recorded force
curves (``--data FILE_OR_DIR``), or probe a simulated sample under force
control and identify it (no ``--data``).

One curve: ``identification.json``, ``fit.csv`` and ``force_indentation.png``
in OUT. Many curves: ``curves.csv`` (failed rows with their reason),
``summary.json``, ``modulus_histogram.png`` and, with grid positions,
``modulus_map.png``. A curve that cannot be identified ends with status 2 and
the reason. A run's files are staged and moved into OUT together when it has
succeeded (:class:`piezocantilever.io.Outputs`), OUT holding no input of it.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

from ._data import add_columns_argument, file_columns, read_trajectory, trajectory_columns
from .common import (TABLE_SUFFIXES, add_flags, add_output_arguments, add_quantity, command,
                     conclude, config_dict, declare_outputs, load_sensor, save_plot, wrote)
from .loop import add_loop_arguments, loop_setup


def register(sub) -> None:
    from ..characterization import BASELINE_FITS, BASELINES, CONTACT_METHODS, MODEL_NAMES
    p = command(sub, "characterize", run, help="identify a sample's stiffness, damping or "
                                               "modulus from force curves, or by probing a "
                                               "simulated sample under force control")
    add_loop_arguments(p, sample_required=False)  # --sample only to simulate (no --data)
    p.add_argument("--data", default=None, metavar="FILE_OR_DIR",
                   help="recorded force curve(s): a CSV/.h5/.npy record (voltage route: "
                        "time [s], voltage [V], base_position [m]; force route: force [N], "
                        "base_position [m]), an AFM file (with piezocantilever[afm]), or a "
                        "folder of them; without it a sample is simulated (--sample)")
    p.add_argument("--model", choices=MODEL_NAMES, default=None,
                   help="contact law to fit (with --data; default hertz)")
    add_quantity(p, "--tip-radius", "m", "tip radius R [m] (hertz, sneddon-sphere)",
                 metavar="M")
    add_quantity(p, "--half-angle", "deg", "tip half-angle [degrees, or with a unit: 0.6rad] "
                 "(cone; pyramid: face to axis)", maximum=90.0, metavar="DEG")
    add_quantity(p, "--poisson", "", "Poisson's ratio of the sample: also report "
                 "E = E* (1 - nu^2)", minimum=-1.0, maximum=0.5, metavar="NU")
    p.add_argument("--segment", choices=("approach", "retract"), default="approach",
                   help="segment to fit (default approach)")
    p.add_argument("--fit-range", default=None, metavar="MIN:MAX",
                   help="indentation range [m] relative to the contact point (units allowed: "
                        "0:2um), or abs:MIN:MAX in the tip position; default the whole "
                        "segment, baseline to deepest indentation")
    p.add_argument("--contact", choices=CONTACT_METHODS, default="threshold",
                   help="first estimate of the contact point (default threshold); it is "
                        "fitted in every case")
    p.add_argument("--baseline", choices=BASELINES, default="drift",
                   help="what of the force out of contact is removed before the fit: its "
                        "drift in time, from the approach and the retract (drift, default), "
                        "its drift and its slope in position (slope), nothing (offset), or "
                        "nothing and no offset either (none)")
    p.add_argument("--baseline-fit", choices=BASELINE_FITS, default="joint",
                   help="fit the force offset with the contact law (joint, default) or take "
                        "it from the part out of contact (separate)")
    add_quantity(p, "--contact-weight", "m", "width [m] over which residuals near the contact "
                 "point are faded in (default 10 %% of the tip radius for hertz and "
                 "sneddon-sphere, none for the other laws; 0 turns it off)", inclusive=True,
                 metavar="M")
    p.add_argument("--force-estimate", choices=("auto", "quasi-static", "dynamic"),
                   default="auto", help="voltage route: force from V / S_static or the "
                   "dynamic model (auto: quasi-static when the first mode is 5 x the "
                   "Nyquist frequency or more)")
    p.add_argument("--base-sign", choices=("auto", "+1", "-1"), default="auto",
                   help="sign of base_position toward the sample (auto: from the record's "
                        "time order, which starts away from the sample)")
    p.add_argument("--force-sign", choices=("+1", "-1"), default="+1",
                   help="-1: the voltage (or force) column is recorded with the other sign")
    add_quantity(p, "--spring-constant", "N/m", "cantilever stiffness for the force route "
                 "(default: the file's, else the sensor's)", metavar="N/M")
    add_flags(p, "--units")
    add_columns_argument(p)
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="processes on this machine for a folder (default: the CPUs available)")
    add_flags(p, "--scheduler")
    p.add_argument("--resume", action="store_true",
                   help="continue a folder run that stopped: keep the curves OUT/"
                        "curves.partial.csv (or curves.csv) holds for unchanged files and "
                        "options, do the rest")
    p.add_argument("--summarize-only", action="store_true",
                   help="rebuild summary.json and the figures from OUT's results file, "
                        "identifying nothing")
    p.add_argument("--protocol", default="staircase:0:500e-9:10", metavar="SPEC",
                   help="simulated probing: force protocol, a signal spec or a file (.csv, "
                        ".h5, .npy) with time and force columns (default "
                        "staircase:0:500e-9:10; a sine such as sine:150e-9:1000:250e-9 "
                        "excites a Kelvin-Voigt damping far better)")
    add_quantity(p, "--duration", "s", "simulated probing: length of the run [s] (default 0.1)",
                 default=0.1)
    add_quantity(p, "--approach", "m", "simulated probing: start this far off the surface and "
                 "approach at --approach-speed, so that the record holds a baseline (default: "
                 "start touching the surface)", metavar="M")
    add_quantity(p, "--approach-speed", "m/s", "simulated probing: the approach's speed [m/s] "
                 "(default 100e-6)", default=100e-6, metavar="M/S")
    p.add_argument("--report", default=None, metavar="HTML",
                   help="with --data: also write the force-map report, one self-contained "
                        "HTML file (map, histogram, table of curves, each curve's fit; needs "
                        "piezocantilever[report])")
    add_output_arguments(p, out="output folder", out_required=True, metavar="OUT")


def _options(args):
    from ..characterization import FitOptions, parse_fit_range
    fr, absolute = parse_fit_range(args.fit_range) if args.fit_range else (None, False)
    return FitOptions(model=args.model or "hertz", tip_radius=args.tip_radius,
                      half_angle=None if args.half_angle is None else math.radians(args.half_angle),
                      poisson=args.poisson, segment=args.segment, fit_range=fr,
                      absolute_range=absolute, contact=args.contact, baseline=args.baseline,
                      baseline_fit=args.baseline_fit, contact_weight=args.contact_weight)


def _config(args, sensor, settings: dict) -> dict:
    """The ``config`` of every JSON output: the cantilever's, when one is given,
    and the characterization settings under ``characterize``."""
    out = config_dict(args, sensor) if sensor is not None else {"source": None}
    out["characterize"] = settings
    return out


def _print_identification(ident) -> None:
    """The fitted values, the true ones (simulated samples), the quality flags."""
    print(ident.title())
    for name, value in ident.truth.items():
        print(f"  true {name} = {value:.6g} {ident.units.get(name, '')}".rstrip())
    for fl in ident.quality["flags"]:
        print(f"  flag: {fl}")


def _report_target(args, outs):
    """The declared --report file, refused up front without --data or the extra."""
    if args.report is None:
        return None
    from ..characterization import IdentificationError
    from ..plotting.report_figures import require_report
    if args.data is None:
        raise IdentificationError("--report needs --data: the report shows recorded curves")
    require_report()
    return outs.file(args.report, flag="--report", suffixes=(".html", ".htm"))


def run(args) -> int:
    if args.data is None:
        _report_target(args, None)
        return _simulated(args)
    from dataclasses import asdict

    from ..characterization import find_sources, read_curves, refuse_out_inside
    from ..characterization.reading import SCHEMA
    opts = _options(args)
    sensor = None if args.config is None and args.preset is None else load_sensor(args)
    sources = find_sources(args.data)
    refuse_out_inside(sources, args.out)
    outs, folder, _ = declare_outputs(args, inputs=sources.files, out_kind="folder")
    report = _report_target(args, outs)
    columns = file_columns(args, [SCHEMA])[0]
    route = dict(force_estimate=args.force_estimate,
                 base_sign="auto" if args.base_sign == "auto" else int(args.base_sign),
                 force_sign=int(args.force_sign), spring_constant=args.spring_constant)
    config = _config(args, sensor, {
        "options": asdict(opts), "data": args.data, "units": args.units,
        "force_estimate": args.force_estimate, "base_sign": args.base_sign,
        "force_sign": args.force_sign, "spring_constant_n_per_m": args.spring_constant})
    if sources.single and not (args.resume or args.summarize_only):
        raws = read_curves(sources.files[0], units=args.units, columns=columns)
        if len(raws) == 1:
            return _one_curve(args, raws[0], sensor, opts, route, outs, folder, config, report)
    return _batch(args, sensor, opts, dict(route, units=args.units, columns=columns), outs,
                  folder, config, report)


IDENTIFICATION = ("fit.csv", "identification.json", "force_indentation.png")


def _write_identification(tx, folder, ident, doc) -> None:
    from ..plotting.characterization import plot_identification
    tx.write_csv(folder / "fit.csv", ident.columns(), ident.column_units())
    tx.write_json(folder / "identification.json", doc)
    save_plot(tx, folder / "force_indentation.png", plot_identification(ident))


def _one_curve(args, raw, sensor, opts, route, outs, folder, config, report) -> int:
    from ..characterization import BatchResult, identify_curve, prepare_curve
    from ..io import document
    ident = identify_curve(prepare_curve(raw, sensor, **route), opts, raise_on_failure=True)
    doc = document(dict(ident.to_dict(), source=Path(args.data).name), config=config)
    with outs.transaction() as tx:
        _write_identification(tx, folder, ident, doc)
        if report is not None:
            _write_report(tx, report, BatchResult(curves=[ident], options=opts), config)
    return _done(args, doc, folder, IDENTIFICATION, lambda: _print_identification(ident))


JOURNAL = "curves.partial.csv"  # the results file of a run in progress


def _batch(args, sensor, opts, prep, outs, folder, config, report) -> int:
    """A folder run: rows streamed to OUT/curves.partial.csv as files finish,
    then curves.csv, summary.json and the figures written together from it
    (docs/howto/characterize.md, "Large batches")."""
    from ..characterization import BatchResult, identify_many
    from ..errors import InputError
    from ..io.outputs import Terminated
    folder_path = Path(folder)
    journal, done = folder_path / JOURNAL, folder_path / "curves.csv"
    if args.summarize_only:
        src = journal if journal.is_file() else done
        if not src.is_file():
            raise InputError(f"--summarize-only: {args.out} holds no results file "
                             f"({JOURNAL} or curves.csv) to summarize")
        res = BatchResult.from_results(src, options=opts)
    else:
        folder_path.mkdir(parents=True, exist_ok=True)
        if args.resume and not journal.is_file() and done.is_file():
            import shutil
            shutil.copyfile(done, journal)
        try:
            res = identify_many(args.data, sensor, opts, show_progress=not args.json,
                                workers=args.workers, scheduler=args.scheduler,
                                results=journal, resume=args.resume,
                                keep_curves=True if report else None, **prep)
        except (KeyboardInterrupt, Terminated):
            print(f"interrupted; the curves done are kept in {journal}: run the same command "
                  "with --resume to do the rest", file=sys.stderr)
            return 130
    doc, names = _write_batch(res, outs, folder, config, report)
    if not args.summarize_only:
        journal.unlink(missing_ok=True)  # its rows are now curves.csv
    return _done(args, doc, folder, names, lambda: _print_batch(res.summary()))


def _print_batch(s: dict) -> None:
    med = (s.get("statistics") or {}).get("median")
    print(f"{s['n_ok']} of {s['n_curves']} curves identified ({s['n_flagged']} flagged, "
          f"{s['n_failed']} failed); {s['quantity']} median "
          f"{float('nan') if med is None else med:.4g} {s.get('unit') or ''}")


def _write_batch(res, outs, folder, config, report) -> tuple[dict, list[str]]:
    from ..io import document
    from ..plotting.characterization import plot_batch_histogram, plot_batch_map
    doc = document(res.to_dict(), config=config)
    names = ["curves.csv", "summary.json", "modulus_histogram.png"]
    with outs.transaction() as tx:
        tx.write_csv(folder / "curves.csv", res.columns(), res.column_units())
        tx.write_json(folder / "summary.json", doc)
        save_plot(tx, folder / "modulus_histogram.png", plot_batch_histogram(res))
        if res.has_map():
            save_plot(tx, folder / "modulus_map.png", plot_batch_map(res))
            names.append("modulus_map.png")
        if report is not None:
            _write_report(tx, report, res, config)
    return doc, names


def _done(args, doc, folder, names, text) -> int:
    """The run's JSON on stdout, or its summary (``text()``) and the files it wrote."""
    def summary():
        text()
        print("\n".join(f"wrote {Path(folder) / n}" for n in names))
    return conclude(args, doc, text=summary)


def _write_report(tx, target, batch, config) -> None:
    from ..plotting.report import report_html
    tx.write_text(target, report_html(batch, settings=config))


def _protocol(args):
    """(protocol, its file or None): a file of time and force, or a signal spec,
    checked under its own flag's name."""
    from ..signals import parse_signal
    spec = str(args.protocol)
    path = spec if spec.lower().endswith(TABLE_SUFFIXES) else None
    columns = trajectory_columns(args, path)  # without a file, a --columns flag is refused
    if path is not None:
        return read_trajectory(path, columns=columns), spec
    return parse_signal(spec, duration=args.duration, name="--protocol", unit="N"), None


def _simulated(args) -> int:
    from dataclasses import replace

    from ..characterization import IdentificationError
    from ..characterization.probe import characterize, sample_truth
    from ..io import document
    if args.sample is None:
        raise IdentificationError("give --data FILE_OR_DIR to identify recorded curves, or "
                                  "--sample SPEC to probe a simulated sample")
    sensor = load_sensor(args)
    protocol, protocol_file = _protocol(args)
    outs, folder, _ = declare_outputs(args, inputs=[protocol_file], out_kind="folder")
    kw = loop_setup(args, args.duration)
    if args.approach is not None and args.integral_rate is None:
        # the probing run's default with an approach (characterization.probe)
        kw["reference"] = replace(kw["reference"], integral_rate=0.0)
    sample = kw.pop("sample")
    sample_truth(sample)  # fails early for a sample that cannot be identified
    res = characterize(sensor, sample=sample, protocol=protocol,
                       duration=args.duration, approach=args.approach,
                       approach_speed=args.approach_speed, tip_radius=args.tip_radius,
                       poisson=args.poisson, **kw)
    settings = {"sample": args.sample, "protocol": args.protocol, "duration_s": args.duration,
                "approach_m": args.approach, "approach_speed_m_per_s": args.approach_speed,
                "integral_rate_rad_s": kw["reference"].integral_rate,
                "tip_radius_m": args.tip_radius, "poisson": args.poisson, "seed": args.seed}
    summary = document(res.to_dict(), config=_config(args, sensor, settings))
    with outs.transaction() as tx:
        tx.write_csv(folder / "probing.csv", res.loop.columns(), res.loop.column_units())
        _write_identification(tx, folder, res.identification, summary)
    wrote(*(folder / n for n in ("probing.csv", *IDENTIFICATION)))
    return conclude(args, summary, text=lambda: _print_identification(res.identification))
