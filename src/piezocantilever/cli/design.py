"""``piezocantilever design``: constrained optimisation of geometry and bias."""

from __future__ import annotations

from .common import add_config_argument, emit_json, load_sensor, positive_int, progress
from .noise import add_noise_arguments, noise_from_args, parse_band

__all__ = ["register", "run"]


def register(sub) -> None:
    p = sub.add_parser("design", help="optimise geometry and bias for force resolution under "
                                      "constraints, DPM against the static lumped figure")
    add_config_argument(p)
    p.add_argument("--goal", choices=["force-resolution"], default="force-resolution")
    p.add_argument("--band", required=True, help="F_LO:F_HI in Hz, e.g. 1:10e3")
    p.add_argument("--constraint", action="append", default=[], metavar="EXPR",
                   help="e.g. 'f1>=20kHz', 'power<=2mW' (power per arm, V_b^2/4R), "
                        "'stiffness<=1N/m'; repeatable")
    p.add_argument("--vary", default="thickness,end,bias",
                   help="comma-separated: thickness, length, width, end, bias")
    p.add_argument("--starts", type=positive_int, default=6, help="optimiser starts")
    p.add_argument("--seed", type=int, default=0, help="seed of the random starts")
    p.add_argument("--out", metavar="TOML", help="write the optimal design as a config")
    add_noise_arguments(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..design.optimize import optimize_design, parse_constraint
    band = parse_band(args.band)
    cons = [parse_constraint(c) for c in args.constraint]
    sensor = load_sensor(args)
    rc = noise_from_args(args, sensor)
    nm, sensor, geometry = rc.noise, rc.sensor, rc.geometry
    if geometry is None:
        progress("[design] no resistor geometry given: R scales with the resistor length "
                 "at the config's sheet resistance")
    r = optimize_design(sensor, nm, band=band, goal=args.goal, vary=args.vary,
                        constraints=cons, geometry=geometry, starts=args.starts,
                        seed=args.seed)
    out = r.to_dict()
    if args.out:
        from ..config import write_config
        write_config(r.sensor, args.out, header=(
            f"Optimal design for {args.goal} over {band[0]:g}..{band[1]:g} Hz, "
            f"constraints: {', '.join(args.constraint) or 'none'}"))
        out["config"] = args.out
    if args.json:
        emit_json(out)
        return 0
    o, lo_, n = r.optimum, r.lumped_optimum, r.nominal
    rows = [("thickness", 1e6, "um"), ("length", 1e6, "um"), ("width", 1e6, "um"),
            ("end", 1e6, "um"), ("bias", 1.0, "V"), ("resistance", 1.0, "ohm"),
            ("f1", 1e-3, "kHz"), ("power", 1e3, "mW"), ("stiffness", 1.0, "N/m"),
            ("mdf_dpm", 1e12, "pN"), ("mdf_lumped", 1e12, "pN")]
    print(f"{'':<12} {'nominal':>12} {'DPM optimum':>12} {'lumped opt.':>12}")
    for k, sc, u in rows:
        print(f"{k + ' [' + u + ']':<16} {n[k] * sc:>8.4g} {o[k] * sc:>12.4g} "
              f"{lo_[k] * sc:>12.4g}")
    d = out["dpm_vs_lumped"]
    print(f"the lumped optimum is {100 * d['lumped_design_worse_by']:.3g} % worse by the DPM "
          f"than the DPM optimum; its lumped figure is optimistic by "
          f"{100 * d['lumped_claim_optimistic_by']:.3g} %")
    for c in r.constraints:
        print(f"constraint {c['constraint']}: value {c['value']:.6g} {c['unit']}"
              + ("  ACTIVE" if c["active"] else ""))
    if not r.feasible:
        print("no start found a design that meets every constraint")
    return 0 if r.feasible else 1
