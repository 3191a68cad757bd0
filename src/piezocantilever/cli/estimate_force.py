"""``piezocantilever estimate-force``: the tip force from a recording of the
bridge voltage and the base motion (any file ``simulate --out`` writes).

``--out`` holds ``time_s``, ``force_n`` and, for ``kalman``, ``force_std_n``,
for every sample; the summary numbers come from the samples between the
estimator's edges only (docs/theory.md section 21.3). Warnings go to stderr
and into the ``--json`` object.
"""

from __future__ import annotations

import warnings

import numpy as np

from ..errors import ParameterError, ResourceError
from ..estimation.recorded import RECORDING
from ._data import add_columns_argument, data_inputs, file_columns, read_recording
from .common import (add_flags, add_modes_argument, add_output_arguments, add_quantity, command, commit,
                     declare_outputs, finish, load_description, note)

METHOD_NAMES = ("kalman", "inverse", "offline", "observer", "lpm")
# the estimators' work grows as samples x (2 modes)^2: a budget of such steps
MAX_WORK = 1e10


def register(sub) -> None:
    p = command(sub, "estimate-force", run, help="recover the tip force from a recorded voltage "
                                                 "and base motion")
    p.add_argument("--data", required=True, metavar="FILE",
                   help="recording (.csv, .h5 or .npy) with columns time [s], voltage [V], "
                        "and base_position [m] or base_acceleration [m/s^2] (none: fixed "
                        "base), e.g. the output of simulate")
    p.add_argument("--method", choices=METHOD_NAMES, default="kalman",
                   help="estimator (default kalman); every DPM-based estimator inverts the "
                        "static-correction form")
    add_flags(p, "--units")
    add_columns_argument(p)
    p.add_argument("--base-column", choices=("auto", "position", "acceleration", "none"),
                   default="auto", help="which base column to use (auto: base_acceleration if "
                   "present, else base_position)")
    add_modes_argument(p, default=4, help="modes of the DPM the estimator inverts")
    add_quantity(p, "--voltage-noise-density", "V/Hz^0.5", "kalman: white voltage noise "
                 "density the filter assumes [V/sqrt(Hz)] (default: the config's noise model, "
                 "its Johnson and white amplifier noise)", metavar="VALUE")
    add_quantity(p, "--base-noise-std", "", "kalman: rms noise of the base signal per sample "
                 "[m or m/s^2] (default: the config's base_displacement_noise or "
                 "base_acceleration_noise over the Nyquist band; if that is zero, 0.1 nm for a "
                 "position, 0 for an acceleration)", inclusive=True, metavar="VALUE")
    add_flags(p, "--bandwidth")
    add_output_arguments(p, out="write a CSV: time_s, force_n[, force_std_n]",
                         plot="draw the voltage and the recovered force, over the true "
                              "force and with the error when the recording has a force "
                              "column (as simulate writes)")


def run(args) -> int:
    from ..estimation.base import NyquistWarning, estimate_force
    outs, out, plot = declare_outputs(args, inputs=data_inputs(args.data))
    description = load_description(args)
    sensor = description.sensor
    rec, true_force = read_recording(args.data, units=args.units, base_column=args.base_column,
                                     columns=file_columns(args, [RECORDING])[0])
    n = rec.t.shape[0]
    work = n * (2.0 * args.modes + 2) ** 2
    if work > MAX_WORK:
        raise ResourceError(f"--modes {args.modes} over {n:,} samples is about {work:.2g} "
                            f"state updates, more than {MAX_WORK:.0e} (hours of work); take "
                            "fewer modes or a shorter recording")
    noise = _kalman_noise(args, description, rec)
    options = {**({} if args.bandwidth is None else {"bandwidth_hz": args.bandwidth}), **noise}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", NyquistWarning)
        res = estimate_force(args.method, sensor, t=rec.t, voltage=rec.voltage, base=rec.base,
                             base_input=rec.base_input, n_modes=args.modes, **options)
    messages = [str(w.message) for w in caught if issubclass(w.category, NyquistWarning)]
    if rec.nan_rows.size:
        messages.append(f"{rec.nan_rows.size} rows with NaN voltage: measurement update "
                        f"skipped (prediction only), first data rows "
                        f"{', '.join(map(str, rec.nan_rows[:10]))}")
    if not np.all(np.isfinite(res.force)):
        from ..errors import EstimationError
        raise EstimationError(f"--method {args.method}: the estimate is not finite (it "
                              "diverged); no output was written")
    summary = res.summary()
    messages += summary["warnings"]
    note(*messages, prefix="warning: ")
    from ..plotting import plot_force_estimate
    commit(outs, out=out, columns=lambda: (res.columns(), res.column_units()), plot=plot,
           figure=lambda: plot_force_estimate(res, voltage=rec.voltage, true_force=true_force))
    body = {"method": args.method, "modes": args.modes, "samples": int(n), "dt_s": rec.dt,
            "base_input": rec.base_input, "base_column": rec.base_column,
            "nan_rows": int(rec.nan_rows.size), "warnings": messages, "notes": list(res.notes),
            **{k: summary[k] for k in ("final_force_n", "final_time_s", "mean_force_n",
                                       "valid_from_s", "valid_to_s", "edges")},
            "data": args.data,
            **{f"assumed_{k}": v for k, v in noise.items()}}
    return finish(args, body, sensor=sensor, out=out, plot=plot,
                  text=lambda: _print(args.method, rec, res, summary))


def _kalman_noise(args, description, rec) -> dict:
    """The Kalman filter's noise assumption: the flags, else the config's noise model
    (:mod:`piezocantilever.readout.records`); empty for another method, which refuses
    the flags."""
    from ..readout.records import base_noise_std, white_voltage_density
    if args.method != "kalman":
        given = [f for f, v in (("--voltage-noise-density", args.voltage_noise_density),
                                ("--base-noise-std", args.base_noise_std)) if v is not None]
        if given:
            raise ParameterError(f"{given[0]} sets the Kalman filter's noise; --method "
                                 f"{args.method} takes none")
        return {}
    en = args.voltage_noise_density
    if en is None:
        en = white_voltage_density(description.sensor, description.noise)
    sb = args.base_noise_std
    if sb is None and rec.base_input in ("position", "acceleration"):
        sb = base_noise_std(description.noise, base_input=rec.base_input, dt=rec.dt)
    return {"voltage_noise_density": en, **({} if sb is None else {"base_noise_std": sb})}


def _print(method: str, rec, res, summary: dict) -> None:
    base = f"base motion from column {rec.base_column}" if rec.base_column else "fixed base"
    final = summary["final_force_n"]
    print(f"{method}: {rec.t.shape[0]} samples at {1 / rec.dt:.6g} Hz, {base}; "
          + (f"final force {final:.6g} N at t = {summary['final_time_s']:.6g} s"
             if final is not None else "no final force (the record is shorter than its "
                                       "edges)"))
    for line in res.notes:
        print(f"  {line}")
