"""``piezocantilever design``: constrained optimisation of geometry and bias."""

from __future__ import annotations

import numpy as np

from ..errors import ParameterError
from .common import (add_flags, add_output_arguments, command, commit, count, declare_outputs,
                     finish, note)
from .noise import add_band_argument, add_noise_arguments, band_readout


MAX_STARTS = 100
ROWS = [("thickness", 1e6, "um"), ("length", 1e6, "um"), ("width", 1e6, "um"),
        ("end", 1e6, "um"), ("bias", 1.0, "V"), ("resistance", 1.0, "ohm"),
        ("f1", 1e-3, "kHz"), ("power", 1e3, "mW"), ("temperature", 1.0, "K"),
        ("stiffness", 1.0, "N/m"),
        ("mdf_dpm", 1e12, "pN"), ("mdf_lumped", 1e12, "pN")]


def register(sub) -> None:
    p = command(sub, "design", run, help="optimise geometry and bias for force resolution under "
                                         "constraints, DPM against the static lumped figure")
    p.add_argument("--goal", choices=["force-resolution"], default="force-resolution")
    add_band_argument(p)
    p.add_argument("--constraint", action="append", default=[], metavar="EXPR",
                   help="e.g. 'f1>=20kHz', 'power<=2mW' (power per arm, V_b^2/4R), "
                        "'temperature<=5K' (largest self-heating rise), 'stiffness<=1N/m'; "
                        "repeatable")
    p.add_argument("--vary", default="thickness,end,bias",
                   help="comma-separated: thickness, length, width, end, bias")
    p.add_argument("--starts", type=count(limit=MAX_STARTS, why="each start is a full "
                                          "optimisation"), default=6,
                   help=f"optimiser starts (default 6, at most {MAX_STARTS})")
    add_flags(p, "--seed", help="seed of the random starts (default 0)")
    add_noise_arguments(p)
    add_output_arguments(p, out="write the optimal design as a config (TOML) that every "
                                "command reads", plot="draw the optima against the nominal "
                                                      "design", metavar="TOML")


def run(args) -> int:
    from ..config import load_noise_table, write_config
    from ..design.optimize import optimize_design, parse_constraint
    outs, out, plot = declare_outputs(args, out_suffixes=(".toml",))
    band = args.band
    if len(args.constraint) > 20:
        raise ParameterError(f"--constraint is given {len(args.constraint)} times; at most 20")
    cons = [parse_constraint(c) for c in args.constraint]
    rc = band_readout(args)
    nm, sensor, geometry = rc.noise, rc.sensor, rc.geometry
    r = optimize_design(sensor, nm, band=band, goal=args.goal, vary=args.vary,
                        constraints=cons, geometry=geometry, starts=args.starts,
                        seed=args.seed)
    if not r.feasible:
        from ..errors import DesignError
        raise DesignError(f"no start found a design that meets every constraint "
                          f"({', '.join(args.constraint)}); nothing was written: relax a "
                          "constraint, widen --vary or raise --starts")
    if geometry is None:
        note("note: no resistor geometry given: R scales with the resistor length at the "
             "config's sheet resistance")
    if nm.hooge_alpha == 0:
        note("warning: the optimum ignores 1/f noise (--hooge-alpha is 0), which favours "
             "long resistors and high bias; give --hooge-alpha and --carrier-count or --doping")
    body = r.to_dict()
    commit(outs, out=out, plot=plot, figure=lambda: plot_design(r, ROWS),
           write=lambda path: write_config(r.sensor, path, header=(
               f"Optimal design for {args.goal} over {band[0]:g}..{band[1]:g} Hz, "
               f"constraints: {', '.join(args.constraint) or 'none'}"),
               noise=load_noise_table(args.config)))
    return finish(args, body, sensor=sensor, out=out, plot=plot, text=lambda: _print(r, body))


def _print(r, body) -> None:
    o, lo_, n = r.optimum, r.lumped_optimum, r.nominal
    print(f"{'':<16} {'nominal':>8} {'DPM optimum':>12} {'lumped opt.':>12}")
    for k, sc, u in ROWS:
        print(f"{k + ' [' + u + ']':<16} {n[k] * sc:>8.4g} {o[k] * sc:>12.4g} "
              f"{lo_[k] * sc:>12.4g}")
    d = body["dpm_vs_lumped"]
    claim = 100 * d["lumped_claim_optimistic_by"]
    print(f"the lumped optimum is {100 * d['lumped_design_worse_by']:.3g} % worse by the DPM "
          f"than the DPM optimum; its lumped figure is "
          + (f"optimistic by {claim:.3g} %" if claim >= 0 else f"pessimistic by {-claim:.3g} %"))
    for c in r.constraints:
        active = "  (active)" if c["active"] else ""
        scale, unit = next(((sc, u) for k, sc, u in ROWS if k == c["quantity"]),
                           (1.0, c["unit"]))
        print(f"{c['constraint']}: {c['value'] * scale:.6g} {unit}" + active)


def plot_design(result, rows):
    """Nominal design, DPM optimum and lumped optimum, each relative to nominal."""
    from ..plotting import pyplot
    plt = pyplot()
    names = [k for k, _, _ in rows]
    fig, ax = plt.subplots(figsize=(8, 4))
    xs = np.arange(len(names))
    for j, (label, d) in enumerate((("DPM optimum", result.optimum),
                                    ("lumped optimum", result.lumped_optimum))):
        ratio = [d[k] / result.nominal[k] if result.nominal[k] else np.nan for k in names]
        ax.bar(xs + (j - 0.5) * 0.4, ratio, width=0.4, label=label)
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set_xticks(xs, names, rotation=30, ha="right")
    ax.set_ylabel("value / nominal")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, axis="y")
    fig.tight_layout()
    return fig
