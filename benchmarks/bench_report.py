"""Size of the force-map report per 1,000 curves, and the time to write it.

The curves are the real JPK force map and QI map of tests/data/afm (7
curves of 600 to 14,000 samples each, fitted once with the Hertz law),
placed over grids of 500 and 2,000 curves. The report shows each record at
about 500 points, so its size grows with the number of curves, whatever
their length; the fixed part is mostly Plotly.js. Prints both sizes, the
size per 1,000 curves (their difference over 1,500 curves) and the fixed
part; needs the report and afm extras.

    python benchmarks/bench_report.py
"""

from __future__ import annotations

import dataclasses
import tempfile
import time
from pathlib import Path

from piezocantilever.characterization import BatchResult, FitOptions, identify_many

ROOT = Path(__file__).resolve().parents[1]
FILES = ("fmt-jpk-fd_map-data-reference-points.jpk-force-map",
         "fmt-jpk-fd_2020.02.07-16.29.05.036.jpk-qi-data")


def fitted() -> list:
    options = FitOptions(model="hertz", tip_radius=10e-6, poisson=0.5)
    out: list = []
    for name in FILES:
        out += identify_many(ROOT / "tests" / "data" / "afm" / name, None, options,
                             show_progress=False).curves
    return out


def grid_batch(curves: list, n: int) -> BatchResult:
    nx = int(n ** 0.5)
    placed = [dataclasses.replace(c, info=dict(c.info, source="map", curve_id=f"map:{i}",
                                               position_m=((i % nx) * 1e-6, (i // nx) * 1e-6)))
              for i, c in enumerate(curves[i % len(curves)] for i in range(n))]
    return BatchResult(curves=placed, options=FitOptions(model="hertz", tip_radius=10e-6,
                                                         poisson=0.5))


def main() -> None:
    curves = fitted()
    sizes = {}
    with tempfile.TemporaryDirectory() as tmp:
        for n in (500, 2000):
            t = time.perf_counter()
            path = grid_batch(curves, n).report(Path(tmp) / f"r{n}.html")
            dt = time.perf_counter() - t
            sizes[n] = path.stat().st_size
            print(f"{n:5d} curves: {sizes[n] / 1e6:6.2f} MB, written in {dt:.1f} s")
    per_1000 = (sizes[2000] - sizes[500]) / 1.5
    print(f"per 1,000 curves: {per_1000 / 1e6:.2f} MB; fixed part "
          f"{(sizes[500] - per_1000 / 2) / 1e6:.2f} MB")


if __name__ == "__main__":
    main()
