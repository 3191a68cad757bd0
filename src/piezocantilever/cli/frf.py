"""``piezocantilever frf``: frequency response at given frequencies.

``--out`` writes ``frequency_hz``, ``real_<unit>``, ``imag_<unit>``,
``magnitude_<unit>`` and ``phase_rad``; the response per base acceleration
to voltage is what ``calibrate --frf`` reads.
"""

from __future__ import annotations

import numpy as np

from ..errors import ParameterError
from ..io import key
from .common import (add_model_arguments, add_output_arguments, add_quantity, command, commit,
                     declare_outputs, finish, load_sensor, model_from_args, model_label)

# SI unit of the response, by (input, output)
UNITS = {("force", "voltage"): "V/N", ("base-acceleration", "voltage"): "V s^2/m",
         ("force", "tip-deflection"): "m/N", ("base-acceleration", "tip-deflection"): "s^2"}
MAX_FREQUENCIES = 100_000


def register(sub) -> None:
    p = command(sub, "frf", run, help="frequency response from force or base acceleration to "
                                      "voltage or tip deflection")
    add_model_arguments(p)
    p.add_argument("--input", choices=["force", "base-acceleration"], default="force")
    p.add_argument("--output", choices=["voltage", "tip-deflection"], default="voltage")
    add_quantity(p, "--freq", "Hz", "frequencies [Hz], each > 0 ('50 kHz' or 5e4)", nargs="+",
                 required=True, metavar="HZ")
    add_quantity(p, "--loss-factor", "", "hysteretic loss factor of the exact model (default: "
                 "1/Q_1 of the config; only with --model exact)")
    add_output_arguments(p, out="write a CSV: frequency_hz, real, imag, magnitude (unit "
                                "suffixed) and phase_rad",
                         plot="draw magnitude and phase")


def _response(sensor, model, f, args):
    """The response at ``f`` [Hz] of ``model``, or of the exact PDE when it is None."""
    if model is not None:
        return model.frequency_response(f, input=args.input, output=args.output)
    from ..models import exact_frequency_response
    eta = args.loss_factor if args.loss_factor is not None else 2 * sensor.damping.zeta(1)[0]
    with np.errstate(all="ignore"):
        return exact_frequency_response(sensor, f, input=args.input, output=args.output,
                                        loss_factor=eta)


def run(args) -> int:
    if len(args.freq) > MAX_FREQUENCIES:
        raise ParameterError(f"--freq gives {len(args.freq)} frequencies; at most "
                             f"{MAX_FREQUENCIES}")
    if args.loss_factor is not None and args.model != "exact":
        raise ParameterError("--loss-factor applies to --model exact only; the DPM and "
                             "LPM take their damping from the config's quality_factor")
    outs, out, plot = declare_outputs(args)
    f = np.asarray(args.freq, dtype=float)
    sensor = load_sensor(args)
    model = None if args.model == "exact" else model_from_args(sensor, args)
    try:
        g = _response(sensor, model, f, args)
    except ParameterError as exc:  # the model's own limit on the frequencies
        raise ParameterError(f"--freq: {exc}") from None
    g = np.asarray(g, dtype=complex)
    bad = ~np.isfinite(g)
    if bad.any():
        raise ParameterError(f"--freq {f[bad][0]:g} Hz: the {model_label(args)} response "
                             "cannot be computed there (it overflows); give lower frequencies "
                             "or --model dpm")
    unit = UNITS[(args.input, args.output)]
    # the columns of --out and --json, keyed with their unit suffix
    cols = {"frequency_hz": f, key("real", unit): g.real, key("imag", unit): g.imag,
            key("magnitude", unit): np.abs(g), "phase_rad": np.angle(g)}

    def figure():
        from types import SimpleNamespace

        from ..plotting import plot_bode
        fig = plot_bode(SimpleNamespace(freq_hz=f, response={model_label(args): g}))
        fig.axes[0].set_title(f"{args.input} to {args.output}, {model_label(args)}")
        fig.axes[0].set_ylabel(f"|G| [{unit}]")
        return fig
    commit(outs, out=out, columns=lambda: (cols, None), plot=plot, figure=figure)
    body = {"model": model_label(args), "input": args.input, "output": args.output,
            "unit": unit, **cols}
    return finish(args, body, sensor=sensor, out=out, plot=plot,
                  text=lambda: _print(f, g, unit))


def _print(f, g, unit: str) -> None:
    # the same quantities, in the same units, as the columns of --out
    print(f"{'f [Hz]':>14} {'|G| [' + unit + ']':>22} {'phase [rad]':>12}")
    for fi, gi in zip(f, g):
        print(f"{fi:>14.6g} {abs(gi):>22.6g} {np.angle(gi):>12.4f}")
