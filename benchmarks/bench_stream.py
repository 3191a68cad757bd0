"""A long record in bounded memory: 1e8 samples (10 s at 10 MHz) of DPM-4
driven by a chirp force, simulated in chunks by ``piezocantilever simulate
--out FILE.h5|.npy`` (the io package's array writer) and streamed to disk,
each format in its own process; prints wall time, ns/sample and the
process's peak resident memory.

    python benchmarks/bench_stream.py [--samples 100000000] [--chunk 262144]
                                      [--format h5 npy] [--out-dir DIR] [--keep]

The first 1e6 samples of each file are checked bit for bit against one
in-memory simulation of them.
"""

from __future__ import annotations

import argparse
import json
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"
sys.path.insert(0, str(SRC))

DT = 1e-7


def child(fmt: str, n: int, chunk: int, out_dir: Path) -> dict:
    import numpy as np

    from piezocantilever import presets
    from piezocantilever.cli.main import main as cli
    from piezocantilever.cli.warm_up import warm_up
    from piezocantilever.kernels import Simulator
    from piezocantilever.models import dpm

    warm_up()
    rss_before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    path = out_dir / f"stream.{fmt}"
    duration = (n - 1) * DT
    force = "chirp:1e-7:100:1e6"
    t0 = time.perf_counter()
    status = cli(["simulate", "--preset", "prc400", "--modes", "4", "--force", force,
                  "--duration", repr(duration), "--rate", repr(1 / DT), "--out", str(path),
                  "--json"])
    wall = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    # check: the head of the file equals one in-memory run of it
    m = min(n, 1_000_000)
    if fmt == "npy":
        arr = np.load(path, mmap_mode="r")
        f, v = np.asarray(arr["force"][:m]), np.asarray(arr["voltage"][:m])
    else:
        import h5py
        with h5py.File(path, "r") as h5:
            f, v = h5["force"][:m], h5["voltage"][:m]
    real = dpm(presets.prc400(), 4, form="static-correction").realization  # as the command
    y, _ = Simulator.from_discrete(real.discretize(1.0 / (1 / DT))).run(
        np.vstack([np.zeros(m), f]))
    same = bool(np.array_equal(v, y[real.output_names.index("voltage")]))
    return {"format": fmt, "samples": n, "chunk": chunk, "wall_s": wall, "status": status,
            "ns_per_sample": wall / n * 1e9, "file_mb": path.stat().st_size / 2 ** 20,
            "peak_rss_mb": peak, "rss_after_imports_mb": rss_before,
            "head_equals_in_memory_run": same}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=100_000_000)
    ap.add_argument("--chunk", type=int, default=1 << 18)
    ap.add_argument("--format", nargs="+", default=["h5", "npy"], choices=["h5", "npy"])
    ap.add_argument("--out-dir", default=None)
    ap.add_argument("--keep", action="store_true", help="keep the files")
    ap.add_argument("--child", default=None, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.child:
        print(json.dumps(child(a.child, a.samples, a.chunk, Path(a.out_dir))))
        return 0
    out_dir = Path(a.out_dir) if a.out_dir else Path(tempfile.mkdtemp(prefix="bench_stream_"))
    out_dir.mkdir(parents=True, exist_ok=True)
    results = []
    try:
        for fmt in a.format:
            proc = subprocess.run([sys.executable, __file__, "--child", fmt, "--samples",
                                   str(a.samples), "--chunk", str(a.chunk), "--out-dir",
                                   str(out_dir)], capture_output=True, text=True, check=True)
            r = json.loads(proc.stdout.strip().splitlines()[-1])
            results.append(r)
            print(f"{r['format']:>4s}: {r['samples']:,} samples in chunks of {r['chunk']:,}: "
                  f"{r['wall_s']:.1f} s ({r['ns_per_sample']:.1f} ns/sample, inputs and "
                  f"writing included), file {r['file_mb']:.0f} MB, peak RSS "
                  f"{r['peak_rss_mb']:.0f} MB (after imports {r['rss_after_imports_mb']:.0f} "
                  f"MB), first 1e6 samples equal an in-memory run: "
                  f"{r['head_equals_in_memory_run']}")
    finally:
        if not a.keep and not a.out_dir:
            shutil.rmtree(out_dir, ignore_errors=True)
    ok = all(r["peak_rss_mb"] < 500 and r["head_equals_in_memory_run"] for r in results)
    print("peak RSS below 500 MB and files correct:", ok)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
