"""Time ``characterize`` against nanite on the same real curves, in the same
run, then on synthetic folders.

1. nanite: the JPK files of tests/data/afm (nanite's and afmformats' test
   files), one process, one curve at a time. Ours: ``identify_many(FILE,
   workers=1)`` (reading through afmformats, segments, baseline, contact,
   Hertz fit with uncertainties and quality), model hertz, R = 10 um,
   nu = 0.5. nanite: ``load_group``, its default preprocessing
   (compute_tip_position, correct_force_offset, correct_tip_offset) and
   ``fit_model("hertz_para")`` with the same R and nu. Each file is timed
   in interleaved rounds and the best round kept (the machine is shared),
   in wall time and in CPU time of this process (less moved by other
   loads); prints each curve's time in both, the ratios of the totals, and
   our modulus against nanite's (E / E_nanite). The compiled kernels are
   warmed first (compiled, or loaded from numba's cache: ``piezocantilever
   warm-up``), and both tools read each file once before the timing.
2. A folder of 100 records of 10,000 samples (Hertz, approach and retract,
   offset, drift and noise) through the force route and the voltage route
   (the PRC-400 preset), on the CPUs available: the times, their ratio to
   the 10 s budget and the CPU seconds (``--synthetic``).

    python benchmarks/bench_characterize.py [--rounds 3] [--synthetic]
        [--out bench_characterize.json]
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


AFM = Path(__file__).resolve().parents[1] / "tests" / "data" / "afm"
TIP_RADIUS, POISSON = 10e-6, 0.5


def _ours(path: Path):
    from piezocantilever.characterization import FitOptions, identify_many
    opts = FitOptions(model="hertz", tip_radius=TIP_RADIUS, poisson=POISSON)
    t0, c0 = time.perf_counter(), time.process_time()
    res = identify_many(path, None, opts, workers=1, show_progress=False)
    return (time.perf_counter() - t0, time.process_time() - c0), res


def _nanite(path: Path):
    import warnings

    import nanite
    t0, c0 = time.perf_counter(), time.process_time()
    moduli = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for idnt in nanite.load_group(path):
            idnt.apply_preprocessing(["compute_tip_position", "correct_force_offset",
                                      "correct_tip_offset"])
            params = idnt.get_initial_fit_parameters(model_key="hertz_para")
            params["R"].set(value=TIP_RADIUS)
            params["nu"].set(value=POISSON)
            idnt.fit_model(model_key="hertz_para", params_initial=params, segment=0)
            fp = idnt.fit_properties
            moduli.append(float(fp["params_fitted"]["E"].value) if fp.get("success")
                          else math.nan)
    return (time.perf_counter() - t0, time.process_time() - c0), moduli


def against_nanite(rounds: int) -> dict:
    """Section 1 of the module docstring."""
    from piezocantilever.cli.warm_up import JOBS
    files = sorted(AFM.glob("*.jpk-*"))
    t0 = time.perf_counter()
    dict(JOBS)["characterization"]()
    print(f"characterization kernels warmed in {time.perf_counter() - t0:.1f} s (compiled, or "
          "loaded from numba's cache), outside the timing")
    for f in files:  # imports, first calls and the file cache outside the timing
        _ours(f), _nanite(f)
    best = {f: [math.inf, math.inf] for f in files}
    cpu = {f: [math.inf, math.inf] for f in files}
    results = {}
    for _ in range(rounds):
        for f in files:
            t_ours, res = _ours(f)
            t_nan, moduli = _nanite(f)
            best[f] = [min(best[f][0], t_ours[0]), min(best[f][1], t_nan[0])]
            cpu[f] = [min(cpu[f][0], t_ours[1]), min(cpu[f][1], t_nan[1])]
            results[f] = (res, moduli)
    rows, total_ours, total_nan = [], 0.0, 0.0
    print(f"{'curve':<62} {'ours ms':>8} {'nanite ms':>9} {'E/E_nanite':>10}")
    for f in files:
        res, moduli = results[f]
        n = res.n_curves
        total_ours += best[f][0]
        total_nan += best[f][1]
        for j in range(n):
            e = res.rows.get("youngs_modulus", np.full(n, math.nan))[j]
            ratio = e / moduli[j] if j < len(moduli) and moduli[j] else math.nan
            rows.append({"curve_id": res.rows["curve_id"][j], "status": res.rows["status"][j],
                         "ours_ms": 1e3 * best[f][0] / n, "nanite_ms": 1e3 * best[f][1] / n,
                         "e_over_nanite": ratio})
            print(f"{res.rows['curve_id'][j][:62]:<62} {1e3 * best[f][0] / n:8.1f} "
                  f"{1e3 * best[f][1] / n:9.1f} {ratio:10.3f}")
    n_curves = len(rows)
    ratios = np.array([r["e_over_nanite"] for r in rows], float)
    fin = ratios[np.isfinite(ratios)]
    out = {"n_curves": n_curves, "ours_ms_per_curve": 1e3 * total_ours / n_curves,
           "nanite_ms_per_curve": 1e3 * total_nan / n_curves,
           "speedup": total_nan / total_ours,
           "cpu_speedup": sum(c[1] for c in cpu.values()) / sum(c[0] for c in cpu.values()),
           "curves": rows,
           "e_over_nanite_median": float(np.median(fin)) if fin.size else None,
           "within_10_percent": int(np.sum(np.abs(fin - 1) <= 0.1))}
    print(f"{n_curves} curves: ours {out['ours_ms_per_curve']:.1f} ms a curve, nanite "
          f"{out['nanite_ms_per_curve']:.1f} ms a curve: ours {out['speedup']:.2f}x as fast "
          f"in wall time, {out['cpu_speedup']:.2f}x in CPU time "
          f"(best of {rounds} interleaved rounds, load average {os.getloadavg()[0]:.2f}); "
          f"E / E_nanite median {out['e_over_nanite_median']}, {out['within_10_percent']} of "
          f"{fin.size} fitted by both within 10 %")
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="bench_characterize.json")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--synthetic", action="store_true",
                    help="also time the synthetic folders (section 2)")
    args = ap.parse_args(argv)
    out = {"nanite": against_nanite(args.rounds)}
    if args.synthetic:
        out.update(synthetic())
    Path(args.out).write_text(json.dumps(out, indent=2) + "\n")
    return 0


def synthetic() -> dict:
    """Section 2 of the module docstring."""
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
    return out


if __name__ == "__main__":
    sys.exit(main())
