"""What every subcommand shares: the parser, the CONFIG argument, typed flags,
the output flags and their transaction, JSON on stdout, notes on stderr.

The vocabulary (README "Command line"): a mode count is ``--modes``; a flag
that sets a config value is spelled like its TOML key (``carrier_count`` ->
``--carrier-count``); a command that produces data writes it with ``--out``,
draws it with ``--plot`` and prints it as one JSON object with ``--json``.
Every quantity flag takes an SI number or a string with units
(:func:`piezocantilever.units.parse_quantity`).
"""

from __future__ import annotations

import argparse
import os
import stat
import sys
from pathlib import Path
from typing import Iterable, Sequence

from ..errors import OutputError, ParameterError, PiezocantileverError
from ..io.formats import FORMATS
from ..limits import MAX_MODES


TABLE_SUFFIXES = tuple(FORMATS)  # the files a command reads
FORM_HELP = ("DPM form: static-correction (default; mode-acceleration form, exact in the "
             "static limit for every number of modes) or classical (the paper's DPM-i)")


def one_line(message: str, limit: int = 400) -> str:
    """``message`` on one line, shortened to ``limit`` characters."""
    line = " ".join(str(message).split())
    return line if len(line) <= limit else line[:limit] + " ..."


class Parser(argparse.ArgumentParser):
    """argparse, with a usage error on one line (``prog: error: ... (see --help)``);
    its parsers take no abbreviated flags (``--mode`` is not ``--modes``)."""

    def error(self, message: str):  # noqa: D102 - argparse's hook
        self.exit(2, f"{self.prog}: error: {one_line(message)} (see {self.prog} --help)\n")


# -- typed flags -------------------------------------------------------------------

def quantity(unit: str, *, minimum: float | None = 0.0, inclusive: bool = False,
             maximum: float | None = None, what: str = "value"):
    """An argparse type: an SI float in ``unit`` from ``"400 um"`` or a bare SI number,
    above ``minimum`` (None: any; at it too when ``inclusive``), at most ``maximum``."""
    def parse(text: str) -> float:
        from ..units import parse_quantity
        try:
            v = parse_quantity(text, unit, where=what, bare="si")
        except PiezocantileverError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
        u = f" {unit}" if unit else ""
        if minimum is not None and (v < minimum or (v == minimum and not inclusive)):
            raise argparse.ArgumentTypeError(f"{_shown(text)} must be "
                                             f"{'>=' if inclusive else '>'} {minimum:g}{u}")
        if maximum is not None and v > maximum:
            raise argparse.ArgumentTypeError(f"{_shown(text)} is above {maximum:g}{u}, beyond "
                                             "what the model holds")
        return v
    parse.__name__ = f"quantity [{unit}]" if unit else "number"
    return parse


def count(*, limit: int, why: str, minimum: int = 1):
    """An argparse type: a whole number in [minimum, limit] (``why``: the reason for the cap)."""
    def parse(text: str) -> int:
        t = str(text).strip()
        if not t.lstrip("+-").isdigit() or len(t) > 12:
            raise argparse.ArgumentTypeError(f"{_shown(text)} is not a whole number")
        v = int(t)
        if v < minimum:
            raise argparse.ArgumentTypeError(f"{v} must be >= {minimum}")
        if v > limit:
            raise argparse.ArgumentTypeError(f"{v} is more than {limit}: {why}")
        return v
    parse.__name__ = "whole number"
    return parse


def add_quantity(parser, flag: str, unit: str, help: str, *, minimum: float | None = 0.0,
                 inclusive: bool = False, maximum: float | None = None, **kw) -> None:
    """A flag of type :func:`quantity` in ``unit``, its messages naming ``flag``."""
    parser.add_argument(flag, type=quantity(unit, minimum=minimum, inclusive=inclusive,
                                            maximum=maximum, what=flag), help=help, **kw)


MODES_WHY = "the modal numerics are checked up to there (piezocantilever.limits.MAX_MODES)"

# -- the flags several commands take: one definition and one help each -------------------

#: flag -> (the SI unit of a quantity flag, or None; its add_argument keywords)
FLAGS = {
    "--sample": (None, dict(metavar="SPEC", help=(
        "the sample (export: of the controller's test record): spring:K, kelvin-voigt:K:C or hertz:E_STAR:RADIUS (SI units); its "
        "stiffness at 100 nN is the one the controller assumes unless --assumed-stiffness "
        "is given"))),
    "--surface": ("m", dict(minimum=None, default=2e-6, metavar="M", help=(
        "surface position along the stage advance at start [m] (default 2e-6)"))),
    "--assumed-stiffness": ("N/m", dict(metavar="N/M", help=(
        "sample stiffness the controller assumes [N/m] (default: the sample's at 100 nN)"))),
    "--integral-rate": ("rad/s", dict(inclusive=True, metavar="RAD/S", help=(
        "outer force-integral crossover [rad/s] (default 2 pi 20; 0: off)"))),
    "--rate": ("Hz", dict(default=100e3, metavar="HZ", help=(
        "sample rate of the controller and its estimator [Hz] (default 100e3)"))),
    "--duration": ("s", dict(required=True, help="length [s] ('2 ms' or 2e-3)")),
    "--bandwidth": ("Hz", dict(metavar="HZ", help=(
        "estimation band limit [Hz] (the estimator's default if omitted)"))),
    "--seed": (None, dict(type=count(limit=2 ** 32 - 1, minimum=0, why="a 32-bit seed"),
                          default=0)),  # its help names what it seeds
    "--units": (None, dict(default=None, metavar="COL=UNIT,...", help=(
        "units of bare-named columns if not SI, e.g. voltage=mV,force=nN"))),
    "--scheduler": (None, dict(default=None, metavar="ADDRESS", help=(
        "run on the Dask cluster at ADDRESS (tcp://host:8786; needs piezocantilever[dask])"))),
}


def add_flags(parser, *flags: str, **changes) -> None:
    """Each flag of :data:`FLAGS`, its keywords updated with ``changes`` (``required``)."""
    for flag in flags:
        unit, kw = FLAGS[flag]
        kw = {**kw, **changes}
        if unit is None:
            parser.add_argument(flag, **kw)
        else:
            add_quantity(parser, flag, unit, **kw)


def add_modes_argument(parser, *, default: int, help: str, flag: str = "--modes") -> None:
    """A mode count (``--modes``), capped at :data:`piezocantilever.limits.MAX_MODES`."""
    parser.add_argument(flag, type=count(limit=MAX_MODES, why=MODES_WHY), default=default,
                        metavar="N", help=f"{help} (default {default}, at most {MAX_MODES})")


# -- the model (sensitivity, frf, simulate) ----------------------------------------------

def add_model_arguments(parser, *, exact: bool = True) -> None:
    """``--model``, ``--modes`` and ``--form``: the model a command runs."""
    parser.add_argument("--model", choices=["dpm", "lpm", "exact"][:3 if exact else 2],
                        default="dpm", help="distributed (DPM-n, default), lumped (LPM)"
                        + (", or the exact PDE solution (infinite modes)" if exact else ""))
    add_modes_argument(parser, default=4, help="modes of the DPM")
    parser.add_argument("--form", choices=["static-correction", "classical"],
                        default="static-correction", help=FORM_HELP)


def model_from_args(sensor, args):
    """The CantileverModel the arguments name (not for --model exact)."""
    from ..models import build_model
    if args.model == "exact":
        raise ParameterError("--model exact has no state-space form; use it with "
                             "sensitivity or frf, or take --model dpm with many modes")
    return build_model(sensor, model=args.model, n_modes=args.modes, form=args.form)


def model_label(args) -> str:
    """``DPM-4 (static-correction)``, ``LPM`` or ``exact``."""
    return {"dpm": f"DPM-{args.modes} ({args.form})", "lpm": "LPM"}.get(args.model, "exact")


def _shown(text) -> str:
    t = str(text)
    return repr(t if len(t) <= 40 else t[:40] + "...")


def command(sub, name: str, run, *, help: str, config: bool = True):
    """The parser of subcommand ``name``, running ``run``; with ``config``, its
    first arguments are CONFIG and the flags of :func:`add_config_argument`."""
    p = sub.add_parser(name, help=help, allow_abbrev=False)
    p.set_defaults(func=run)
    if config:
        add_config_argument(p)
    return p


# -- the cantilever and its medium (theory 16): the fluid flags win over [fluid] ----------

def add_config_argument(parser: argparse.ArgumentParser) -> None:
    """``CONFIG`` (a TOML path) or ``--preset NAME``, and the keys of the
    ``[fluid]`` table as flags."""
    from ..config import PRESETS
    parser.add_argument("config", nargs="?", metavar="CONFIG",
                        help="TOML file describing the cantilever")
    parser.add_argument("--preset", choices=list(PRESETS),
                        help="a built-in cantilever instead of CONFIG (representative "
                             "values, not datasheet data)")
    parser.add_argument("--fluid", metavar="NAME",
                        help="the medium around the beam: vacuum, air, water, or a name of "
                             "your own with --fluid-density and --fluid-viscosity (wins over "
                             "the config's [fluid] table)")
    add_quantity(parser, "--fluid-density", "kg/m^3", "fluid density ('997 kg/m^3'); "
                 "overrides the named fluid's", metavar="RHO")
    add_quantity(parser, "--fluid-viscosity", "Pa s", "dynamic viscosity ('0.89 mPa s'); "
                 "overrides the named fluid's", metavar="ETA")
    add_quantity(parser, "--heat-transfer-coefficient", "W/(m^2 K)", "convection coefficient "
                 "of the self-heating ('2000 W/(m^2 K)'); overrides the named fluid's and the "
                 "config's [fluid] value", inclusive=True, metavar="H")


_FLUID_FLAGS = {"density": "fluid_density", "viscosity": "fluid_viscosity",
                "heat_transfer_coefficient": "heat_transfer_coefficient"}


def _with_fluid_flags(description, args: argparse.Namespace):
    """``description`` in the medium of the fluid flags: ``--fluid NAME`` replaces
    the config's fluid (at the config's temperature, as ``[fluid]`` would), the
    value flags single values of it; its values and defaulted keys follow."""
    import dataclasses

    from ..config import fluid_from_table
    name = getattr(args, "fluid", None)
    values = {k: getattr(args, a) for k, a in _FLUID_FLAGS.items()
              if getattr(args, a, None) is not None}
    if name is None and not values:
        return description
    sensor = description.sensor
    try:
        fluid = (dataclasses.replace(sensor.fluid, **values) if name is None else
                 fluid_from_table({"name": name, **values},
                                  temperature=description.noise.temperature))
    except ParameterError as exc:
        if name is not None:
            raise
        raise ParameterError(f"the fluid flags on {sensor.fluid.name}: {exc}") from None
    table = dataclasses.asdict(fluid)
    given = set(table) if name is not None else set(values)
    return dataclasses.replace(
        description, sensor=sensor.with_fluid(fluid), medium=table,
        values={**description.values, "fluid": {**description.values["fluid"], **table}},
        defaulted=tuple(w for w in description.defaulted
                        if not (w.startswith("fluid.") and w[len("fluid."):] in given)))


def load_description(args: argparse.Namespace):
    """The :class:`~piezocantilever.config.SensorDescription` of ``args.config``
    or ``args.preset`` (exactly one), the noise flags (of a command that has
    them) winning over ``[noise]`` and the fluid flags over ``[fluid]``; kept
    as ``args.description``, so that every part of a run reads one sensor."""
    from ..config import NOISE_KEYS, ConfigError, load_description as load
    if getattr(args, "description", None) is not None:
        return args.description
    if (args.config is None) == (args.preset is None):
        raise ConfigError("give exactly one of CONFIG (a TOML file) or --preset NAME")
    flags = NOISE_KEYS if getattr(args, "noise_flags", False) else ()
    overrides = {k: getattr(args, k) for k in flags if getattr(args, k, None) is not None}
    labels = {k: "--" + k.replace("_", "-") for k in NOISE_KEYS}
    args.description = _with_fluid_flags(load(args.config, preset=args.preset,
                                              overrides=overrides, labels=labels), args)
    return args.description


def load_sensor(args: argparse.Namespace):
    """The Sensor of :func:`load_description`."""
    return load_description(args).sensor


def config_dict(args, sensor=None) -> dict:
    """The ``config`` a JSON output records (:meth:`SensorDescription.to_dict`),
    with the values of ``sensor`` (a fitted or changed copy) when given."""
    from ..config import sensor_to_dict
    out = load_description(args).to_dict()
    for table, values in ({} if sensor is None else sensor_to_dict(sensor)).items():
        out[table].update(values)
    return out


# -- outputs -------------------------------------------------------------------------

def add_output_arguments(parser, *, out: str | None, plot: str | None = None,
                         json: str = "print one JSON object on stdout (nothing else there)",
                         out_required: bool = False, metavar: str = "FILE") -> None:
    """The output flags: ``--out`` (``out`` its help), ``--plot`` and ``--json``."""
    if out is not None:
        parser.add_argument("--out", required=out_required, metavar=metavar, help=out)
    if plot is not None:
        parser.add_argument("--plot", default=None, metavar="FIGURE",
                            help=f"{plot} (.png, .pdf, .svg, or another matplotlib format)")
    parser.add_argument("--json", action="store_true", help=json)


def _plot_formats() -> frozenset:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    # pgf needs a LaTeX installation; every other Agg format is built in
    return frozenset(FigureCanvasAgg(Figure()).get_supported_filetypes()) - {"pgf"}


def declare_outputs(args, *, inputs: Iterable = (), out_suffixes: Sequence[str] = (".csv",),
                    out_kind: str = "file", sidecar: str | None = None):
    """(the run's :class:`~piezocantilever.io.Outputs`, ``--out``, ``--plot``): the
    two declared and checked before anything is computed (None when not asked)."""
    from ..io import Outputs
    outs = Outputs(inputs=[f for f in (getattr(args, "config", None), *inputs) if f is not None])
    out = plot = None
    if getattr(args, "out", None) is not None:
        if out_kind == "folder":
            out = outs.folder(args.out, flag="--out")
        elif _mode(args.out, stat.S_ISDIR) and str(args.out).strip():
            raise OutputError(f"--out {_shown(args.out)} is a folder; give a file name")
        elif _mode(args.out, stat.S_ISCHR):  # /dev/null: written through as the first format
            out = outs.file(args.out, flag="--out")
        else:
            out = outs.file(args.out, flag="--out", suffixes=out_suffixes, sidecar=sidecar)
    if getattr(args, "plot", None) is not None:
        suffix = Path(args.plot).suffix.lower().lstrip(".")
        formats = _plot_formats()
        if suffix not in formats:
            what = f".{suffix}" if suffix else "no suffix"
            raise OutputError(f"--plot {_shown(args.plot)}: {what} is not a figure format; "
                              f"use one of {', '.join('.' + f for f in sorted(formats))}")
        plot = outs.file(args.plot, flag="--plot")
    return outs, out, plot


def _mode(path, test) -> bool:
    """``test(st_mode)`` of an existing ``path``; False when it cannot be examined."""
    try:
        return bool(test(os.stat(path).st_mode))
    except (OSError, ValueError):
        return False


def save_plot(tx, target, fig) -> None:
    """Write ``fig`` to the declared ``target`` inside the transaction ``tx``."""
    from ..plotting import save_figure
    save_figure(fig, tx.path(target))


def commit(outs, *, out=None, columns=None, write=None, plot=None, figure=None) -> None:
    """Write ``--out`` (a CSV of ``columns()``, its columns and units, or
    ``write(path)``) and ``--plot`` (``figure()``) in one transaction."""
    with outs.transaction() as tx:
        if out is not None and write is not None:
            write(tx.path(out))
        elif out is not None:
            tx.write_csv(out, *columns())
        if plot is not None:
            save_plot(tx, plot, figure())


def csv_signal_path(spec: str | None) -> str | None:
    """The file of a ``FILE:COLUMN`` signal spec (None for a built-in signal)."""
    if spec is None:
        return None
    path, sep, _ = str(spec).rpartition(":")
    return path if sep and Path(path).suffix.lower() in TABLE_SUFFIXES else None


# -- printing ------------------------------------------------------------------------

def emit_json(body: dict, *, config: dict | None = None) -> None:
    """Print exactly one strict JSON object (with ``version``) on stdout."""
    from ..io.jsonio import document, dumps
    sys.stdout.write(dumps(document(body, config=config)) + "\n")


def note(*messages: str, prefix: str = "") -> None:
    """A line for the user on stderr (stdout stays clean for --json), for each message."""
    for m in messages:
        print(f"{prefix}{m}", file=sys.stderr, flush=True)


def conclude(args, body: dict, *, config: dict | None = None, text=None) -> int:
    """The end of a run: ``body`` (with ``config``) as JSON under ``--json``, else
    ``text()``. Returns the exit status, 0."""
    if args.json:
        emit_json(body, config=config)
    elif text is not None:
        text()
    return 0


def finish(args, body: dict, *, sensor=None, out=None, plot=None, text=None) -> int:
    """The end of a run that produced data: :func:`conclude` of ``body`` with ``out``,
    ``plot`` and the configuration of ``sensor``; then the files written named on
    stderr. Returns the exit status, 0."""
    conclude(args, dict(body, out=out, plot=plot), text=text,
           config=None if sensor is None else config_dict(args, sensor))
    wrote(out, plot)
    return 0


def wrote(*paths) -> None:
    """``wrote PATH`` on stderr for each output written (None: not asked for)."""
    for p in paths:
        if p is not None:
            note(f"wrote {p}")
