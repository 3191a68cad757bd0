"""``piezocantilever estimate-force``: the tip force from a recorded CSV of the
bridge voltage and the base motion.

    piezocantilever estimate-force CONFIG --data run.csv --method kalman --out force.csv

Output CSV: ``time`` [s], ``force`` [N], and ``force_std`` [N] for
``kalman``. A one-object JSON summary goes to stdout; warnings (sampling
rate below a mode's Nyquist rate, NaN rows skipped) go to stderr and into
the summary.
"""

from __future__ import annotations

import warnings

from .common import add_config_argument, emit_json, load_sensor, positive_float, positive_int, \
    progress

METHOD_NAMES = ("kalman", "inverse", "offline", "paper", "lpm")


def register(sub) -> None:
    p = sub.add_parser("estimate-force",
                       help="recover the tip force from a recorded voltage and base motion")
    add_config_argument(p)
    p.add_argument("--data", required=True, metavar="CSV",
                   help="record with columns time [s], voltage [V], and base_position [m] or "
                        "base_acceleration [m/s^2] (none: fixed base)")
    p.add_argument("--method", choices=METHOD_NAMES, default="kalman",
                   help="estimator (default kalman)")
    p.add_argument("--out", required=True, metavar="CSV", help="output CSV: time, force[, "
                   "force_std]")
    p.add_argument("--plot", default=None, metavar="PNG", help="also save a figure")
    p.add_argument("--units", default=None, metavar="COL=UNIT,...",
                   help="units of the CSV columns if not SI, e.g. voltage=mV,base_position=nm")
    p.add_argument("--base-column", choices=("auto", "position", "acceleration", "none"),
                   default="auto", help="which base column to use (auto: base_acceleration if "
                   "present, else base_position)")
    p.add_argument("--n-modes", type=positive_int, default=4,
                   help="modes of the DPM the estimator inverts (default 4)")
    p.add_argument("--bandwidth", type=positive_float, default=None, metavar="HZ",
                   help="estimation band limit [Hz] (method default if omitted)")
    p.add_argument("--json", action="store_true",
                   help="print one JSON object (method, samples, warnings, notes)")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..estimation.base import NyquistWarning
    from ..estimation.recorded import estimate_from_file
    from ..io import write_csv
    sensor = load_sensor(args)
    options = {}
    if args.bandwidth is not None:
        options["bandwidth_hz"] = args.bandwidth
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", NyquistWarning)
        rec, res = estimate_from_file(args.data, sensor, method=args.method, units=args.units,
                                      base_column=args.base_column, n_modes=args.n_modes,
                                      **options)
    messages = [str(w.message) for w in caught if issubclass(w.category, NyquistWarning)]
    if rec.nan_rows.size:
        messages.append(f"{rec.nan_rows.size} rows with NaN voltage: measurement update "
                        f"skipped (prediction only), first rows "
                        f"{rec.nan_rows[:10].tolist()}")
    for m in messages:
        progress(f"warning: {m}")
    cols = res.columns()
    write_csv(args.out, cols, comments=[
        f"piezocantilever estimate-force: method {args.method}, DPM-{args.n_modes}, "
        f"from {args.data}",
        "units: time s, force N" + (", force_std N" if "force_std" in cols else "")])
    if args.plot:
        from ..plotting import save_figure
        from ..studies.estimation import plot_recovered
        save_figure(plot_recovered(rec, res), args.plot)
    progress(f"wrote {args.out} ({rec.t.shape[0]} samples, method {args.method})")
    if args.json:
        emit_json({"method": args.method, "samples": int(rec.t.shape[0]), "dt": rec.dt,
                   "base_input": rec.base_input, "base_column": rec.base_column,
                   "nan_rows": int(rec.nan_rows.size), "warnings": messages,
                   "notes": list(res.notes), "out": str(args.out)})
    else:
        print(f"{args.method}: {rec.t.shape[0]} samples at {1 / rec.dt:.6g} Hz, base "
              f"{rec.base_column or 'fixed'}")
        for note in res.notes:
            print(f"  {note}")
    return 0
