"""Many records on all cores: ``simulate_many`` of 1000 Monte-Carlo force
records of 1e5 samples each through DPM-4 (static-correction form, voltage
and tip deflection), on 1 worker and on every core, in the same run.

    python benchmarks/bench_batch.py [--records 1000] [--samples 100000]
                                     [--modes 4] [--repeat 3] [--json PATH]

Prints the wall time of each, the speed-up (the target on 2 cores is >= 1.8x),
whether the parallel outputs equal the serial ones bit for bit, and a
record checked against ``simulate_linear``. The output buffer is allocated
and touched once beforehand, so that both runs time the simulation, not the
kernel's page faults. Writes the figures as JSON (default
benchmarks/results/bench_batch.json).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

# single-threaded BLAS: the few small matrix products here (the ZOH
# exponential) gain nothing from threads, and on a busy 2-core machine a BLAS
# worker thread waiting for a core stalls them for milliseconds
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from piezocantilever import presets  # noqa: E402
from piezocantilever.models import dpm  # noqa: E402
from piezocantilever.models.many import simulate_many  # noqa: E402
from piezocantilever.models.simulate import simulate_linear  # noqa: E402

DT = 1e-7


def best(fn, repeat):
    """Best wall time over ``repeat`` runs, and the process CPU time of that
    run divided by its wall time: the cores it kept busy (on a machine
    shared with other work, fewer than it asked for)."""
    runs = []
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        runs.append((time.perf_counter() - t0, time.process_time() - c0))
    wall, cpu = min(runs)
    return wall, cpu / wall


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--records", type=int, default=1000)
    ap.add_argument("--samples", type=int, default=100_000)
    ap.add_argument("--modes", type=int, default=4)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json", default=str(Path(__file__).parent / "results" / "bench_batch.json"))
    a = ap.parse_args()
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    # the force alone varies between records (the base is still): a one-input model
    model = dpm(presets.prc400(), a.modes, form="static-correction").realization.select(
        inputs=["force"], outputs=["voltage", "tip_deflection"])
    t = np.arange(a.samples) * DT
    rng = np.random.default_rng(3)
    u = rng.standard_normal((a.records, 1, a.samples)) * 1e-8
    out = np.zeros((a.records, 2, a.samples))
    out[...] = 1.0  # touch every page before timing
    simulate_many(model, t, u[:2], workers=1)  # compile or load the kernel
    serial, busy1 = best(lambda: simulate_many(model, t, u, workers=1, out=out), a.repeat)
    y1 = out.copy()
    parallel, busy = best(lambda: simulate_many(model, t, u, workers=cores, out=out), a.repeat)
    same = bool(np.array_equal(y1, out))
    ref = simulate_linear(model, t, u[7]).y
    rec_diff = float(np.max(np.abs(ref - out[7])))
    n = a.records * a.samples
    res = {"model": f"DPM-{a.modes} static-correction, force input, voltage + tip deflection",
           "records": a.records, "samples_per_record": a.samples, "cores": cores,
           "serial_s": serial, "parallel_s": parallel, "speedup": serial / parallel,
           "serial_ns_per_sample": serial / n * 1e9,
           "parallel_ns_per_sample": parallel / n * 1e9,
           "cores_busy_serial": busy1, "cores_busy_parallel": busy,
           "parallel_equals_serial_bitwise": same,
           "record_max_abs_diff_vs_simulate_linear": rec_diff}
    print(f"{res['model']}: {a.records} records x {a.samples:,} samples")
    print(f"  1 worker:        {serial:8.3f} s ({res['serial_ns_per_sample']:.2f} ns/sample)")
    print(f"  {cores} workers:       {parallel:8.3f} s ({res['parallel_ns_per_sample']:.2f} "
          "ns/sample)")
    print(f"  speed-up:        {res['speedup']:8.2f}x (target >= 1.8x on 2 cores)")
    print(f"  cores kept busy (CPU time / wall time): serial {busy1:.2f}, parallel {busy:.2f} "
          f"(below {cores} when other processes hold the cores)")
    print(f"  parallel == serial, bit for bit: {same}")
    print(f"  record 7 against simulate_linear, max |diff|: {rec_diff:.1e}")
    path = Path(a.json)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(res, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
