"""Conventions every figure module shares.

A figure of this package is meant to be read without the code next to it.
The rules, which the helpers below implement:

* **Labels** name the physical quantity, its symbol and its unit in
  brackets: ``"tip force $f$ [nN]"``, ``"time $t$ [ms]"``. Never a variable
  name (``tip_deflection``); a dimensionless quantity reads ``[-]`` or
  ``[%]``. :func:`axis_label` writes them, :data:`SIGNALS` holds the names
  and symbols of the signals the result objects carry.
* **Units** are SI with a prefix chosen from the data (:func:`si_scale`),
  so that the numbers on an axis lie between about 0.1 and 1000. Time uses
  one unit per figure, chosen from the record length (:func:`time_scale`).
* **Colours** come from the Okabe-Ito palette (:data:`PALETTE`), which
  stays distinct for the common colour-vision deficiencies; black is kept
  for the reference (exact model, true or desired signal). Series that may
  overlap also differ in line style and marker (:func:`series_style`), so a
  figure survives greyscale printing.
* **Legends** sit outside the data: :func:`legend_outside` puts them to the
  right of an axes or below the figure, in the space constrained layout
  leaves for them.
* **The model** behind every curve is stated in a caption-like title
  (:func:`set_caption`, :func:`describe_model`): DPM-n with its form, the
  LPM, or the exact PDE with its loss factor.
* **Saving** picks the format from the file suffix and refuses one the
  canvas cannot write (:func:`save_figure`).

Figures are made with :func:`subplots` (constrained layout, the palette as
the colour cycle) and drawn only from computed results: the figure
functions compute nothing of the physics.
"""

from __future__ import annotations

import math
import os
import re
from pathlib import Path

import numpy as np

from ..errors import OutputError

__all__ = ["PALETTE", "COLORS", "REFERENCE", "SIGNALS", "axis_label", "describe_model",
           "figure_suffixes", "format_value", "legend_outside", "save_figure",
           "pyplot", "series_style", "set_caption", "si_scale", "signal_label",
           "subplots", "time_scale"]


def pyplot():
    """``matplotlib.pyplot``, imported on first use with the non-interactive
    Agg backend unless a backend was already chosen (matplotlib is optional
    for the core)."""
    import matplotlib
    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    return plt


# -- palette ---------------------------------------------------------------------
#: The Okabe-Ito palette (Okabe and Ito, "Color Universal Design", 2008; Wong,
#: Nature Methods 8, 441, 2011), name -> hex colour.
PALETTE = {
    "black": "#000000",
    "blue": "#0072B2",
    "orange": "#E69F00",
    "bluish green": "#009E73",
    "vermillion": "#D55E00",
    "reddish purple": "#CC79A7",
    "sky blue": "#56B4E9",
    "yellow": "#F0E442",
}

#: The colour cycle of a figure: the palette without black (kept for the
#: reference line) and with yellow, the faintest on white, last.
COLORS = tuple(PALETTE[k] for k in ("blue", "orange", "bluish green", "vermillion",
                                    "reddish purple", "sky blue", "yellow"))

#: Style of the reference curve of a figure (exact model, true signal).
REFERENCE = {"color": PALETTE["black"], "lw": 1.8, "ls": "-"}

_LINESTYLES = ("-", "--", "-.", ":", (0, (5, 1, 1, 1, 1, 1)), (0, (1, 1)), (0, (8, 2)))
_MARKERS = ("o", "s", "^", "v", "D", "P", "X")


def series_style(i: int, *, markers: bool = False, markevery=None) -> dict:
    """Keyword arguments of ``Axes.plot`` for the ``i``-th series of a figure.

    Colour, line style and (with ``markers``) marker all change with ``i``,
    so series that lie on top of each other can still be told apart.

    Parameters
    ----------
    i : int
        Index of the series, from 0.
    markers : bool
        Add the series' marker, every ``markevery`` points.
    markevery : int, float or None
        Passed to matplotlib; default 0.1 (ten markers along the line).

    Returns
    -------
    dict
        ``color``, ``ls`` and, with ``markers``, ``marker``, ``markevery``,
        ``ms`` and ``mfc``.
    """
    kw = {"color": COLORS[i % len(COLORS)], "ls": _LINESTYLES[i % len(_LINESTYLES)]}
    if markers:
        kw.update(marker=_MARKERS[i % len(_MARKERS)],
                  markevery=0.1 if markevery is None else markevery, ms=5, mfc="none")
    return kw


# -- units -----------------------------------------------------------------------
_PREFIXES = {-15: "f", -12: "p", -9: "n", -6: "\u00b5", -3: "m", 0: "", 3: "k", 6: "M",
             9: "G"}
# units a prefix may be put on, as written in the package (SI, ASCII)
_PREFIXABLE = {"m", "s", "N", "V", "Hz", "W", "Pa", "A", "J", "g", "ohm", "rad/s"}
_PRETTY = {"m/s^2": "m/s\u00b2", "kg/m^3": "kg/m\u00b3", "V^2/Hz": "V\u00b2/Hz",
           "ohm": "\u03a9", "ohm/sq": "\u03a9/sq", "N s/m": "N s/m", "deg": "\u00b0",
           "1/Pa": "Pa\u207b\u00b9", "m^2": "m\u00b2", "N m^2": "N m\u00b2",
           "V s^2/m": "V s\u00b2/m", "s^2": "s\u00b2"}
_ROOT_HZ = "/sqrt(Hz)"
# compound units prefixed on their leading newton (mN/m, uN s/m)
_LEADING = {"N/m", "N s/m"}


def _pretty(unit: str) -> str:
    if unit.endswith(_ROOT_HZ):
        return _pretty(unit[: -len(_ROOT_HZ)]) + "/\u221aHz"
    return _PRETTY.get(unit, unit)


def si_scale(values, unit: str, *, exponent: int | None = None,
             log: bool = False) -> tuple[float, str]:
    """Display factor and prefixed unit for values given in the SI ``unit``.

    The prefix (f .. G, in steps of 10^3) is the one that puts the largest
    finite magnitude of ``values`` between 1 and 1000. Mass in kg is shown
    in gram multiples (ng, pg). A unit that takes no prefix (``"V/N"``,
    ``"m/s^2"``, ``""``) is returned with the factor 1, in its printed form
    (``"m/s²"``). A density per root hertz (``"V/sqrt(Hz)"``) is prefixed on
    its numerator (``"nV/√Hz"``).

    Parameters
    ----------
    values : array_like
        Values in SI units.
    unit : str
        Their SI unit, as the package writes it (``"N"``, ``"m"``,
        ``"V/sqrt(Hz)"``, ...).
    exponent : int, optional
        Force this power of ten (a multiple of 3) instead of choosing one.
    log : bool
        The values go on a logarithmic axis: choose the prefix from the
        geometric middle of their positive range instead of the largest
        (1 kHz to 1 MHz reads in kHz, not from 0.001 MHz).

    Returns
    -------
    factor : float
        Multiply the SI values by it for display.
    shown : str
        The unit to print, e.g. ``"nN"``.

    Examples
    --------
    >>> si_scale([0.0, 2.5e-9], "m")
    (1000000000.0, 'nm')
    >>> si_scale([1183.1], "V/N")
    (1.0, 'V/N')
    """
    base, suffix, extra = unit, "", 0
    if unit.endswith(_ROOT_HZ):
        base, suffix = unit[: -len(_ROOT_HZ)], "/\u221aHz"
    if base == "kg":
        base, extra = "g", 3
    if base in _LEADING:
        base, suffix = "N", base[1:] + suffix
    if base not in _PREFIXABLE:
        return 1.0, _pretty(unit)
    if exponent is None:
        v = np.abs(np.asarray(values, dtype=float).ravel())
        v = v[np.isfinite(v) & (v > 0)]
        if not v.size:
            peak = 1.0
        elif log:
            peak = math.sqrt(float(v.min()) * float(v.max())) * 10.0 ** extra
        else:
            peak = float(v.max()) * 10.0 ** extra
        exponent = int(math.floor(math.log10(peak) / 3.0)) * 3
        exponent = min(max(exponent, min(_PREFIXES)), max(_PREFIXES))
    if exponent not in _PREFIXES:
        raise ValueError(f"exponent {exponent} is not a multiple of 3 between -15 and 9")
    factor = 10.0 ** (extra - exponent)
    shown = _PREFIXES[exponent] + _pretty(base) + suffix
    return factor, shown


def time_scale(t) -> tuple[float, str]:
    """Display factor and unit of time for a record ``t`` [s].

    One unit for the whole figure, chosen from the record length
    ``t[-1] - t[0]`` so that it reads between 1 and 1000 units (2 ms of
    record in ms, 300 us in us).

    Examples
    --------
    >>> time_scale([0.0, 2e-3])
    (1000.0, 'ms')
    """
    t = np.asarray(t, dtype=float).ravel()
    span = float(np.nanmax(t) - np.nanmin(t)) if t.size > 1 else 0.0
    return si_scale([span if span > 0 else 1.0], "s")


def axis_label(quantity: str, symbol: str | None = None, unit: str = "-") -> str:
    """``"tip force $f$ [nN]"``: quantity, symbol in math text, unit in brackets.

    Parameters
    ----------
    quantity : str
        Name of the physical quantity, in words.
    symbol : str, optional
        Its symbol, in matplotlib math text without the dollars (``"w_L"``,
        ``r"\\hat f"``).
    unit : str
        Unit as displayed (after :func:`si_scale`); ``"-"`` for a
        dimensionless quantity. An empty unit is written ``[-]``.

    Examples
    --------
    >>> axis_label("tip force", "f", "nN")
    'tip force $f$ [nN]'
    """
    sym = f" ${symbol}$" if symbol else ""
    return f"{quantity}{sym} [{unit or '-'}]"


#: Signals of the result objects: name -> (quantity, symbol, SI unit).
SIGNALS = {
    "time": ("time", "t", "s"),
    "voltage": ("bridge output", "V_o", "V"),
    "voltage_measured": ("measured bridge output", r"\tilde V_o", "V"),
    "tip_deflection": ("tip deflection", "w_L", "m"),
    "force": ("tip force", "f", "N"),
    "force_rate": ("tip force rate", r"\dot f", "N/s"),
    "force_acceleration": ("second derivative of the tip force", r"\ddot f", "N/s^2"),
    "base_acceleration": ("base acceleration", r"\ddot S", "m/s^2"),
    "base_position": ("base position", "S", "m"),
    "desired_force": ("desired force", "f_d", "N"),
    "true_force": ("true force", "f", "N"),
    "estimated_force": ("estimated force", r"\hat f", "N"),
    "force_std": ("standard deviation of the estimate", r"\sigma_{\hat f}", "N"),
    "stage_command": ("stage command", "u", "V"),
    "indentation": ("indentation", "d", "m"),
    "hysteresis": ("hysteresis state", r"\chi", "m"),
}


def signal_label(name: str, shown_unit: str) -> str:
    """Axis label of a named signal (:data:`SIGNALS`), or of a field point
    ``"w@X"`` (deflection at x = X m), with its displayed unit."""
    if name.startswith("w@"):
        x = float(name[2:])
        f, u = si_scale([x], "m")
        return axis_label(f"deflection at $x$ = {x * f:.4g} {u}", "w", shown_unit)
    if name not in SIGNALS:
        return axis_label(name.replace("_", " "), None, shown_unit)
    quantity, symbol, _ = SIGNALS[name]
    return axis_label(quantity, symbol, shown_unit)


def format_value(value: float, unit: str, *, uncertainty: float | None = None,
                 digits: int = 4) -> str:
    """``"5.0030 ± 0.0016 N/m"``: a value (and its 1-sigma) with a prefixed unit.

    The prefix is chosen from ``value`` as in :func:`si_scale`. Without an
    uncertainty the value has ``digits`` significant digits; with one, the
    uncertainty has two and the value is given to the same decimal place.

    Examples
    --------
    >>> format_value(1.996e-4, "N s/m")
    '199.6 µN s/m'
    >>> format_value(2.5e6, "Pa", uncertainty=1.2e4)
    '2.500 ± 0.012 MPa'
    """
    f, shown = si_scale([value], unit)
    v = value * f
    if uncertainty is None or not math.isfinite(uncertainty) or uncertainty <= 0:
        text = f"{v:.{digits}g}"
    else:
        u = uncertainty * f
        decimals = max(0, 1 - int(math.floor(math.log10(u))))
        text = f"{v:.{decimals}f} \u00b1 {u:.{decimals}f}"
    return f"{text} {shown}".rstrip()


# -- models ----------------------------------------------------------------------
_DPM = re.compile(r"^DPM-(\d+)")


def describe_model(name: str, *, form: str | None = None,
                   loss_factor: float | None = None) -> str:
    """What a model name of the package stands for, for a caption.

    Parameters
    ----------
    name : str
        ``"DPM-4"`` (classical form), ``"DPM-4-sc"``, ``"DPM-4
        static-correction"`` or ``"DPM-4 (static corr.)"`` (static-correction
        form), ``"LPM"`` or ``"exact"``.
    form : str, optional
        ``"classical"`` or ``"static-correction"``, when ``name`` does not
        say it.
    loss_factor : float, optional
        Hysteretic loss factor eta of the exact model (docs/theory.md
        section 9.2).

    Examples
    --------
    >>> describe_model("DPM-4-sc")
    'DPM-4, static-correction form'
    >>> describe_model("exact", loss_factor=1 / 160)
    'exact PDE, hysteretic damping, loss factor η = 0.00625'
    """
    head = name.split()[0] if name.split() else name
    m = _DPM.match(name)
    if m:
        if form is None:
            low = name.lower()
            static = "static" in low or head.endswith("-sc")
            form = "static-correction" if static else "classical"
        return f"DPM-{m.group(1)}, {form} form"
    if head.upper() == "LPM":
        return "LPM (lumped, one degree of freedom)"
    if head.lower() in ("exact", "exact pde"):
        if loss_factor is None:
            return "exact PDE"
        if loss_factor == 0:
            return "exact PDE, undamped"
        return f"exact PDE, hysteretic damping, loss factor \u03b7 = {loss_factor:.3g}"
    return name


def _wrap(line: str, width: int) -> list[str]:
    """Wrap a caption line, breaking after commas and semicolons where it
    can, never inside $...$ math; a clause longer than ``width`` is broken
    at its spaces."""
    import textwrap
    keep = "\x00"  # stands for a space inside $...$ math
    pieces = line.split("$")
    line = "$".join(p.replace(" ", keep) if i % 2 else p for i, p in enumerate(pieces))
    clauses = re.split(r"(?<=[,;]) ", line)
    out, current = [], ""
    for clause in clauses:
        trial = f"{current} {clause}" if current else clause
        if len(trial) <= width:
            current = trial
            continue
        if current:
            out.append(current)
        if len(clause) <= width:
            current = clause
        else:
            parts = textwrap.wrap(clause, width, break_on_hyphens=False,
                                  break_long_words=False)
            out.extend(parts[:-1])
            current = parts[-1] if parts else ""
    if current or not out:
        out.append(current)
    return [x.replace(keep, " ") for x in out]


def set_caption(fig, title: str, *, model: str | None = None, fontsize: float = 10.0) -> None:
    """A caption-like title over the whole figure.

    ``title`` says what is shown; ``model`` (second line on) the model
    behind the curves. Lines are wrapped to the figure's width (after a
    comma or semicolon where possible), so the caption never runs past its
    edges.
    """
    # an average glyph is about half the font size wide
    width = max(int(fig.get_figwidth() * 72.0 / (0.52 * fontsize)), 30)
    lines = []
    for part in [title] + ([model] if model else []):
        for line in part.split("\n"):
            lines.extend(_wrap(line, width))
    fig.suptitle("\n".join(lines), fontsize=fontsize)


def readable_log_ticks(axis) -> None:
    """Plain numbers (``4.5``, ``6``) on a log ``axis`` (``ax.yaxis``) that spans less
    than a decade, where matplotlib would label minor ticks ``4.5x10^0``."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter
    lo, hi = sorted(axis.get_view_interval())
    if not (lo > 0 and hi / lo < 10):
        return
    axis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 3.0, 5.0)))
    axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:.3g}"))
    axis.set_minor_formatter(NullFormatter())


def integer_ticks(axis) -> None:
    """Whole-number ticks only on ``axis`` (a count: modes, curves)."""
    from matplotlib.ticker import MaxNLocator
    axis.set_major_locator(MaxNLocator(integer=True))


# -- figures ---------------------------------------------------------------------
def subplots(nrows: int = 1, ncols: int = 1, *, figsize=(7.0, 4.5), **kw):
    """``pyplot.subplots`` with constrained layout and the palette as the
    colour cycle of every axes; returns ``(fig, axes)`` as pyplot does."""
    plt = pyplot()
    from cycler import cycler
    fig, axes = plt.subplots(nrows, ncols, figsize=figsize, layout="constrained", **kw)
    for ax in np.atleast_1d(axes).ravel():
        ax.set_prop_cycle(cycler(color=COLORS))
        ax.grid(alpha=0.3, which="major")
    return fig, axes


def legend_outside(target, *, where: str = "right", ncols: int | None = None,
                   handles=None, labels=None, **kw):
    """A legend outside the data.

    Parameters
    ----------
    target : Axes or Figure
        An axes: the legend goes to its right (``where="right"``). A figure
        (made with constrained layout): below all axes (``"bottom"``) or to
        their right (``"right"``).
    where : {"right", "bottom"}
    ncols : int, optional
        Columns of the legend (default 1 on the right, up to 4 below).
    handles, labels : list, optional
        Passed on; by default those of the axes, or of every axes of the
        figure without repeats.

    Returns
    -------
    matplotlib.legend.Legend
    """
    from matplotlib.figure import Figure
    kw.setdefault("fontsize", 8)
    kw.setdefault("frameon", False)
    if isinstance(target, Figure):
        if handles is None:
            handles, labels, seen = [], [], set()
            for ax in target.axes:
                for h, lb in zip(*ax.get_legend_handles_labels()):
                    if lb not in seen and not lb.startswith("_"):
                        seen.add(lb)
                        handles.append(h)
                        labels.append(lb)
        if where == "bottom":
            n = ncols or min(4, max(1, len(handles)))
            return target.legend(handles, labels, loc="outside lower center", ncols=n, **kw)
        return target.legend(handles, labels, loc="outside right upper", ncols=ncols or 1,
                             **kw)
    if handles is None:
        handles, labels = target.get_legend_handles_labels()
    if where == "bottom":
        return target.legend(handles, labels, loc="upper center",
                             bbox_to_anchor=(0.5, -0.18), ncols=ncols or 3, **kw)
    return target.legend(handles, labels, loc="upper left", bbox_to_anchor=(1.01, 1.0),
                         borderaxespad=0.0, ncols=ncols or 1, **kw)


def figure_suffixes() -> tuple[str, ...]:
    """File suffixes :func:`save_figure` accepts (``".png"``, ``".pdf"``, ...),
    as the installed matplotlib canvas reports them."""
    from matplotlib.backend_bases import FigureCanvasBase
    return tuple(sorted(f".{k}" for k in FigureCanvasBase.get_supported_filetypes()))


def save_figure(fig, path, *, dpi: int = 200, close: bool = True) -> None:
    """Save ``fig`` atomically in the format its suffix names, and close it.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    path : str or os.PathLike
        Target file; the suffix (``.png``, ``.pdf``, ``.svg``, ...) picks
        the format and must be one the figure's canvas writes
        (:func:`figure_suffixes`).
    dpi : int
        Resolution of raster formats [dots per inch].
    close : bool
        Close the figure afterwards (it is not shown anywhere).

    Raises
    ------
    OutputError
        The suffix is missing or names a format the canvas cannot write;
        nothing is written then.
    """
    from ..io import atomic_write
    plt = pyplot()
    p = Path(path)
    fmt = p.suffix.lstrip(".").lower()
    supported = fig.canvas.get_supported_filetypes()
    if fmt not in supported:
        found = f"suffix {p.suffix!r}" if fmt else "no suffix"
        raise OutputError(f"figure {str(path)!r} has {found}; the format comes from the "
                          f"suffix, one of {', '.join('.' + k for k in sorted(supported))}")
    with atomic_write(path, "wb") as fh:
        fig.savefig(fh, format=fmt, dpi=dpi)
    if close:
        plt.close(fig)
    os.utime(path)
