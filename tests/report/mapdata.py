"""A synthetic force map for the report tests: Hertz curves from the closed
form (Johnson 1985, section 4.2), written independently of the fitting code,
on a grid of positions.

Fitting is the slow part and is not what these tests check, so a few
distinct curves are fitted once and their identifications are placed over
the grid, each under its own curve id and position.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from piezocantilever.characterization import BatchResult, FitOptions, identify_arrays

K = 0.02  # cantilever stiffness [N/m]
R = 5e-6  # tip radius [m]
NU = 0.5


def hertz_record(E_star: float, *, n: int = 150, travel=2e-6, contact_at=0.6, noise=5e-12,
                 seed=0, contact=True):
    """(advance [m], force [N]) of an approach and a retract: the tip
    indentation d solves d + F(d) / k = a - x0 with F(d) = 4/3 E* sqrt(R) d^1.5
    (inverted on a dense grid of d, where a(d) is monotonic)."""
    rng = np.random.default_rng(seed)
    a = np.concatenate([np.linspace(0, travel, n), np.linspace(travel, 0, n)])
    x0 = contact_at * travel
    if contact:
        d = np.linspace(-x0, travel, 20000)
        F = 4.0 / 3.0 * E_star * math.sqrt(R) * np.maximum(d, 0.0) ** 1.5
        f = np.interp(a - x0, d + F / K, F)
    else:
        f = np.zeros_like(a)
    return a, f + 1e-10 + noise * rng.standard_normal(a.size)


def templates(options: FitOptions) -> list:
    """Distinct identifications: moduli over a decade (the softest indent
    deep enough to be flagged), and one record with no contact (failed)."""
    out = []
    for j, E in enumerate(np.geomspace(0.5e3, 20e3, 9)):
        a, f = hertz_record(E, seed=j)
        out.append(identify_arrays(options, force=f, advance=a, cantilever_stiffness=K))
    a, f = hertz_record(0.0, contact=False, seed=99)
    out.append(identify_arrays(options, force=f, advance=a, cantilever_stiffness=K))
    return out


def synthetic_map(nx: int = 50, ny: int = 40, pitch: float = 2e-6) -> BatchResult:
    """A ``nx`` x ``ny`` map (``nx * ny`` curves of one file, ``map.h5``),
    positions on a grid of ``pitch`` [m]; every 10th template is the failed one."""
    options = FitOptions(model="hertz", tip_radius=R, poisson=NU)
    base = templates(options)
    curves = []
    for i in range(nx * ny):
        ident = base[(i * 7) % len(base)]
        pos = ((i % nx) * pitch, (i // nx) * pitch)
        info = dict(ident.info, source=f"map.h5:{i}", position_m=pos, curve_id=f"map.h5:{i}")
        curves.append(dataclasses.replace(ident, info=info))
    return BatchResult(curves=curves, options=options, extra={"n_files": 1})
