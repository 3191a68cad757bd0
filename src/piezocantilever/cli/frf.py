"""``piezocantilever frf``: frequency response at given frequencies."""

from __future__ import annotations

import numpy as np

from ..parameters import ParameterError
from ._models import add_model_arguments, model_from_args
from .common import add_config_argument, emit_json, load_sensor, positive_float

_UNITS = {("force", "voltage"): "V/N", ("base-acceleration", "voltage"): "V/(m/s^2)",
          ("force", "tip-deflection"): "m/N",
          ("base-acceleration", "tip-deflection"): "m/(m/s^2)"}


def register(sub) -> None:
    p = sub.add_parser("frf", help="frequency response from force or base acceleration "
                                   "to voltage or tip deflection")
    add_config_argument(p)
    add_model_arguments(p)
    p.add_argument("--input", choices=["force", "base-acceleration"], default="force")
    p.add_argument("--output", choices=["voltage", "tip-deflection"], default="voltage")
    p.add_argument("--freq", type=float, nargs="+", required=True, metavar="HZ",
                   help="frequencies [Hz], each > 0")
    p.add_argument("--loss-factor", type=positive_float, default=None,
                   help="hysteretic loss factor of the exact model (default: 1/Q_1 of the "
                        "config; only with --model exact)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def run(args) -> int:
    f = np.asarray(args.freq, dtype=float)
    bad = f[~(np.isfinite(f) & (f > 0))]
    if len(bad):
        raise ParameterError(f"--freq {bad[0]!r} Hz must be a positive finite frequency")
    sensor = load_sensor(args)
    if args.model == "exact":
        from ..models import exact_frequency_response
        eta = args.loss_factor if args.loss_factor is not None else \
            2 * sensor.damping.zeta(1)[0]
        g = exact_frequency_response(sensor, f, input=args.input, output=args.output,
                                     loss_factor=eta)
    else:
        if args.loss_factor is not None:
            raise ParameterError("--loss-factor applies to --model exact only; the DPM and "
                                 "LPM take their damping from the config's quality_factor")
        g = model_from_args(sensor, args).frequency_response(f, input=args.input,
                                                            output=args.output)
    unit = _UNITS[(args.input, args.output)]
    if args.json:
        emit_json({"freq_hz": f, "real": g.real, "imag": g.imag, "unit": unit})
    else:
        print(f"{'f [Hz]':>14} {'|G| [' + unit + ']':>22} {'phase [deg]':>12}")
        for fi, gi in zip(f, g):
            print(f"{fi:>14.6g} {abs(gi):>22.6g} {np.degrees(np.angle(gi)):>12.3f}")
    return 0
