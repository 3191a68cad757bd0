"""``piezocantilever calibrate``: fit the model to measurements and write the
fitted cantilever as a config file.

CSV columns (see :mod:`piezocantilever.calibration.data`): static
``force, voltage[, voltage_sigma]``; frf ``frequency`` + ``magnitude, phase``
or ``real, imag``; thermal ``frequency, psd``. Units in the header
(``force [nN]``) or by ``--units force=nN,voltage=mV``; bare names are SI.
"""

from __future__ import annotations

from ..parameters import ParameterError
from .common import add_config_argument, emit_json, load_sensor, positive_int, progress

__all__ = ["register", "run"]


def register(sub) -> None:
    p = sub.add_parser("calibrate", help="fit thickness, offset/gauge, Q's, tip mass to "
                                         "static, FRF and thermal-noise data")
    add_config_argument(p)
    p.add_argument("--static", metavar="CSV", help="static V_o against a reference force")
    p.add_argument("--frf", metavar="CSV", help="measured response per base acceleration")
    p.add_argument("--frf-kind", choices=["base-voltage", "base-tip"], default="base-voltage",
                   help="V_o per S'' (default) or relative tip deflection per S'' (vibrometer)")
    p.add_argument("--thermal", metavar="CSV", help="thermal-noise PSD of V_o [V^2/Hz]")
    p.add_argument("--thermal-averages", type=positive_int, default=None,
                   help="spectra averaged per PSD point (removes the log bias)")
    p.add_argument("--fit", default=None,
                   help="comma-separated parameters: thickness, youngs_modulus, offset, gauge, "
                        "tip_mass, q1, q2, ... (default: thickness,offset,q1 with FRF or "
                        "thermal data, offset with static data only)")
    p.add_argument("--temperature", default=None,
                   help="temperature of the thermal spectrum [K] (default: the config's "
                        "[noise] temperature, else 300)")
    p.add_argument("--units", default=None, help="column units, e.g. force=nN,voltage=mV")
    p.add_argument("--modes", type=positive_int, default=None, help="DPM modes")
    p.add_argument("--out", metavar="TOML", help="write the fitted cantilever here")
    p.add_argument("--plot", metavar="PNG", help="figure of the data against the fitted model")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..calibration import calibrate, read_frf, read_static, read_thermal
    from ..calibration.data import parse_units
    if not (args.static or args.frf or args.thermal):
        raise ParameterError("give at least one of --static, --frf, --thermal")
    sensor = load_sensor(args)
    units = parse_units(args.units)
    static = read_static(args.static, units=units) if args.static else None
    frf = read_frf(args.frf, kind=args.frf_kind, units=units) if args.frf else None
    thermal = read_thermal(args.thermal, units=units, averages=args.thermal_averages) \
        if args.thermal else None
    fit = args.fit or ("thickness,offset,q1" if (frf or thermal) else "offset")
    progress(f"[calibrate] fitting {fit}")
    from ..config import load_noise_table
    from .noise import quantity
    temperature = args.temperature if args.temperature is not None else \
        str(load_noise_table(args.config).get("temperature", "300"))
    r = calibrate(sensor, static=static, frf=frf, thermal=thermal, fit=fit,
                  temperature=quantity(temperature, "K", where="--temperature"),
                  n_modes=args.modes)
    out = r.to_dict()
    if args.out:
        from ..config import write_config
        lines = ["Fitted by piezocantilever calibrate from: " + ", ".join(
            f"{k} {v}" for k, v in (("static", args.static), ("frf", args.frf),
                                    ("thermal", args.thermal)) if v)]
        for p in r.parameters:
            if p.identifiable:
                lines.append(f"{p.name} = {p.value:.6g} +- {p.std:.2g} {p.unit}"
                             + (f" ({p.note})" if p.note else ""))
            else:
                lines.append(f"{p.name}: {p.note}")
        write_config(r.sensor, args.out, header="\n".join(lines))
        out["config"] = args.out
    if args.plot:
        from ..plotting import save_figure
        save_figure(r.plot(), args.plot)
        out["plot"] = args.plot
    if args.json:
        emit_json(out)
        return 0
    print(f"{'parameter':<16} {'nominal':>12} {'fitted':>12} {'std':>10}  note")
    for p in r.parameters:
        if p.identifiable:
            print(f"{p.name:<16} {p.nominal:>12.6g} {p.value:>12.6g} {p.std:>10.2g}  {p.note}")
        else:
            print(f"{p.name:<16} {p.nominal:>12.6g} {'-':>12} {'-':>10}  {p.note}")
    for k, (v, s) in r.nuisance.items():
        print(f"{k:<16} {'':>12} {v:>12.6g} {s:>10.2g}  nuisance")
    names = r.correlation_names
    if len(names) > 1:
        print("correlations: " + "; ".join(
            f"{names[i]}/{names[j]} {r.correlation[i, j]:+.3f}"
            for i in range(len(names)) for j in range(i + 1, len(names))))
    for k, v in out["rms_residual"].items():
        print(f"rms residual {k}: {v:.4g} (sigma used {r.sigma[k]:.4g})")
    for n in r.notes:
        progress(f"note: {n}")
    if args.out:
        print(f"wrote {args.out}")
    return 0
