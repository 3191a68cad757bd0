"""``piezocantilever simulate``: time response to force and base motion.

``--out`` takes ``.csv`` (held in memory) or ``.h5``/``.hdf5``/``.npy``
(simulated in chunks and streamed to disk at bounded memory; the ``.npy``
sidecar is ``NAME.npy.json``). Every format holds ``time_s``, ``voltage_v``,
``tip_deflection_m``, ``force_n``, ``base_acceleration_m_per_s2`` and, with
``--base``, ``base_position_m``: a recording ``estimate-force --data`` reads.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..errors import ParameterError, ResourceError
from ..io import stream_format
from ..signals import SPEC_HELP
from ..limits import check_memory
from ._data import (add_columns_argument, data_inputs, file_columns, read_signal,
                    signal_schema)
from .common import (add_flags, add_model_arguments, add_output_arguments, add_quantity, command,
                     csv_signal_path, declare_outputs, finish, load_description, model_from_args,
                     note, save_plot)

SUFFIXES = (".csv", ".h5", ".hdf5", ".npy")
MAX_SAMPLES = 10 ** 12  # a record longer than this is refused whatever the disk
MAX_DRAWN = 2_000_000  # samples a run held in memory (drawn, or with --noise) may have
CHUNK = 1 << 18  # samples per streamed chunk
_CSV_BYTES_PER_CELL = 25  # '%.17g' and a comma
# arrays per sample held by an in-memory run: signals, inputs, outputs and 2 n states
_ARRAYS = 12


def register(sub) -> None:
    p = command(sub, "simulate", run, help="time response (exact ZOH) to tip force and base "
                                           "motion")
    add_model_arguments(p, exact=False)
    p.add_argument("--force", default="zero", metavar="SPEC",
                   help=f"tip force [N]: {SPEC_HELP}; or FILE:COLUMN (a CSV, .h5 or .npy "
                        "with a time column)")
    base = p.add_mutually_exclusive_group()
    base.add_argument("--base", default=None, metavar="SPEC",
                      help="base position S [m] (sine, chirp, pulse, or FILE:COLUMN; its "
                           "acceleration is taken analytically, or by finite differences "
                           "from a file)")
    base.add_argument("--base-acceleration", default=None, metavar="SPEC",
                      help="base acceleration S'' [m/s^2] instead of --base")
    add_flags(p, "--duration")
    add_quantity(p, "--rate", "Hz", "sample rate [Hz] ('10 MHz' or 10e6)", required=True)
    p.add_argument("--noise", action="store_true",
                   help="add the config's readout noise ([noise] table: Johnson, Hooge, "
                        "amplifier, thermomechanical and base-sensor noise) to voltage_v")
    add_flags(p, "--seed", help="seed of the --noise draw (default 0)")
    add_columns_argument(p)
    add_output_arguments(p, out="the record: .csv, or .h5 / .npy for long runs, streamed "
                                "to disk in chunks (built-in signals only)",
                         plot="draw the voltage and tip deflection (a .csv run)")


def _samples(args) -> int:
    n = args.duration * args.rate
    if not math.isfinite(n) or n + 1 > MAX_SAMPLES:
        raise ResourceError(f"--duration {args.duration:g} s at --rate {args.rate:g} Hz asks "
                            f"for {n:.3g} samples, more than {MAX_SAMPLES:.0e}")
    n = int(round(n)) + 1
    if n < 2:
        raise ParameterError(f"--duration {args.duration:g} s at --rate {args.rate:g} Hz "
                             "gives fewer than 2 samples")
    return n


def _signal(spec: str, *, what: str, unit: str, duration: float, tabulated_ok: bool,
            columns=None):
    """``sig(t, derivative)`` for a built-in spec or a FILE:COLUMN signal
    (``columns``: NAME -> HEADER of its file)."""
    from ..signals import parse_signal
    if csv_signal_path(spec) is None:
        return parse_signal(spec, duration=duration, name=what, unit=unit)
    if not tabulated_ok:
        raise ParameterError(f"{what} {spec[:80]!r}: a streamed run (.h5/.npy output) takes "
                             "built-in signals only; write a .csv")
    tc, vc = read_signal(spec, unit=unit, flag=what, columns=columns)
    if tc[0] > 0 or tc[-1] < duration * (1 - 1e-9):
        raise ParameterError(f"{what} {spec[:80]!r}: the file covers {tc[0]:g} .. "
                             f"{tc[-1]:g} s, the run needs 0 .. {duration:g} s")

    def sig(t, derivative=0):
        v = np.interp(t, tc, vc)
        for _ in range(derivative):
            v = np.gradient(v, t)
        return v
    return sig


def _signals(args, streamed: bool):
    """(force, base_acceleration, base_position) as ``sig(t, derivative)``; None where
    absent. ``--columns`` is split over the FILE:COLUMN signals."""
    specs = [(flag, spec, unit) for flag, spec, unit in (
        ("--force", args.force, "N"), ("--base", args.base, "m"),
        ("--base-acceleration", args.base_acceleration, "m/s^2")) if spec is not None]
    files = [(flag, spec, unit) for flag, spec, unit in specs if csv_signal_path(spec)]
    maps = dict(zip([flag for flag, _, _ in files], file_columns(
        args, [signal_schema(spec, unit=unit, flag=flag) for flag, spec, unit in files])))
    if args.base is not None and args.base.split(":")[0] in ("step", "ramp", "staircase",
                                                             "triangle"):
        raise ParameterError(f"--base {args.base!r}: a base position with jumps or corners "
                             "has impulsive acceleration; give --base-acceleration, or a "
                             "smooth sine, chirp or pulse")
    sig = {flag: _signal(spec, what=flag, unit=unit, columns=maps.get(flag),
                         duration=args.duration, tabulated_ok=not streamed)
           for flag, spec, unit in specs}
    pos = sig.get("--base")
    if pos is not None:
        return sig["--force"], lambda t, derivative=0: pos(t, 2 + derivative), pos
    return sig["--force"], sig.get("--base-acceleration"), None


def _columns(t, force, acc, pos) -> dict:
    """The record's input columns at ``t``."""
    cols = {"force": force(t, 0), "base_acceleration": np.zeros_like(t) if acc is None
            else acc(t, 0)}
    return cols if pos is None else {**cols, "base_position": pos(t, 0)}


_UNITS = {"time": "s", "voltage": "V", "tip_deflection": "m", "force": "N",
          "base_acceleration": "m/s^2", "base_position": "m"}


def run(args) -> int:
    n = _samples(args)
    fmt = stream_format(args.out) if args.out else None
    inputs = data_inputs(*map(csv_signal_path, (args.force, args.base, args.base_acceleration)))
    outs, out, plot = declare_outputs(args, inputs=inputs, out_suffixes=SUFFIXES,
                                      sidecar=".json" if fmt == "npy" else None)
    streamed = _check_resources(args, outs, out, plot, fmt, n)
    description = load_description(args)
    sensor = description.sensor
    model = model_from_args(sensor, args)
    force, acc, pos = _signals(args, streamed=streamed)
    with outs.transaction() as tx:
        if streamed:
            last = _stream(tx, out, fmt, model, n, 1.0 / args.rate, force, acc, pos)
        else:
            last = _in_memory(tx, args, out, plot, fmt, n, model, description,
                              (force, acc, pos))
    fastest = model.modes.frequencies_hz[-1] if model.modes is not None else None
    if fastest is not None and args.rate < 2 * fastest:
        note(f"warning: --rate {args.rate:.4g} Hz is below twice the highest mode "
             f"({fastest:.4g} Hz); ZOH stays exact but the samples alias that mode")
    body = {"model": model.name, "form": model.form, "samples": n, "rate_hz": args.rate,
            "duration_s": (n - 1) / args.rate, "final_voltage_v": last["voltage"],
            "final_tip_deflection_m": last["tip_deflection"],
            "max_abs_voltage_v": last["max_abs_voltage"],
            "format": fmt or ("csv" if out else None), "noise": bool(args.noise),
            "seed": args.seed if args.noise else None}
    return finish(args, body, sensor=sensor, out=out, plot=plot, text=lambda: print(
        f"{model.name}: {n} samples at {args.rate:.6g} Hz; final voltage "
        f"{last['voltage']:.6g} V, tip deflection {last['tip_deflection']:.6g} m"))


def _check_resources(args, outs, out, plot, fmt, n: int) -> bool:
    """Whether the run streams to disk (a long record to a .h5 / .npy file; a short
    one is held in memory, to be drawn and carry noise); its memory or disk
    refused up front."""
    in_memory = fmt is None or ((plot is not None or args.noise) and n <= MAX_DRAWN)
    if not in_memory and (plot is not None or args.noise):
        what = "--plot draws" if plot is not None else "--noise draws its noise over"
        raise ParameterError(f"{what} a record held in memory, at most {MAX_DRAWN:,} samples; "
                             f"this one has {n:,} (drop the flag, or read the record back with "
                             "piezocantilever.io.read_table)")
    width = 6 if args.base is not None else 5
    if not in_memory:
        outs.require_space(8.0 * width * n, path=out, flag="--out")
        return True
    check_memory(8.0 * n * (_ARRAYS + 2 * args.modes), what=f"{n:,} samples held in memory",
                 flag="--duration", hint="write to a .h5 or .npy file, which streams in "
                                         "chunks")
    if out is not None:
        outs.require_space(_CSV_BYTES_PER_CELL * width * n, path=out, flag="--out")
    return False


def _in_memory(tx, args, out, plot, fmt, n: int, model, description, signals) -> dict:
    """Simulate the whole record at once (with --noise, its readout noise added),
    write and draw it; returns the record's last values."""
    force, acc, pos = signals
    t = np.arange(n) / args.rate
    inputs = _columns(t, force, acc, pos)
    # the record's two outputs only; a base left out is zero and not simulated
    res = model.simulate(t, force=inputs["force"], outputs=["voltage", "tip_deflection"],
                         base_acceleration=None if acc is None else inputs["base_acceleration"])
    voltage = res["voltage"]
    if args.noise:
        from ..readout.records import noise_record
        voltage = voltage + noise_record(description.sensor, description.noise, n=n,
                                         dt=1.0 / args.rate,
                                         rng=np.random.default_rng(args.seed))
        y = res.y.copy()
        y[res.output_names.index("voltage")] = voltage
        res = dataclasses.replace(res, y=y)
    cols = {"time": t, "voltage": voltage, "tip_deflection": res["tip_deflection"], **inputs}
    last = {**{k: float(v[-1]) for k, v in cols.items()},
            "max_abs_voltage": float(np.max(np.abs(voltage)))}
    if out is not None and fmt is None:
        tx.write_csv(out, cols, _UNITS)
    elif out is not None:  # a .h5 / .npy file in one chunk
        with _writer(tx, out, fmt, list(cols), n, 1.0 / args.rate, model) as writer:
            writer.write(0, list(cols.values()))
    if plot is not None:
        save_plot(tx, plot, res.plot())
    return last


def _writer(tx, out, fmt, names, n: int, dt: float, model):
    """The :class:`~piezocantilever.io.ArrayWriter` of a .h5 / .npy record."""
    from ..io import ArrayWriter, sidecar_path
    return ArrayWriter(tx.path(out), fmt=fmt, names=names, units=[_UNITS[k] for k in names],
                       n_rows=n, attrs={"dt": dt, "t0": 0.0, "model": model.name},
                       sidecar=tx.path(sidecar_path(out)) if fmt == "npy" else None)


def _stream(tx, out, fmt, model, n, dt, force, acc, pos) -> dict:
    """Simulate in chunks of :data:`CHUNK` samples, each appended to ``out``."""
    from ..kernels.modal import Simulator
    from ..models.simulate import signal_inputs
    from ..progress import progress
    real = model.realization
    sim = Simulator.from_discrete(real.discretize(dt))
    inputs = signal_inputs(real, force=force, base_acceleration=acc)
    names = ["time", *real.output_names, *_columns(np.zeros(1), force, acc, pos)]
    peak = 0.0
    with _writer(tx, out, fmt, names, n, dt, model) as writer, \
            progress(total=n, desc="simulate", unit="sample") as bar:
        for k0 in range(0, n, CHUNK):
            t = dt * np.arange(k0, min(n, k0 + CHUNK), dtype=float)
            u = inputs(t)
            if not np.all(np.isfinite(u)):
                raise ParameterError(f"the inputs are not finite at t = "
                                     f"{t[np.argmax(~np.all(np.isfinite(u), axis=0))]:g} s")
            y, _ = sim.run(u)
            writer.write(k0, [t, *y, *_columns(t, force, acc, pos).values()])
            peak = max(peak, float(np.max(np.abs(y[0]))))
            bar.update(len(t))
    return {"voltage": float(y[0][-1]), "tip_deflection": float(y[1][-1]),
            "max_abs_voltage": peak}
