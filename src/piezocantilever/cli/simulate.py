"""``piezocantilever simulate``: time response to force and base motion,
written as CSV (a valid input of ``estimate-force``)."""

from __future__ import annotations

import numpy as np

from ..parameters import ParameterError
from ._models import add_model_arguments, model_from_args
from .common import add_config_argument, load_sensor, positive_float, progress


def register(sub) -> None:
    p = sub.add_parser("simulate", help="time response (exact ZOH) to tip force and base motion")
    add_config_argument(p)
    add_model_arguments(p, exact=False)
    p.add_argument("--force", default="zero", metavar="SPEC",
                   help="tip force [N]: step:AMP[:T0], ramp:RATE, sine:AMP:FREQ, "
                        "chirp:AMP:F0:F1, pulse:AMP:WIDTH[:T0], or FILE.csv:COLUMN")
    base = p.add_mutually_exclusive_group()
    base.add_argument("--base", default=None, metavar="SPEC",
                      help="base position S [m] (sine, chirp, or FILE.csv:COLUMN; its "
                           "acceleration is taken analytically, or by finite differences "
                           "from a CSV)")
    base.add_argument("--base-acceleration", default=None, metavar="SPEC",
                      help="base acceleration S'' [m/s^2] instead of --base")
    p.add_argument("--duration", type=positive_float, required=True, help="length [s]")
    p.add_argument("--rate", type=positive_float, required=True, help="sample rate [Hz]")
    p.add_argument("--out", required=True,
                   help="output file: .csv (all signals), or .h5 / .npy for long runs, "
                        "simulated in chunks and streamed to disk at bounded memory "
                        "(outputs only; built-in signals only)")
    p.add_argument("--plot", default=None, help="also save a figure (PNG)")
    p.set_defaults(func=run)


def _csv_signal(spec: str, t: np.ndarray, what: str):
    from ..io import read_csv
    path, _, column = spec.rpartition(":")
    cols = read_csv(path)
    if "time" not in cols or column not in cols:
        raise ParameterError(f"{what} {spec!r}: the CSV needs columns 'time' and {column!r}; "
                             f"it has {list(cols)}")
    tc, vc = cols["time"], cols[column]
    if np.any(~np.isfinite(vc)):
        rows = (np.nonzero(~np.isfinite(vc))[0] + 1)[:10].tolist()
        raise ParameterError(f"{what} {spec!r}: column {column!r} has NaN in data rows {rows}")
    if np.any(np.diff(tc) <= 0):
        raise ParameterError(f"{what} {spec!r}: time must increase")
    if t[-1] > tc[-1] * (1 + 1e-9) or t[0] < tc[0]:
        raise ParameterError(f"{what} {spec!r}: the CSV covers {tc[0]!r}..{tc[-1]!r} s, the "
                             f"run needs 0..{t[-1]!r} s")
    return np.interp(t, tc, vc)


def _signal(spec: str, t: np.ndarray, duration: float, what: str, derivative: int = 0):
    from ..signals import parse_signal
    if ".csv:" in spec:
        v = _csv_signal(spec, t, what)
        for _ in range(derivative):
            v = np.gradient(v, t)
        return v
    return parse_signal(spec, duration=duration, name=what)(t, derivative)


_STREAM_SUFFIXES = (".h5", ".hdf5", ".npy")


def _stream(args, model, n: int) -> int:
    """Chunked simulation streamed to HDF5 / npy (kernels.stream)."""
    from ..kernels.stream import signal_inputs, stream_simulation
    from ..signals import parse_signal
    specs = [args.force, args.base or "", args.base_acceleration or ""]
    if any(".csv:" in s for s in specs):
        raise ParameterError("a streamed run (.h5/.npy output) takes built-in signals only, "
                             "not CSV columns")
    force = parse_signal(args.force, duration=args.duration, name="--force")
    if args.base_acceleration is not None:
        acc = parse_signal(args.base_acceleration, duration=args.duration,
                           name="--base-acceleration")
    elif args.base is not None:
        _refuse_impulsive_base(args.base)
        pos = parse_signal(args.base, duration=args.duration, name="--base")

        def acc(t, derivative=0):
            # the realisation takes S'' itself, never its derivatives
            return pos(t, 2 + derivative)
    else:
        acc = None
    res = stream_simulation(model.realization, dt=1.0 / args.rate, n_samples=n,
                            inputs=signal_inputs(model.realization, force=force,
                                                 base_acceleration=acc),
                            path=args.out, progress=progress)
    progress(f"wrote {args.out} ({n} samples, {model.name}, {res.seconds:.1f} s, "
             f"{res.n_chunks} chunks)")
    return 0


def _refuse_impulsive_base(spec: str) -> None:
    if spec.split(":")[0] in ("step", "ramp", "staircase", "triangle"):
        raise ParameterError(f"--base {spec!r}: a base position with jumps or corners "
                             "has impulsive acceleration; give --base-acceleration, or a "
                             "smooth sine, chirp or pulse")


def run(args) -> int:
    from pathlib import Path

    from ..io import write_csv
    sensor = load_sensor(args)
    model = model_from_args(sensor, args)
    n = int(round(args.duration * args.rate)) + 1
    if n < 2:
        raise ParameterError(f"--duration {args.duration!r} s at --rate {args.rate!r} Hz "
                             "gives fewer than 2 samples")
    if Path(args.out).suffix.lower() in _STREAM_SUFFIXES:
        return _stream(args, model, n)
    if n > 20_000_000:
        raise ParameterError(f"{n} samples are too many for a CSV held in memory; write "
                             "to a .h5 or .npy file, which streams in chunks")
    fastest = model.modes.frequencies_hz[-1] if model.modes is not None else None
    if fastest is not None and args.rate < 2 * fastest:
        progress(f"warning: --rate {args.rate:.4g} Hz is below twice the highest mode "
                 f"({fastest:.4g} Hz); ZOH stays exact but the samples alias that mode")
    t = np.arange(n) / args.rate
    force = _signal(args.force, t, args.duration, "--force")
    if args.base_acceleration is not None:
        acc = _signal(args.base_acceleration, t, args.duration, "--base-acceleration")
        pos = None
    elif args.base is not None:
        _refuse_impulsive_base(args.base)
        pos = _signal(args.base, t, args.duration, "--base")
        acc = _signal(args.base, t, args.duration, "--base", derivative=2)
    else:
        pos, acc = np.zeros(n), np.zeros(n)
    if n > 200_000:
        progress(f"simulating {model.name}: {n} samples ...")
    res = model.simulate(t, force=force, base_acceleration=acc)
    cols = {"time": t, "voltage": res["voltage"], "tip_deflection": res["tip_deflection"],
            "force": force}
    if pos is not None:
        cols["base_position"] = pos
    cols["base_acceleration"] = acc
    write_csv(args.out, cols, comments=[
        f"piezocantilever simulate: {model.name}, rate {args.rate:g} Hz",
        "units: time s, voltage V, tip_deflection m, force N, base_position m, "
        "base_acceleration m/s^2"])
    if args.plot:
        from ..plotting import save_figure
        save_figure(res.plot(), args.plot)
    progress(f"wrote {args.out} ({n} samples, {model.name})")
    return 0
