"""Closed-loop speed: 1 s of force control at 100 kHz (100,000 controller
steps) with a DPM-4 plant, the DPM-4 Kalman force estimator, the two
variable-structure observers and MRC-PE, in the compiled kernel, beside the
same loop in plain Python (``engine="python"``) in the same run.

    python benchmarks/bench_loop.py [--seconds 1.0] [--python-seconds S]
                                    [--plant-step 1e-6] [--json out.json]

The plain-Python loop runs the same simulated time (or ``--python-seconds``,
its per-step cost then scaled to the full run); both loops are checked to
produce the same trajectory over the common window. Reported: wall time of the loop itself (set-up excluded and
reported apart), controller steps per second, plant sub-steps per second.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from piezocantilever import presets  # noqa: E402
from piezocantilever.control import Spring, simulate_loop  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=1.0, help="simulated time [s]")
    ap.add_argument("--python-seconds", type=float, default=None,
                    help="simulated time of the plain-Python run [s] (default: the "
                         "whole run; a shorter one is scaled)")
    ap.add_argument("--plant-step", type=float, default=1e-6, help="largest plant sub-step [s]")
    ap.add_argument("--rate", type=float, default=100e3, help="controller rate [Hz]")
    ap.add_argument("--json", default=None, help="also write the numbers as JSON")
    args = ap.parse_args(argv)
    sensor = presets.prc400()
    kw = dict(sample=Spring(5.0), trajectory="sine:240e-9:10:260e-9", controller="mrcpe",
              estimator="kalman", rate_hz=args.rate, plant_modes=4, estimator_modes=4,
              plant_step=args.plant_step, seed=0)
    # warm-up: numba compilation (or cache load) and the cached designs
    simulate_loop(sensor, duration=0.001, **kw)
    t0 = time.perf_counter()
    fast = simulate_loop(sensor, duration=args.seconds, **kw)
    total = time.perf_counter() - t0
    loop_s = fast.info["loop_seconds"]
    n = fast.t.size
    sub = fast.info["substeps"]
    py_s = args.seconds if args.python_seconds is None else args.python_seconds
    slow = simulate_loop(sensor, duration=py_s, engine="python", **kw)
    m = slow.t.size
    py_per_step = slow.info["loop_seconds"] / m
    diff = max(float(np.max(np.abs(fast[name][:m] - slow[name])) / np.max(np.abs(slow[name])))
               for name in ("true_force", "estimated_force", "stage_command"))
    res = {
        "simulated_s": args.seconds, "controller_steps": n, "plant_substeps_per_step": sub,
        "compiled_loop_s": loop_s, "compiled_total_s_with_setup": total,
        "compiled_steps_per_s": n / loop_s, "compiled_ns_per_step": 1e9 * loop_s / n,
        "python_steps_timed": m, "python_us_per_step": 1e6 * py_per_step,
        "python_loop_s_scaled_to_run": py_per_step * n,
        "speedup": py_per_step * n / loop_s, "max_relative_difference": diff,
        "rms_error_relative": fast.metrics(start=0.02)["rms_error_relative"],
    }
    print(f"closed loop, {args.seconds:g} s at {args.rate / 1e3:g} kHz: {n} controller steps, "
          f"{sub} plant sub-steps each (DPM-4 plant + stage, Kalman DPM-4, 2 VSO, MRC-PE)")
    print(f"  compiled kernel : {loop_s:8.4f} s  ({res['compiled_ns_per_step']:7.1f} ns/step, "
          f"{res['compiled_steps_per_s'] / 1e6:6.2f} M steps/s); with set-up {total:.3f} s")
    print(f"  plain Python    : {res['python_loop_s_scaled_to_run']:8.2f} s  "
          f"({res['python_us_per_step']:7.1f} us/step, timed over {m} steps)")
    print(f"  speed-up {res['speedup']:.0f}x; largest relative difference over the common "
          f"window {diff:.2e}; tracking error {100 * res['rms_error_relative']:.2f} % RMS")
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
