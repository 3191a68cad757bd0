"""Design-sweep speed: 1e5 designs, stiffness, the first three natural
frequencies (tip mass included), the exact static V/N and the exact RHP zero.

    python benchmarks/bench_sweep.py [--designs 100000] [--repeat 3]

Two cases: the CLI's grid (thickness x resistor end, 316 x 316), where the
root finders run once per distinct resistor span and tip-mass ratio; and
1e5 designs that all differ (random thickness, length, resistor start and
end, tip mass), where every design needs its own roots. The same designs in
water add Sader's resonance and Q of each mode (theory 16.3); that case is
printed as a ratio to the vacuum one, and is no part of the goal.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

import numpy as np  # noqa: E402

from piezocantilever import presets  # noqa: E402
from piezocantilever.beam.fluid import water  # noqa: E402
from piezocantilever.design.sweep import sweep  # noqa: E402


def best(fn, repeat):
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return min(out)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--designs", type=int, default=100_000)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    s = presets.prc400()
    side = int(round(np.sqrt(a.designs)))
    grid = {"thickness": np.linspace(2e-6, 5e-6, side), "end": np.linspace(50e-6, 200e-6, side)}
    rng = np.random.default_rng(0)
    n = a.designs
    length = rng.uniform(300e-6, 500e-6, n)
    free = {"thickness": rng.uniform(2e-6, 5e-6, n), "length": length,
            "start": rng.uniform(0.0, 0.1, n) * length, "end": rng.uniform(0.15, 0.9, n) * length,
            "tip_mass": rng.uniform(0.0, 1e-10, n)}
    sweep(s, vary={"thickness": [3e-6]})  # imports
    tg = best(lambda: sweep(s, vary=grid), a.repeat)
    tf = best(lambda: sweep(s, vary=free, grid=False), a.repeat)
    r = sweep(s, vary=free, grid=False)
    print(f"grid {side} x {side} = {side * side:,} designs: {tg:.3f} s "
          f"({tg / side ** 2 * 1e9:.0f} ns/design)")
    print(f"{n:,} designs all different:          {tf:.3f} s ({tf / n * 1e9:.0f} ns/design); "
          f"RHP zero found for {np.isfinite(r.rhp_zero).sum():,}, "
          f"zero/omega_1 in {np.nanmin(r.rhp_zero_ratio):.3g} .. "
          f"{np.nanmax(r.rhp_zero_ratio):.3g}")
    print("goal (1e5 designs < 1 s):", "met" if max(tg, tf) < 1.0 else "NOT met")
    wet = s.with_fluid(water())
    tw = best(lambda: sweep(wet, vary=free, grid=False), 1)
    print(f"the same {n:,} designs in water (Sader's f_R and Q too): {tw:.3f} s, "
          f"{tw / tf:.2f} x the vacuum sweep")
    return 0


if __name__ == "__main__":
    sys.exit(main())
