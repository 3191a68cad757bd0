"""Start-up costs, each measured in fresh processes:

- ``import piezocantilever`` (goal < 0.5 s; kernels load lazily), from
  ``python -X importtime``;
- the simulation kernels' first call with an empty numba disk cache
  (compilation) and in a second process (loading the cache);
- the commands a new user runs first, cold (a fresh, empty
  ``NUMBA_CACHE_DIR`` in a temporary folder: a fresh install) and warm (the
  same command again, the cache filled by the cold run), and their ratio
  (for information: a first run compiles, once; ``piezocantilever warm-up``
  pays that up front):

  ``piezocantilever simulate --preset prc400 --force step:100e-9 --duration 2e-3
  --rate 10e6 --out rec.csv``, ``piezocantilever estimate-force --preset prc400
  --data rec.csv --out force.csv`` and ``piezocantilever reproduce --quick``.

    python benchmarks/bench_import.py [--repeat 2] [--skip-reproduce] [--json PATH]

Cold and warm runs alternate over ``--repeat`` rounds; each figure is the
best of its rounds, and the ratio is also given as the median of the rounds'
own ratios (a round's cold and warm runs are a minute apart at most, so a
slow phase of a shared machine falls on both). Each cold run gets an empty
cache of its own. Writes the figures as JSON (default
benchmarks/results/bench_import.json).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

SRC = str(Path(__file__).resolve().parents[1] / "src")
PROBE = ("import json, time; t = time.perf_counter(); import piezocantilever.kernels as k; "
         "t_imp = time.perf_counter() - t; from piezocantilever.cli.warm_up import warm_up; "
         "c = warm_up(); "
         "print(json.dumps({'import_s': t_imp, 'first_call_s': c}))")


def run(args, env_extra=None, cwd=None):
    env = dict(os.environ, PYTHONPATH=SRC, **(env_extra or {}))
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, env=env,
                          check=True, cwd=cwd)


def timed(args, env_extra, cwd) -> float:
    t0 = time.perf_counter()
    run(args, env_extra, cwd)
    return time.perf_counter() - t0


def commands(work: Path, skip_reproduce: bool) -> dict[str, list[str]]:
    cli = ["-m", "piezocantilever.cli.main"]
    cmds = {
        "simulate": cli + ["simulate", "--preset", "prc400", "--force", "step:100e-9",
                           "--duration", "2e-3", "--rate", "10e6", "--out", "rec.csv",
                           "--json"],
        "estimate-force": cli + ["estimate-force", "--preset", "prc400", "--data", "rec.csv",
                                 "--out", "force.csv", "--json"],
    }
    if not skip_reproduce:
        cmds["reproduce --quick"] = cli + ["reproduce", "--quick", "--out", "repro", "--json"]
    return cmds


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--skip-reproduce", action="store_true",
                    help="leave out reproduce --quick (about a minute each run)")
    ap.add_argument("--json", default=str(Path(__file__).parent / "results" / "bench_import.json"))
    a = ap.parse_args()
    res = run(["-X", "importtime", "-c", "import piezocantilever"])
    line = [ln for ln in res.stderr.splitlines() if ln.rstrip().endswith("| piezocantilever")]
    us = int(line[0].split("|")[1])
    print(f"import piezocantilever: {us / 1e6:.3f} s cumulative (python -X importtime); "
          f"goal < 0.5 s: {'met' if us < 5e5 else 'NOT met'}")
    out = {"import_s": us / 1e6}
    with tempfile.TemporaryDirectory() as cache:
        env = {"NUMBA_CACHE_DIR": cache}
        first = json.loads(run(["-c", PROBE], env).stdout)
        second = json.loads(run(["-c", PROBE], env).stdout)
    print(f"simulation kernels, empty disk cache: import {first['import_s']:.3f} s, first "
          f"call (compile) {first['first_call_s']:.2f} s")
    print(f"simulation kernels, second process:   import {second['import_s']:.3f} s, first "
          f"call (cache load) {second['first_call_s']:.2f} s")
    out["kernels"] = {"compile_s": first["first_call_s"], "cache_load_s": second["first_call_s"]}
    out["commands"] = {}
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        cmds = commands(work, a.skip_reproduce)
        # rounds of: the cold runs in order (estimate-force reads what simulate
        # wrote), each with an empty cache of its own; then the warm ones,
        # sharing a cache that the first of them fills. Interleaved rounds let
        # a slow phase of a shared machine fall on cold and warm alike; each
        # figure is the best of its rounds.
        cold = {name: [] for name in cmds}
        warm = {name: [] for name in cmds}
        for _ in range(a.repeat):
            for name, args in cmds.items():
                with tempfile.TemporaryDirectory() as c:
                    cold[name].append(timed(args, {"NUMBA_CACHE_DIR": c}, work))
            with tempfile.TemporaryDirectory() as c:
                for args in cmds.values():
                    run(args, {"NUMBA_CACHE_DIR": c}, work)  # fills the cache
                for name, args in cmds.items():
                    warm[name].append(timed(args, {"NUMBA_CACHE_DIR": c}, work))
    print("\ncommand                cold [s]   warm [s]   cold / warm (target <= 1.3)"
          "   median of the rounds' ratios")
    for name in cmds:
        c, w = min(cold[name]), min(warm[name])
        rounds = sorted(x / y for x, y in zip(cold[name], warm[name]))
        median = float(np.median(rounds))
        out["commands"][name] = {"cold_s": c, "warm_s": w, "cold_over_warm": c / w,
                                 "rounds_cold_s": cold[name], "rounds_warm_s": warm[name],
                                 "median_round_cold_over_warm": median}
        print(f"{name:<20s} {c:9.2f} {w:10.2f} {c / w:12.2f} {median:18.2f}")
    path = Path(a.json)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
