"""``piezocantilever calibrate``: fit the model to measurements and write the
fitted cantilever as a config file. The data files (static, frf, thermal;
what ``frf --out`` and ``noise --out`` write) are read by
:mod:`piezocantilever.calibration.data`.
"""

from __future__ import annotations

from ..errors import InputError, ParameterError
from ..io import parse_units_option
from ..calibration.data import (FRF_KINDS, STATIC, THERMAL, frf_schema, read_frf, read_static,
                                read_thermal)
from ._data import add_columns_argument, data_inputs, file_columns
from .common import (add_flags, add_modes_argument, add_output_arguments, command, commit, count,
                     declare_outputs, finish, load_description, note, quantity)


def register(sub) -> None:
    p = command(sub, "calibrate", run, help="fit thickness, offset/gauge, Q's, tip mass to "
                                            "static, FRF and thermal-noise data")
    p.add_argument("--static", metavar="FILE", help="static V_o against a reference force")
    p.add_argument("--frf", metavar="FILE", help="measured frequency response: per base "
                   "acceleration, or per tip force (what frf --out writes, either input)")
    p.add_argument("--frf-kind", choices=["auto", *FRF_KINDS],
                   default="auto",
                   help="auto (default: from the columns' units), V_o per S'', relative tip "
                        "deflection per S'' (vibrometer), V_o or tip deflection per tip force")
    p.add_argument("--thermal", metavar="FILE", help="thermal-noise PSD of V_o [V^2/Hz]")
    p.add_argument("--thermal-averages", type=count(limit=10 ** 9, why="a spectrum count"),
                   default=None, help="spectra averaged per PSD point (removes the log bias)")
    p.add_argument("--fit", default=None,
                   help="comma-separated parameters: thickness, youngs_modulus, offset, gauge, "
                        "tip_mass, q1, q2, ... (default: thickness,offset,q1 with FRF or "
                        "thermal data, offset with static data only)")
    p.add_argument("--temperature", type=quantity("K", what="--temperature"), default=None,
                   help="temperature of the thermal spectrum [K] (default: the config's "
                        "[noise] temperature, else 300)")
    add_flags(p, "--units")
    add_modes_argument(p, default=4, help="modes of the DPM fitted to the data")
    add_output_arguments(p, out="write the fitted cantilever as a config (TOML) that every "
                                "command reads; the config's [noise] table is kept",
                         plot="draw the data against the fitted model", metavar="TOML")
    add_columns_argument(p)


def _split_units(text):
    """``--units`` split by the files that have each column; a name no file has is refused."""
    given = parse_units_option(text)
    known = set(STATIC.names) | set(THERMAL.names) | set(frf_schema("base-voltage").names)
    unknown = [n for n in given if n not in known]
    if unknown:
        raise InputError(f"--units names {', '.join(map(repr, unknown))}, which no "
                         f"calibration file has; the columns are {', '.join(sorted(known))}")
    return lambda schema: {k: v for k, v in given.items() if k in schema.names}


def _read_data(args, units):
    """(static, frf, thermal) records of the files given, each read with its
    column mapping and units (None where not given)."""
    frf_names = frf_schema("base-voltage" if args.frf_kind == "auto" else args.frf_kind)
    files = ((args.static, STATIC, read_static, {}),
             (args.frf, frf_names, read_frf, {"kind": args.frf_kind}),
             (args.thermal, THERMAL, read_thermal, {"averages": args.thermal_averages}))
    given = [f for f in files if f[0]]
    cols = file_columns(args, [schema for _, schema, _, _ in given])
    records = {schema.name: read(path, units=units(schema), columns=c, **kw)
               for (path, schema, read, kw), c in zip(given, cols)}
    return tuple(records.get(schema.name) for _, schema, _, _ in files)


def _header(args, r) -> str:
    """The written config's header: the files fitted and each parameter's result."""
    lines = ["Fitted by piezocantilever calibrate from: " + ", ".join(
        f"{k} {v}" for k, v in (("static", args.static), ("frf", args.frf),
                                ("thermal", args.thermal)) if v)]
    lines += [f"{p.name} = {p.value:.6g} +- {p.std:.2g} {p.unit}"
              + (f" ({p.note})" if p.note else "") if p.identifiable else f"{p.name}: {p.note}"
              for p in r.parameters]
    return "\n".join(lines)


def run(args) -> int:
    from ..calibration import calibrate
    from ..config import load_noise_table, write_config
    if not (args.static or args.frf or args.thermal):
        raise ParameterError("give at least one of --static, --frf, --thermal")
    outs, out, plot = declare_outputs(args, inputs=data_inputs(args.static, args.frf,
                                                               args.thermal),
                                      out_suffixes=(".toml",))
    units = _split_units(args.units)
    description = load_description(args)
    sensor = description.sensor
    noise_table = load_noise_table(args.config)
    static, frf, thermal = _read_data(args, units)
    fit = args.fit or ("thickness,offset,q1" if (frf or thermal) else "offset")
    temperature = args.temperature or description.noise.temperature
    r = calibrate(sensor, static=static, frf=frf, thermal=thermal, fit=fit,
                  temperature=temperature, n_modes=args.modes)
    body = r.to_dict()
    commit(outs, out=out, plot=plot, figure=r.plot, write=lambda path: write_config(
        r.sensor, path, header=_header(args, r), noise=noise_table))
    note(*r.notes, prefix="note: ")
    return finish(args, body, sensor=sensor, out=out, plot=plot, text=lambda: _print(r, body))


def _print(r, body) -> None:
    print(f"{'parameter':<16} {'nominal':>12} {'fitted':>12} {'std':>10}  note")
    for p in r.parameters:
        fitted = f"{p.value:>12.6g} {p.std:>10.2g}" if p.identifiable else f"{'-':>12} {'-':>10}"
        print(f"{p.name:<16} {p.nominal:>12.6g} {fitted}  {p.note}")
    for k, (v, s) in r.nuisance.items():
        print(f"{k:<16} {'':>12} {v:>12.6g} {s:>10.2g}  nuisance")
    names = r.correlation_names
    if len(names) > 1:
        print("correlations: " + "; ".join(
            f"{names[i]}/{names[j]} {r.correlation[i, j]:+.3f}"
            for i in range(len(names)) for j in range(i + 1, len(names))))
    for k, v in body["rms_residual"].items():
        print(f"rms residual {k}: {v:.4g} (sigma used {r.sigma[k]:.4g})"
              if v is not None else f"rms residual {k}: not finite")
