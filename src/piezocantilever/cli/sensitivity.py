"""``piezocantilever sensitivity``: steady-state V_o per newton of tip force."""

from __future__ import annotations

from ._models import add_model_arguments, model_from_args
from .common import add_config_argument, emit_json, load_sensor


def register(sub) -> None:
    p = sub.add_parser("sensitivity", help="steady-state output voltage per newton of tip force")
    add_config_argument(p)
    add_model_arguments(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def run(args) -> int:
    sensor = load_sensor(args)
    if args.model == "exact":
        from ..models import exact_frequency_response
        vpn = float(exact_frequency_response(sensor, [0.0])[0].real)
        modes, form = None, None
    else:
        model = model_from_args(sensor, args)
        vpn = model.sensitivity()
        modes = model.n_modes if args.model == "dpm" else None
        form = args.form if args.model == "dpm" else None
    if args.json:
        emit_json({"volts_per_newton": vpn, "model": args.model, "modes": modes, "form": form})
    else:
        label = args.model.upper() + (f"-{modes} ({form})" if modes else "")
        print(f"{label}: {vpn:.6g} V/N = {vpn * 1e-3:.6g} mV/uN")
    return 0
