"""How building a DPM-n and designing its estimators scales with the mode count.

PRC-400 preset. For each n: the DPM-n model (static-correction form), the
sampled plant the estimators invert (inputs force and base position), and
the design of each estimator on it (``kalman``: a discrete Riccati equation
at 2n + 2 states; ``inverse``, ``observer``, ``offline``: the 2n + 1 zeros of
the sampled model and the partial fractions over them). A design the
numerics cannot support is refused with a one-line reason, printed in its
place. Times are the best of ``--repeat`` runs; the ratio is to n = 4 in the
same run. The target of issue 13: n = 100 in under 2 s.

    python benchmarks/bench_modes.py [--rate 1e6] [--modes 4,8,...] [--json out.json]
"""

from __future__ import annotations

import os

# one BLAS thread unless the caller says otherwise: on a small shared machine the
# threads of a 200-state factorisation fight the other processes more than they help
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse
import json
import time
import warnings
from pathlib import Path

from piezocantilever import presets
from piezocantilever.errors import PiezocantileverError
from piezocantilever.estimation import NyquistWarning, make_estimator
from piezocantilever.estimation._plant import sampled_plant
from piezocantilever.models import dpm

ESTIMATORS = ("kalman", "inverse", "observer", "offline")
MODES = (4, 8, 16, 32, 50, 64, 100, 150, 200)


def _best(fn, repeat: int):
    best, out = float("inf"), None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rate", type=float, default=1e6, help="sample rate [Hz]")
    ap.add_argument("--modes", default=",".join(map(str, MODES)))
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--json", default="bench_modes.json")
    a = ap.parse_args(argv)
    dt = 1.0 / a.rate
    sensor = presets.prc400()
    modes = [int(m) for m in a.modes.split(",")]
    make_estimator("kalman", sensor, dt=dt, n_modes=2, warn_nyquist=False)  # imports, kernels
    print(f"PRC-400 at {a.rate / 1e6:g} MHz; seconds, best of {a.repeat}; "
          f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')}")
    print(f"{'n':>4s} {'model':>7s} {'plant':>7s} " + " ".join(f"{e:>9s}" for e in ESTIMATORS)
          + "   total   / n=4")
    rows, base_total = [], None
    for n in modes:
        row = {"n_modes": n}
        row["model_s"], _ = _best(lambda: dpm(sensor, n, form="static-correction"), a.repeat)
        row["plant_s"], _ = _best(lambda: sampled_plant(sensor, n, "position", dt), a.repeat)
        cells = []
        for name in ESTIMATORS:
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", NyquistWarning)
                    t, est = _best(lambda: make_estimator(name, sensor, dt=dt, n_modes=n),
                                   a.repeat)
                row[name] = {"design_s": t, "form": ("dense", "modal")[est.recursion.form]
                             if hasattr(est, "recursion") else None}
                cells.append(f"{t:9.3f}")
            except PiezocantileverError as exc:
                row[name] = {"refused": str(exc)}
                cells.append(f"{'refused':>9s}")
        total = row["model_s"] + row["plant_s"] + sum(
            row[e].get("design_s", 0.0) for e in ESTIMATORS)
        row["total_s"] = total
        base_total = base_total or total
        print(f"{n:4d} {row['model_s']:7.3f} {row['plant_s']:7.3f} " + " ".join(cells)
              + f" {total:7.2f} {total / base_total:7.1f}x")
        rows.append(row)
    seen = set()
    for row in rows:
        for name in ESTIMATORS:
            msg = row[name].get("refused")
            if msg and name not in seen:
                seen.add(name)
                print(f"  {name} refused from n = {row['n_modes']}: {msg}")
    at100 = next((r for r in rows if r["n_modes"] == 100), None)
    if at100:
        worst = max((at100[e].get("design_s", 0.0), e) for e in ESTIMATORS)
        print(f"n = 100: model {at100['model_s']:.3f} s, slowest design {worst[1]} "
              f"{worst[0]:.3f} s (target: under 2 s)")
    Path(a.json).write_text(json.dumps({"rate_hz": a.rate, "rows": rows}, indent=2) + "\n")
    print(f"wrote {a.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
