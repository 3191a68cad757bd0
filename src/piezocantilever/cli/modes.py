"""``piezocantilever modes``: natural frequencies and eigenvalues."""

from __future__ import annotations

from .common import (add_modes_argument, add_output_arguments, command, commit, declare_outputs,
                     finish, load_sensor)


def register(sub) -> None:
    p = command(sub, "modes", run, help="natural frequencies f_i and eigenvalues lambda_i = "
                                        "beta_i L")
    add_modes_argument(p, default=6, help="number of modes")
    add_output_arguments(p, out="write a CSV: mode, lambda, frequency_hz, frequency_ratio",
                         plot="draw the mass-normalised mode shapes")


def run(args) -> int:
    from ..beam import mode_set
    from ..beam.fluid import fluid_modes
    outs, out, plot = declare_outputs(args)
    sensor = load_sensor(args)
    ms = mode_set(sensor, args.modes)
    fm = fluid_modes(sensor, args.modes)
    f = ms.frequencies_hz
    cols = {"mode": list(range(1, ms.n_modes + 1)), "lambda": ms.lam, "frequency": f,
            "frequency_ratio": f / f[0], "fluid_frequency": fm.fluid_frequency_hz,
            "quality_factor": fm.quality_factor}
    commit(outs, out=out, columns=lambda: (cols, {"frequency": "Hz", "fluid_frequency": "Hz"}),
           plot=plot, figure=ms.plot)
    # per mode: the vacuum frequency, and Sader's resonance and Q in the medium
    # (theory 16.3), which in vacuum are the vacuum frequency and the intrinsic Q
    body = {"mode": cols["mode"], "lambda": ms.lam, "frequencies_hz": f,
            "frequency_ratio": cols["frequency_ratio"],
            "fluid_frequency_hz": fm.fluid_frequency_hz, "quality_factor": fm.quality_factor,
            "modes": [{"mode": i + 1, "frequency_hz": float(f[i]),
                       "fluid_frequency_hz": float(fm.fluid_frequency_hz[i]),
                       "quality_factor": float(fm.quality_factor[i])}
                      for i in range(ms.n_modes)]}
    return finish(args, body, sensor=sensor, out=out, plot=plot,
                  text=lambda: _print(ms, fm, sensor.fluid))


def _print(ms, fm, fluid) -> None:
    f = ms.frequencies_hz
    extra = "" if fluid.is_vacuum else f" {'f in ' + fluid.name + ' [kHz]':>20} {'Q':>8}"
    print(f"{'mode':>4} {'lambda':>12} {'f [kHz]':>14} {'f/f1':>9}" + extra)
    for i, (lam, fi) in enumerate(zip(ms.lam, f), start=1):
        tail = "" if fluid.is_vacuum else (f" {fm.fluid_frequency_hz[i - 1] / 1e3:>20.4f}"
                                           f" {fm.quality_factor[i - 1]:>8.3g}")
        print(f"{i:>4} {lam:>12.7f} {fi / 1e3:>14.4f} {fi / f[0]:>9.4f}" + tail)
