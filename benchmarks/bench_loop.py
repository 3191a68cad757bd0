"""Closed-loop speed: 1 s of force control at 100 kHz (100,000 controller
steps) with a DPM-4 plant, the DPM-4 Kalman force estimator, the two
variable-structure observers and MRC-PE, in the compiled loop body, beside
the same body run uncompiled (``engine="python"``) in the same process.

    python benchmarks/bench_loop.py [--seconds 1.0] [--python-seconds S]
                                    [--plant-step 1e-6] [--figures] [--rates]
                                    [--json out.json]

The uncompiled run covers ``--python-seconds`` of simulated time (default
0.02 s), its per-step cost scaled to the full run; both are checked to give
the same trajectory over the common window. Reported: wall and CPU (thread)
time of the loop itself (set-up excluded), controller steps per second
against the target of 1e6, plant sub-steps per second, and the ratio to the
uncompiled body.

``--figures`` adds the loop figures that used to sit in docstrings:
overshoot and settling of a 100 nN step against the outer-integral rate
omega_I, and the MRC-PE designs with their slowest time constant against
the controller rate. ``--rates`` adds the tracking error of MRC-PE and PI
on the control study's 10 Hz sine against the controller rate.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from piezocantilever import presets  # noqa: E402
from piezocantilever.control import (Acquisition, ForceReference, Numerics, Spring,  # noqa: E402
                                     Stage, simulate_loop)

TARGET_STEPS_PER_S = 1e6


def speed(sensor, args) -> dict:
    kw = dict(sample=Spring(5.0), trajectory="sine:240e-9:10:260e-9", controller="mrcpe",
              estimator="kalman", acquisition=Acquisition(rate_hz=args.rate), seed=0)
    num = Numerics(plant_modes=4, estimator_modes=4, plant_step=args.plant_step)
    # warm-up: numba compilation (or cache load) and the cached designs
    simulate_loop(sensor, duration=0.001, numerics=num, **kw)
    best = None
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        r = simulate_loop(sensor, duration=args.seconds, numerics=num, **kw)
        total = time.perf_counter() - t0
        if best is None or r.info["loop_cpu_seconds"] < best[0].info["loop_cpu_seconds"]:
            best = (r, total)
    fast, total = best
    wall, cpu = fast.info["loop_seconds"], fast.info["loop_cpu_seconds"]
    n = fast.t.size
    sub = fast.info["substeps"]
    slow = simulate_loop(sensor, duration=args.python_seconds,
                         numerics=dataclasses.replace(num, engine="python"), **kw)
    m = slow.t.size
    py_cpu = slow.info["loop_cpu_seconds"] / m
    diff = max(float(np.max(np.abs(fast[name][:m] - slow[name])) / np.max(np.abs(slow[name])))
               for name in ("true_force", "estimated_force", "stage_command"))
    return {
        "simulated_s": args.seconds, "controller_steps": n, "plant_substeps_per_step": sub,
        "compiled_loop_wall_s": wall, "compiled_loop_cpu_s": cpu,
        "compiled_total_s_with_setup": total,
        "compiled_steps_per_s_wall": n / wall, "compiled_steps_per_s_cpu": n / cpu,
        "compiled_ns_per_step_cpu": 1e9 * cpu / n,
        "compiled_substeps_per_s_cpu": n * sub / cpu,
        "target_steps_per_s": TARGET_STEPS_PER_S,
        "meets_target_cpu": n / cpu >= TARGET_STEPS_PER_S,
        "uncompiled_steps_timed": m, "uncompiled_us_per_step_cpu": 1e6 * py_cpu,
        "compiled_over_uncompiled": py_cpu * n / cpu, "max_relative_difference": diff,
        "rms_error_relative": fast.metrics(start=0.02)["rms_error_relative"],
    }


def _overshoot_and_settling(r) -> tuple[float, float | None]:
    f = r["true_force"]
    target = float(r["desired_force"][-1])
    w = max(1, int(round(0.5e-3 / (r.t[1] - r.t[0]))))
    sm = np.convolve(f, np.ones(w) / w, mode="same")
    return float(np.max(sm[r.t >= 0.005]) / target - 1.0), r.metrics()["settling_time_s"]


def figures(sensor) -> dict:
    """Outer-integral rate against overshoot and settling; MRC-PE designs."""
    from piezocantilever.control.controllers import design_mrcpe, mrcpe_linear_loop
    out = {"omega_i": [], "mrcpe_designs": []}
    for f_i in (5.0, 20.0, 50.0):
        ref = ForceReference(assumed_stiffness=5.0, integral_rate=2 * math.pi * f_i)
        r = simulate_loop(sensor, sample=Spring(5.0), trajectory="step:100e-9:0.005",
                          duration=0.05, reference=ref)
        ov, st = _overshoot_and_settling(r)
        out["omega_i"].append({"integral_rate_hz": f_i, "overshoot": ov, "settling_s": st})
    stage = Stage()
    for rate in (100e3, 50e3, 20e3, 10e3):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            c = design_mrcpe(stage, dt=1 / rate)
        M, _, _ = mrcpe_linear_loop(stage, c, dt=1 / rate)
        rho = float(np.max(np.abs(np.linalg.eigvals(M))))
        out["mrcpe_designs"].append({
            "rate_hz": rate, "observer_bandwidth_x_dt": c.position_observer.k0 / 2 / rate,
            "slope_over_observer": c.slope / (c.position_observer.k0 / 2),
            "k_over_phi_over_slope": c.gain / c.boundary / c.slope,
            "b_hat_over_b": c.b_hat / stage.input_gain,
            "slowest_time_constant_s": -1 / rate / math.log(rho)})
    return out


def rates(sensor) -> list:
    """Tracking error of the study's sine case against the controller rate."""
    rows = []
    for rate in (100e3, 50e3, 20e3, 10e3):
        row = {"rate_hz": rate}
        for ctrl in ("mrcpe", "pi"):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                r = simulate_loop(sensor, sample=Spring(5.0), trajectory="sine:245e-9:10:255e-9",
                                  duration=0.12, controller=ctrl,
                                  acquisition=Acquisition(rate_hz=rate))
            row[f"{ctrl}_rms_error_relative"] = r.metrics(start=0.02)["rms_error_relative"]
        rows.append(row)
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=1.0, help="simulated time [s]")
    ap.add_argument("--python-seconds", type=float, default=0.02,
                    help="simulated time of the uncompiled run [s] (scaled to the run)")
    ap.add_argument("--plant-step", type=float, default=1e-6, help="largest plant sub-step [s]")
    ap.add_argument("--rate", type=float, default=100e3, help="controller rate [Hz]")
    ap.add_argument("--repeat", type=int, default=3, help="compiled runs; the fastest counts")
    ap.add_argument("--figures", action="store_true", help="omega_I and MRC-PE design tables")
    ap.add_argument("--rates", action="store_true", help="tracking error against the rate")
    ap.add_argument("--json", default=None, help="also write the numbers as JSON")
    args = ap.parse_args(argv)
    sensor = presets.prc400()
    res = speed(sensor, args)
    print(f"closed loop, {args.seconds:g} s at {args.rate / 1e3:g} kHz: "
          f"{res['controller_steps']} controller steps, {res['plant_substeps_per_step']} plant "
          "sub-steps each (DPM-4 plant + stage, Kalman DPM-4, 2 VSO, MRC-PE)")
    print(f"  compiled body   : {res['compiled_loop_cpu_s']:8.4f} s CPU "
          f"({res['compiled_ns_per_step_cpu']:7.1f} ns/step, "
          f"{res['compiled_steps_per_s_cpu'] / 1e6:5.2f} M steps/s; target "
          f"{TARGET_STEPS_PER_S / 1e6:g} M: {'met' if res['meets_target_cpu'] else 'NOT met'}), "
          f"wall {res['compiled_loop_wall_s']:.4f} s; with set-up "
          f"{res['compiled_total_s_with_setup']:.3f} s")
    print(f"  uncompiled body : {res['uncompiled_us_per_step_cpu']:7.1f} us/step CPU, timed over "
          f"{res['uncompiled_steps_timed']} steps")
    print(f"  compiled / uncompiled: {res['compiled_over_uncompiled']:.0f}x faster; largest "
          f"relative difference over the common window {res['max_relative_difference']:.2e}; "
          f"tracking error {100 * res['rms_error_relative']:.2f} % RMS")
    if args.figures:
        fig = figures(sensor)
        res["figures"] = fig
        print("outer integral (5 N/m spring, 100 nN step, MRC-PE + Kalman DPM-4):")
        for row in fig["omega_i"]:
            st = row["settling_s"]
            print(f"  omega_I = 2 pi {row['integral_rate_hz']:4.0f} rad/s: overshoot "
                  f"{100 * row['overshoot']:5.1f} %, settling (2 % band) "
                  + (f"{1e3 * st:5.1f} ms" if st is not None else "not settled"))
        print("MRC-PE designs on the default 3 kHz stage:")
        for row in fig["mrcpe_designs"]:
            print(f"  {row['rate_hz'] / 1e3:5.0f} kHz: omega_o dt {row['observer_bandwidth_x_dt']:.2f}"
                  f", lambda/omega_o {row['slope_over_observer']:.3f}, K/Phi/lambda "
                  f"{row['k_over_phi_over_slope']:.2f}, b_hat/b {row['b_hat_over_b']:.3g}; "
                  f"slowest time constant {1e6 * row['slowest_time_constant_s']:.0f} us")
    if args.rates:
        res["rates"] = rates(sensor)
        print("tracking error of the 10 Hz sine (relative RMS of the true force):")
        for row in res["rates"]:
            print(f"  {row['rate_hz'] / 1e3:5.0f} kHz: MRC-PE "
                  f"{100 * row['mrcpe_rms_error_relative']:6.2f} %, PI "
                  f"{100 * row['pi_rms_error_relative']:6.2f} %")
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
