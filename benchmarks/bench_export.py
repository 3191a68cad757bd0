"""Real-time export: agreement, speed and single-precision error of the
exported C steps, and the software-in-the-loop run.

    python benchmarks/bench_export.py [--rate 100e3] [--batches 101]
                                      [--sil-seconds 0.2] [--json out.json]

For each case (the PRC-400 preset, DPM-4, at ``--rate``): the export is
written to a temporary folder and checked by ``piezocantilever.export.verify``
(compiled with ``cc -std=c99 -O2 -Wall -Wextra -Werror -pedantic``, replayed
on its test vectors, timed in C over batches of 100,000 steps; the median
batch). Reported: the largest error against Python relative to full scale
(double: the agreement; single: the error against double, also in N and V),
the expected single-precision error of the criterion, ns per C step, and the
Python streaming step (``update`` per sample, the compiled estimator
kernels called from Python) for the estimators, with their ratio. Goals:
DPM-4 Kalman step under 100 ns, the MRC-PE controller with its observers
and the Kalman estimator under 300 ns.

Software in the loop: ``run_sil`` runs the closed loop (5 N/m spring, 10 Hz
sine of 100 nN around 150 nN, 10 ms of a voltage dropout) with its own
controller and with the exported C step, both in the python engine, on the
same noise; reported: both RMS tracking errors of the true force (after
20 ms) and their ratio (goal: within 1 %).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from piezocantilever import presets  # noqa: E402
from piezocantilever.control import Faults, Spring  # noqa: E402
from piezocantilever.export import (design_controller, design_estimator, export,  # noqa: E402
                                    run_sil, verify)

CASES = (
    ("kalman DPM-4", "estimator", dict(estimator="kalman"), "double"),
    ("kalman DPM-4", "estimator", dict(estimator="kalman"), "single"),
    ("kalman DPM-4, base acceleration", "estimator",
     dict(estimator="kalman", base_input="acceleration"), "double"),
    ("inverse DPM-4", "estimator", dict(estimator="inverse"), "double"),
    ("inverse DPM-4", "estimator", dict(estimator="inverse"), "single"),
    ("lpm", "estimator", dict(estimator="lpm"), "double"),
    ("observer DPM-4", "estimator", dict(estimator="observer"), "double"),
    ("MRC-PE + kalman", "controller", dict(controller="mrcpe", estimator="kalman"), "double"),
    ("MRC-PE + kalman", "controller", dict(controller="mrcpe", estimator="kalman"), "single"),
    ("PI + kalman", "controller", dict(controller="pi", estimator="kalman"), "double"),
    ("MRC-PE + observer", "controller", dict(controller="mrcpe", estimator="observer"), "double"),
)
GOALS_NS = {("kalman DPM-4", "double"): 100.0, ("MRC-PE + kalman", "double"): 300.0}


def python_step_ns(design, cols, repeats: int = 5) -> float:
    """Median ns of the Python streaming step (``update``) over the record."""
    est = design.estimator_object
    names = list(cols)
    v, b = cols[names[1]], cols[names[2]]
    times = []
    for _ in range(repeats):
        est.reset()
        t0 = time.perf_counter()
        for x, y in zip(v, b):
            est.update(x, y)
        times.append((time.perf_counter() - t0) / len(v) * 1e9)
    est.reset()
    return float(np.median(times))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rate", type=float, default=100e3, help="sample rate [Hz]")
    ap.add_argument("--batches", type=int, default=101, help="timing batches per case")
    ap.add_argument("--sil-seconds", type=float, default=0.2, help="simulated SIL time [s]")
    ap.add_argument("--json", default=None, help="also write the numbers as JSON")
    args = ap.parse_args(argv)
    sensor = presets.prc400()
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench_export_") as tmp, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        designs = {}
        for label, kind, kw, precision in CASES:
            key = (kind, tuple(sorted(kw.items())))
            if key not in designs:
                designs[key] = (design_estimator(sensor, rate_hz=args.rate, **kw)
                                if kind == "estimator" else
                                design_controller(sensor, sample=Spring(5.0),
                                                  rate_hz=args.rate, **kw))
            d = designs[key]
            out = Path(tmp) / f"case{len(rows)}"
            export(d, out=out, precision=precision, name="pc_bench")
            rep = verify(out, batches=args.batches)
            row = {"case": label, "kind": kind, "precision": precision,
                   "realization": d.form, "n_states": d.n_states,
                   "max_rel_error": rep.max_rel_error,
                   "max_abs_error_force_n": rep.outputs["force_estimate_n"]["max_abs_error"],
                   "force_full_scale_n": rep.outputs["force_estimate_n"]["full_scale"],
                   "ns_per_step": rep.ns_per_step,
                   "ns_per_step_quartiles": [float(q) for q in
                                             np.percentile(rep.ns_per_step_batches, [25, 75])],
                   "single_expected_rel_error":
                       rep.single_precision.get("expected_relative_error"),
                   "single_enough": rep.single_precision.get("enough"),
                   "passed": rep.passed, "compiler": rep.compiler}
            if kind == "controller":
                row["max_abs_error_command_v"] = rep.outputs["stage_command_v"]["max_abs_error"]
                row["command_full_scale_v"] = rep.outputs["stage_command_v"]["full_scale"]
            else:
                from piezocantilever.export.vectors import read_vectors
                from piezocantilever.export.verify import load_manifest
                man = load_manifest(out)
                cols = read_vectors(out / "test_vectors.csv",
                                    ["time_s"] + man["inputs"] + man["outputs"])
                row["python_step_ns"] = python_step_ns(d, cols)
                row["python_over_c"] = row["python_step_ns"] / rep.ns_per_step
            goal = GOALS_NS.get((label, precision))
            if goal is not None:
                row["goal_ns"] = goal
                row["meets_goal"] = rep.ns_per_step < goal
            rows.append(row)
            print(f"{label:34s} {precision:6s} {d.form:5s} n={d.n_states:2d}  "
                  f"err {rep.max_rel_error:9.3g} of FS ({row['max_abs_error_force_n']:.3g} N)  "
                  f"{rep.ns_per_step:7.1f} ns/step"
                  + (f"  (Python {row['python_step_ns']:.0f} ns, x{row['python_over_c']:.0f})"
                     if "python_step_ns" in row else "")
                  + (f"  goal < {goal:g} ns: {'met' if row['meets_goal'] else 'MISSED'}"
                     if goal else ""), flush=True)
        sil = []
        for ctrl in ("mrcpe", "pi"):
            d = designs[("controller", tuple(sorted(dict(controller=ctrl,
                                                         estimator="kalman").items())))] \
                if ctrl == "mrcpe" else design_controller(sensor, controller="pi",
                                                          sample=Spring(5.0),
                                                          rate_hz=args.rate)
            out = Path(tmp) / f"sil_{ctrl}"
            export(d, out=out, name="pc_sil", n_samples=500)
            t0 = time.perf_counter()
            r = run_sil(d, out, trajectory="sine:100e-9:10:150e-9", duration=args.sil_seconds,
                        metrics_start=0.02, faults=Faults(dropouts=((0.05, 0.06),)))
            a, b = r["results"]
            item = {"controller": ctrl, "python_rms_error_n": r["python"]["rms_error_n"],
                    "exported_rms_error_n": r["exported"]["rms_error_n"],
                    "rms_error_ratio": r["rms_error_ratio"],
                    "python_rms_error_relative": r["python"]["rms_error_relative"],
                    "max_command_difference_v": float(np.max(np.abs(a["stage_command"]
                                                                    - b["stage_command"]))),
                    "within_1_percent": abs(r["rms_error_ratio"] - 1) < 0.01,
                    "seconds": time.perf_counter() - t0}
            sil.append(item)
            print(f"SIL {ctrl:6s}: RMS error Python {item['python_rms_error_n'] * 1e9:.5g} nN, "
                  f"exported C {item['exported_rms_error_n'] * 1e9:.5g} nN, ratio "
                  f"{item['rms_error_ratio']:.12f}; max command difference "
                  f"{item['max_command_difference_v']:.3g} V", flush=True)
    res = {"rate_hz": args.rate, "batches": args.batches, "cases": rows, "sil": sil}
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
