"""``piezocantilever sensitivity``: steady-state V_o per newton of tip force."""

from __future__ import annotations

from .common import (add_model_arguments, add_output_arguments, command, conclude, config_dict,
                     load_sensor, model_from_args, model_label)


def register(sub) -> None:
    p = command(sub, "sensitivity", run, help="steady-state output voltage per newton of tip "
                                              "force")
    add_model_arguments(p)
    add_output_arguments(p, out=None)


def run(args) -> int:
    sensor = load_sensor(args)
    if args.model == "exact":
        from ..models import exact_frequency_response
        vpn = float(exact_frequency_response(sensor, [0.0])[0].real)
    else:
        vpn = model_from_args(sensor, args).sensitivity()
    dpm = args.model == "dpm"
    return conclude(args, {"sensitivity_v_per_n": vpn, "model": args.model,
                         "modes": args.modes if dpm else None, "form": args.form if dpm else None},
                  config=config_dict(args, sensor), text=lambda: print(
                      f"{model_label(args)}: {vpn:.6g} V/N = {vpn * 1e-3:.6g} mV/uN"))
