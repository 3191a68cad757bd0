"""``piezocantilever sweep``: figures of merit over a grid of designs,
written as CSV, optionally drawn as a heat map, optionally run on a Dask
cluster (:mod:`piezocantilever.design.sweep`)."""

from __future__ import annotations

import math
import time

import numpy as np

from ..errors import MissingDependencyError, ParameterError
from ..design.sweep import VARY_EXAMPLE as _EXAMPLE
from ..design.sweep import parse_grid, sweep
from ..limits import MAX_MODES
from ..io.naming import key
from ..io.tables import column_name
from .common import (MODES_WHY, add_flags, add_output_arguments, command, commit, count, declare_outputs,
                     finish, load_sensor)


def register(sub) -> None:
    p = command(sub, "sweep", run, help="stiffness, frequencies (and in a fluid Sader's "
                                        "resonances and Q), V/N and the RHP zero over a grid of "
                                        "designs")
    p.add_argument("--vary", action="append", required=True, metavar="NAME=SPEC",
                   help=f"a parameter and its values, e.g. {_EXAMPLE}; repeat for a grid. "
                        "NAME: length, width, thickness, tip_mass, start, end, offset, "
                        "youngs_modulus, density, poisson_ratio, bias, gain")
    p.add_argument("--frequencies", type=count(limit=MAX_MODES, why=MODES_WHY), default=3,
                   metavar="N", help="natural frequencies f1_hz..fN_hz per design (default 3); "
                                     "in a fluid also fluid_f1_hz.. and quality_factor_1..")
    p.add_argument("--quantity", default="sensitivity",
                   help="what --plot shows: stiffness, f1_hz.., fluid_f1_hz.., "
                        "quality_factor_1.., sensitivity, rhp_zero, rhp_zero_ratio, "
                        "tip_mass_ratio (default sensitivity)")
    add_flags(p, "--scheduler")
    p.add_argument("--chunk", type=count(limit=10 ** 7, why="designs per task"), default=None,
                   help="designs per task (default 20000 locally, 50000 on Dask)")
    add_output_arguments(p, out="write a CSV, one row per design (unit-suffixed columns)",
                         plot="draw a heat map over two varied parameters, a line over one")


def run(args) -> int:
    outs, out, plot = declare_outputs(args)
    import importlib.util
    if args.scheduler is not None and importlib.util.find_spec("distributed") is None:
        raise MissingDependencyError("--scheduler needs the optional 'dask' extra: pip install "
                                     "'piezocantilever[dask]'")
    vary = parse_grid(args.vary, n_modes=args.frequencies)
    n = math.prod(len(v) for v in vary.values())
    if plot is not None and len(vary) > 2:
        raise ParameterError(f"--plot draws one or two varied parameters; {len(vary)} "
                             "are varied")
    sensor = load_sensor(args)
    started = time.perf_counter()
    res = sweep(sensor, vary=vary, n_modes=args.frequencies, chunk_size=args.chunk,
                scheduler=args.scheduler)
    seconds = time.perf_counter() - started
    if plot is not None:
        res.quantity(args.quantity)  # a bad name fails before anything is written
    units = res.column_units()
    from ..plotting import plot_sweep
    commit(outs, out=out, columns=lambda: (
        {column_name(k, units.get(k)): v for k, v in res.columns().items()}, None),
        plot=plot, figure=lambda: plot_sweep(res, args.quantity))
    summary = {"designs": n, "varied": {k: {"first": v[0], "last": v[-1], "count": len(v)}
                                        for k, v in vary.items()},
               "units": {k: units[k] for k in vary},
               key("wall_time", "s"): seconds}
    wet = () if sensor.fluid.is_vacuum else ("fluid_f1_hz", "quality_factor_1")
    for q in ("stiffness", "f1_hz", *wet, "sensitivity", "rhp_zero_ratio"):
        v = res.quantity(q)
        finite = v[np.isfinite(v)]
        summary[column_name(q, units.get(q))] = \
            {"min": float(finite.min()), "max": float(finite.max())} if finite.size else None
    r = summary[column_name("sensitivity", units.get("sensitivity"))]
    vpn = "none finite" if r is None else f"{r['min']:.6g} to {r['max']:.6g}"
    return finish(args, summary, sensor=sensor, out=out, plot=plot,
                  text=lambda: print(f"{n} designs in {seconds:.3g} s; V/N from {vpn}"))
