"""An archive of force maps through ``characterize``'s batch: curves per
second per core, peak memory, and the time 10^6 curves would take.

Generates ``--curves`` synthetic Hertz curves (E* about 2 kPa, R = 5 um,
k = 0.02 N/m, ``--samples`` samples each, approach and retract, offset,
drift and noise) as HDF5 force maps of ``--per-file`` curves (one group per
curve, with its grid position), then runs ``identify_many`` on them with
the results streamed to a results file, on ``--workers`` processes.

    python benchmarks/bench_archive.py [--curves 100000] [--samples 400]
        [--per-file 1000] [--workers N] [--json PATH]

Prints the wall and CPU time, curves per second, curves per second per
core (the curves over the CPU seconds of this process and its workers),
the peak resident memory of this process and of the largest worker, and
the time for 10^6 curves on 2 cores and on 64 (the per-core rate times
the cores: the curves are independent, so a cluster scales with its cores
until the results file's single writer is the limit; the rows it writes per
second are printed too).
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

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

K, R, E_STAR = 0.02, 5e-6, 2e3
N_TEMPLATES = 64


def _templates(n: int, rng) -> list:
    """(advance, force) of curves solved exactly for Hertz's law by bisection."""
    out = []
    a = np.concatenate([np.linspace(0, 4e-6, n // 2), np.linspace(4e-6, 0, n - n // 2)])
    s = a - 2.4e-6
    for _ in range(N_TEMPLATES):
        c = 4 / 3 * E_STAR * (1 + 0.2 * rng.standard_normal()) * math.sqrt(R)
        lo, hi = np.zeros_like(s), np.maximum(s, 0)
        for _ in range(80):
            mid = 0.5 * (lo + hi)
            g = mid + c * mid ** 1.5 / K - s
            hi, lo = np.where(g > 0, mid, hi), np.where(g > 0, lo, mid)
        out.append((a, c * np.maximum(0.5 * (lo + hi), 0) ** 1.5))
    return out


def write_archive(folder: Path, n_curves: int, n: int, per_file: int) -> int:
    """HDF5 force maps of ``per_file`` curves; returns the files written."""
    import h5py
    rng = np.random.default_rng(0)
    temps = _templates(n, rng)
    t = np.arange(n) / 1000.0
    n_files = math.ceil(n_curves / per_file)
    for i in range(n_files):
        with h5py.File(folder / f"map{i:05d}.h5", "w") as h:
            for j in range(min(per_file, n_curves - i * per_file)):
                a, f = temps[(i * per_file + j) % N_TEMPLATES]
                g = h.create_group(f"c{j:05d}")
                noisy = f + 3e-9 + 4e-10 * t + rng.normal(0, 2e-11, n)
                g.create_dataset("force", data=noisy).attrs["unit"] = "N"
                g.create_dataset("base_position", data=a).attrs["unit"] = "m"
                g.attrs["position_x"], g.attrs["position_y"] = 1e-6 * j, 1e-6 * i
                g.attrs["spring_constant"] = K
    return n_files


def writer_rate(folder: Path, results: Path) -> float:
    """Rows per second the results file's writer takes: the batch's rows
    written again, 100 per write, as one process would."""
    from piezocantilever.characterization.results_file import ResultsWriter, read_results
    cols, units = read_results(results)
    rows = [{n: v[j] for n, v in cols.items()} for j in range(len(cols["curve_id"]))]
    t0 = time.perf_counter()
    with ResultsWriter(folder / "again.csv", units) as w:
        for i in range(0, len(rows), 100):
            w.write_many(rows[i:i + 100])
    return len(rows) / (time.perf_counter() - t0)


def _cpu(who) -> float:
    ru = resource.getrusage(who)
    return ru.ru_utime + ru.ru_stime


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--curves", type=int, default=100_000)
    ap.add_argument("--samples", type=int, default=400)
    ap.add_argument("--per-file", type=int, default=1000)
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    from piezocantilever.characterization import FitOptions, identify_many
    from piezocantilever.cluster import usable_cores
    workers = args.workers or usable_cores()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "archive"
        folder.mkdir()
        t0 = time.perf_counter()
        n_files = write_archive(folder, args.curves, args.samples, args.per_file)
        t_gen = time.perf_counter() - t0
        rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        c0, k0 = _cpu(resource.RUSAGE_SELF), _cpu(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        res = identify_many(folder, None, FitOptions(model="hertz", tip_radius=R),
                            workers=workers, results=Path(tmp) / "results.csv",
                            show_progress=False)
        wall = time.perf_counter() - t0
        cpu = _cpu(resource.RUSAGE_SELF) - c0 + _cpu(resource.RUSAGE_CHILDREN) - k0
        rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        rss_child = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
        rows_per_s = writer_rate(Path(tmp), Path(tmp) / "results.csv")
    s = res.summary()
    per_core = s["n_curves"] / cpu
    out = {"curves": s["n_curves"], "ok": s["n_ok"], "files": n_files,
           "samples_per_curve": args.samples, "workers": workers, "wall_s": wall,
           "cpu_s": cpu, "curves_per_s": s["n_curves"] / wall,
           "curves_per_s_per_core": per_core, "peak_rss_mb": rss / 1024,
           "peak_rss_mb_before_run": rss0 / 1024, "peak_rss_worker_mb": rss_child / 1024,
           "hours_1e6_on_2_cores": 1e6 / (2 * per_core) / 3600,
           "hours_1e6_on_64_cores": 1e6 / (64 * per_core) / 3600,
           "writer_rows_per_s": rows_per_s, "generate_s": t_gen, "load_average": os.getloadavg()[0]}
    print(f"{out['curves']} curves ({out['ok']} ok) of {args.samples} samples in {n_files} "
          f"files on {workers} workers: {wall:.1f} s, {out['curves_per_s']:.1f} curves/s, "
          f"{per_core:.1f} curves/s per core ({cpu:.1f} CPU s); peak memory "
          f"{out['peak_rss_mb']:.0f} MB here (before the run {out['peak_rss_mb_before_run']:.0f}"
          f" MB), {out['peak_rss_worker_mb']:.0f} MB in the largest worker; 10^6 curves: "
          f"{out['hours_1e6_on_2_cores']:.2f} h on 2 cores, "
          f"{60 * out['hours_1e6_on_64_cores']:.1f} min on 64 cores; the results writer takes "
          f"{rows_per_s:.0f} rows/s; load average "
          f"{out['load_average']:.2f}")
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
