"""``piezocantilever modes``: natural frequencies and eigenvalues."""

from __future__ import annotations

from .common import add_config_argument, emit_json, load_sensor, positive_int


def register(sub) -> None:
    p = sub.add_parser("modes", help="natural frequencies f_i and eigenvalues lambda_i = beta_i L")
    add_config_argument(p)
    p.add_argument("--count", type=positive_int, default=6, metavar="N",
                   help="number of modes (default 6)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..beam import mode_set
    sensor = load_sensor(args)
    ms = mode_set(sensor, args.count)
    if args.json:
        emit_json({"frequencies_hz": ms.frequencies_hz, "lambda": ms.lam})
        return 0
    print(f"{'mode':>4} {'lambda':>12} {'f [kHz]':>14} {'f/f1':>9}")
    for i, (lam, f) in enumerate(zip(ms.lam, ms.frequencies_hz), start=1):
        print(f"{i:>4} {lam:>12.7f} {f / 1e3:>14.4f} {f / ms.frequencies_hz[0]:>9.4f}")
    return 0
