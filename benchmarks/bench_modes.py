"""How building a DPM-n and designing its estimators scales with the mode count.

PRC-400 preset. For each n: the DPM-n model (static-correction form), the
sampled plant the estimators invert (inputs force and base position), and
the design of each estimator on it (``kalman``: a discrete Riccati equation
at 2n + 2 states; ``inverse``, ``observer``, ``offline``: the 2n + 1 zeros of
the sampled model and the partial fractions over them). A design the
numerics cannot support is refused with a one-line reason, printed in its
place. Times are the best of ``--repeat`` runs; the ratio is to n = 4 in the
same run. The target of issue 13: n = 100 in under 2 s.

Below the table, the Kalman filter's Riccati equation at each n (up to
``--qz-up-to``) is solved both ways in the same run: by the design's
structure-preserving doubling and by scipy's generalised-eigenvalue solver
(``scipy.linalg.solve_discrete_are``, QZ), with the time of each, their ratio
and the largest residual of the equation, entry (i, j) relative to
sqrt(P_ii P_jj).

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
from unittest import mock

import numpy as np
import scipy.linalg

from piezocantilever import presets
from piezocantilever.errors import PiezocantileverError
from piezocantilever.estimation import NyquistWarning, make_estimator
from piezocantilever.estimation import kalman
from piezocantilever.models.plant import sensor_plant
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


def _residual(F, H, Q, R, P) -> float:
    """Largest residual of P = F P F' + Q - F P H' (H P H' + R)^-1 H P F' - P,
    entry (i, j) relative to sqrt(P_ii P_jj)."""
    S = H @ P @ H.T + R
    res = F @ P @ F.T + Q - F @ P @ H.T @ np.linalg.solve(S, H @ P @ F.T) - P
    d = np.sqrt(np.abs(np.diag(P)))
    return float(np.max(np.abs(res) / np.outer(d, d)))


def _riccati(sensor, dt, n: int, repeat: int) -> dict:
    """The Kalman design's Riccati equation at DPM-n by doubling and by QZ."""
    seen = {}

    def spy(F, H, Q, R, **kw):
        seen.update(F=F, H=H, Q=Q, R=R)
        return real(F, H, Q, R, **kw)

    real = kalman._filter_riccati
    with mock.patch.object(kalman, "_filter_riccati", spy), warnings.catch_warnings():
        warnings.simplefilter("ignore", NyquistWarning)
        make_estimator("kalman", sensor, dt=dt, n_modes=n)
    F, H, Q, R = seen["F"], seen["H"], seen["Q"], seen["R"]
    t_d, P_d = _best(lambda: real(F, H, Q, R), repeat)
    t_q, P_q = _best(lambda: scipy.linalg.solve_discrete_are(F.T, H.T, Q, R), repeat)
    return {"states": int(F.shape[0]), "doubling_s": t_d, "qz_s": t_q,
            "qz_over_doubling": t_q / t_d, "doubling_residual": _residual(F, H, Q, R, P_d),
            "qz_residual": _residual(F, H, Q, R, P_q)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rate", type=float, default=1e6, help="sample rate [Hz]")
    ap.add_argument("--modes", default=",".join(map(str, MODES)))
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--qz-up-to", type=int, default=100,
                    help="largest n at which the Riccati equation is also solved by QZ")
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
        row["plant_s"], _ = _best(lambda: sensor_plant(sensor, n_modes=n, base_input="position",
                                                       dt=dt), a.repeat)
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
    print("Kalman Riccati equation: doubling (the design) against scipy's QZ solver")
    print(f"{'n':>4s} {'states':>6s} {'doubling s':>10s} {'QZ s':>8s} {'QZ/doubling':>11s} "
          f"{'residual doubling':>17s} {'residual QZ':>11s}")
    for row in rows:
        n = row["n_modes"]
        if n > a.qz_up_to or "design_s" not in row["kalman"]:
            continue
        r = row["kalman"]["riccati"] = _riccati(sensor, dt, n, a.repeat)
        print(f"{n:4d} {r['states']:6d} {r['doubling_s']:10.3f} {r['qz_s']:8.3f} "
              f"{r['qz_over_doubling']:11.1f} {r['doubling_residual']:17.1e} "
              f"{r['qz_residual']:11.1e}")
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
