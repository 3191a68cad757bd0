"""Time ``characterize`` on a folder of 100 force-curve records of 10,000
samples each (Hertz, approach and retract, offset, drift and noise), through
the force route and through the voltage route (the PRC-400 preset, the
voltage its static sensitivity gives, with a bridge offset, a drift and
noise), on the CPUs available; prints the times, their ratio to the 10 s
budget, the CPU seconds spent (the workers' and its own), and saves a JSON.

    python benchmarks/bench_characterize.py [--out bench_characterize.json]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

BUDGET_S = 10.0
RATE = 2000.0  # samples per second


def _records(n_curves: int, n: int, k: float, noise: float):
    """(t, f, a) of each record: the tip indentation of Hertz's law solved for a
    triangular stage motion, with offset, drift and white noise."""
    rng = np.random.default_rng(0)
    R = 5e-6
    for _ in range(n_curves):
        E = 2e3 * (1 + 0.3 * rng.standard_normal()) * (k / 0.02)
        a = np.concatenate([np.linspace(0, 4e-6, n // 2), np.linspace(4e-6, 0, n - n // 2)])
        s = a - 2.4e-6
        # d + c d^1.5 / k = s for the tip's indentation d (bisection)
        c = 4 / 3 * abs(E) * math.sqrt(R)
        lo, hi = np.zeros_like(s), np.maximum(s, 0)
        for _ in range(80):
            mid = 0.5 * (lo + hi)
            g = mid + c * mid ** 1.5 / k - s
            hi, lo = np.where(g > 0, mid, hi), np.where(g > 0, lo, mid)
        f = c * np.maximum(0.5 * (lo + hi), 0) ** 1.5
        t = np.arange(n) / RATE
        yield t, f + 3e-9 + 4e-10 * t + rng.normal(0, noise, n), a


def write_folder(folder: Path, n_curves: int = 100, n: int = 10_000) -> None:
    """Force-route records (time, force, base_position)."""
    for i, (t, f, a) in enumerate(_records(n_curves, n, 0.02, 2e-11)):
        with open(folder / f"curve_{i:03d}.csv", "w") as fh:
            fh.write("time,force,base_position\n")
            np.savetxt(fh, np.column_stack([t, f, a]), delimiter=",", fmt="%.17g")


def write_voltage_folder(folder: Path, sensor, n_curves: int = 100, n: int = 10_000) -> None:
    """Voltage-route records (time, voltage, base_position) of ``sensor``."""
    from piezocantilever.beam.static import slope_difference_per_force
    from piezocantilever.readout.piezoresistor import voltage_per_slope
    S = voltage_per_slope(sensor) * slope_difference_per_force(sensor)
    for i, (t, f, a) in enumerate(_records(n_curves, n, sensor.stiffness, 2e-10)):
        v = f * S + 2e-3
        with open(folder / f"curve_{i:03d}.csv", "w") as fh:
            fh.write("time,voltage,base_position\n")
            np.savetxt(fh, np.column_stack([t, v, a]), delimiter=",", fmt="%.17g")


def _children_cpu() -> float:
    """User and system CPU seconds of the joined child processes."""
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="bench_characterize.json")
    args = ap.parse_args(argv)
    from piezocantilever import presets
    from piezocantilever.characterization import FitOptions, identify_many
    opts = FitOptions(model="hertz", tip_radius=5e-6)
    out = {"samples_per_curve": 10_000, "budget_s": BUDGET_S}
    for route in ("force", "voltage"):
        with tempfile.TemporaryDirectory() as tmp:
            folder = Path(tmp)
            if route == "force":
                write_folder(folder)
                kw = dict(sensor=None, spring_constant=0.02)
            else:
                sensor = presets.prc400()
                write_voltage_folder(folder, sensor)
                kw = dict(sensor=sensor)
            sensor = kw.pop("sensor")
            t0, c0, k0 = time.perf_counter(), time.process_time(), _children_cpu()
            res = identify_many(folder, sensor, opts, show_progress=False, **kw)
            seconds = time.perf_counter() - t0
            # CPU seconds of this process and of the workers it joined: the
            # wall time of a shared machine moves with its load, these less
            cpu = time.process_time() - c0 + _children_cpu() - k0
        s = res.summary()
        out[route] = {"n_curves": s["n_curves"], "n_ok": s["n_ok"], "seconds": seconds,
                      "cpu_seconds": cpu, "ratio_to_budget": seconds / BUDGET_S,
                      "workers": s.get("workers")}
        print(f"{route} route, 100 curves x 10,000 samples: {seconds:.2f} s on "
              f"{s.get('workers')} workers ({seconds / BUDGET_S:.2f} of the {BUDGET_S:g} s "
              f"budget), {cpu:.2f} CPU s ({1e3 * cpu / s['n_curves']:.0f} ms a curve); "
              f"{s['n_ok']} ok; load average {os.getloadavg()[0]:.2f}")
    Path(args.out).write_text(json.dumps(out, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
