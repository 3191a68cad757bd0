"""The conventions every figure module shares (docs/conventions.md): the
Okabe-Ito palette with black for the reference, series told apart by line
style and marker, legends outside the data, shared panel styles, and saving
by suffix. Labels, units and captions are written by
:mod:`piezocantilever.plotting._labels` (re-exported here).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..errors import OutputError
from ._labels import (SIGNALS, axis_label, describe_model, format_value,  # noqa: F401
                      set_caption, si_scale, signal_label, time_scale)


def pyplot():
    """``matplotlib.pyplot``, imported on first use with the non-interactive
    Agg backend unless a backend was already chosen (matplotlib is optional
    for the core)."""
    import matplotlib
    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    return plt


#: The Okabe-Ito palette (Okabe and Ito, "Color Universal Design", 2008; Wong,
#: Nature Methods 8, 441, 2011), name -> hex colour.
PALETTE = {"black": "#000000", "blue": "#0072B2", "orange": "#E69F00",
           "bluish green": "#009E73", "vermillion": "#D55E00", "reddish purple": "#CC79A7",
           "sky blue": "#56B4E9", "yellow": "#F0E442"}

#: The colour cycle of a figure: the palette without black (kept for the
#: reference line) and with yellow, the faintest on white, last.
COLORS = tuple(PALETTE[k] for k in ("blue", "orange", "bluish green", "vermillion",
                                    "reddish purple", "sky blue", "yellow"))

#: Style of the reference curve of a figure (exact model, true signal), and of
#: a reference drawn dashed over other curves (desired or true force, median).
REFERENCE = {"color": PALETTE["black"], "lw": 1.8, "ls": "-"}
DASHED = dict(REFERENCE, lw=1.2, ls="--")

#: The segments of a force curve and the index of their colour in :data:`COLORS`.
SEGMENTS = (("approach", 0), ("dwell", 5), ("retract", 1))

_LINESTYLES = ("-", "--", "-.", ":", (0, (5, 1, 1, 1, 1, 1)), (0, (1, 1)), (0, (8, 2)))
_MARKERS = ("o", "s", "^", "v", "D", "P", "X")


def series_style(i: int, *, markers: bool = False, markevery=None) -> dict:
    """``Axes.plot`` keywords of the ``i``-th series: colour, line style and
    (with ``markers``) a marker every ``markevery`` points (default 0.1, ten
    along the line) all change with ``i``, so overlapping series stay apart."""
    kw = {"color": COLORS[i % len(COLORS)], "ls": _LINESTYLES[i % len(_LINESTYLES)]}
    if markers:
        kw.update(marker=_MARKERS[i % len(_MARKERS)],
                  markevery=0.1 if markevery is None else markevery, ms=5, mfc="none")
    return kw


def readable_log_ticks(ax) -> None:
    """Plain numbers (``4.5``, ``6``) on each log axis of ``ax`` that spans less
    than a decade, where matplotlib would label minor ticks ``4.5x10^0``."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter
    for axis in (ax.xaxis, ax.yaxis):
        lo, hi = sorted(axis.get_view_interval())
        if axis.get_scale() == "log" and lo > 0 and hi / lo < 10:
            axis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 3.0, 5.0)))
            axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:.3g}"))
            axis.set_minor_formatter(NullFormatter())


def integer_ticks(axis) -> None:
    """Whole-number ticks only on ``axis`` (a count: modes, curves)."""
    from matplotlib.ticker import MaxNLocator
    axis.set_major_locator(MaxNLocator(integer=True))


def scale_axis(ax, values, unit: str, quantity: str, symbol: str | None = None, *,
               axis: str = "y", log: bool = False) -> float:
    """Label ``ax``'s ``axis`` (``"x"`` or ``"y"``) ``"quantity $symbol$ [unit]"``,
    the SI ``unit`` prefixed from ``values`` (:func:`si_scale`); returns the
    factor that puts SI values in that unit."""
    factor, shown = si_scale(values, unit, log=log)
    getattr(ax, f"set_{axis}label")(axis_label(quantity, symbol, shown))
    return factor


def time_axis(ax, t) -> float:
    """Label ``ax``'s x axis ``"time $t$ [unit]"`` in the unit of the record
    ``t`` [s] (:func:`time_scale`); returns its factor."""
    factor, shown = time_scale(t)
    ax.set_xlabel(axis_label("time", "t", shown))
    return factor


def panel_title(ax, text: str) -> None:
    """The small left-aligned title of one panel: ``"(a) static gain"``."""
    ax.set_title(text, fontsize=9, loc="left")


def zero_line(ax) -> None:
    """The thin black line at zero of an error or residual panel."""
    ax.axhline(0.0, **dict(REFERENCE, lw=0.8))


def subplots(nrows: int = 1, ncols: int = 1, *, figsize=(7.0, 4.5), grid: str = "major",
             **kw):
    """``pyplot.subplots`` with constrained layout, the palette as the colour
    cycle of every axes and its ``grid``: ``"major"`` lines, ``"both"`` (log
    axes) or ``"y"`` (bar charts: rows only); returns ``(fig, axes)`` as
    pyplot does."""
    plt = pyplot()
    from cycler import cycler
    fig, axes = plt.subplots(nrows, ncols, figsize=figsize, layout="constrained", **kw)
    for ax in np.atleast_1d(axes).ravel():
        ax.set_prop_cycle(cycler(color=COLORS))
        ax.grid(alpha=0.3, which="major" if grid == "major" else "both",
                axis="y" if grid == "y" else "both")
    return fig, axes


def legend_outside(target, *, ncols: int | None = None, handles=None, labels=None, **kw):
    """A legend outside the data: to the right of an axes, or below all axes of
    a figure made with constrained layout.

    ``ncols`` defaults to 1 on the right and up to 4 below; ``handles`` and
    ``labels`` to those of the axes, or of every axes of the figure without
    repeats. Returns the Legend.
    """
    from matplotlib.figure import Figure
    kw = {"fontsize": 8, "frameon": False, **kw}
    if not isinstance(target, Figure):
        if handles is None:
            handles, labels = target.get_legend_handles_labels()
        return target.legend(handles, labels, loc="upper left", bbox_to_anchor=(1.01, 1.0),
                             borderaxespad=0.0, ncols=ncols or 1, **kw)
    if handles is None:
        found = {}
        for ax in target.axes:
            for h, lb in zip(*ax.get_legend_handles_labels()):
                if not lb.startswith("_"):
                    found.setdefault(lb, h)
        handles, labels = list(found.values()), list(found)
    return target.legend(handles, labels, loc="outside lower center",
                         ncols=ncols or min(4, max(1, len(handles))), **kw)


def figure_suffixes() -> tuple[str, ...]:
    """File suffixes :func:`save_figure` accepts (``".png"``, ``".pdf"``, ...),
    as the installed matplotlib canvas reports them."""
    from matplotlib.backend_bases import FigureCanvasBase
    return tuple(sorted(f".{k}" for k in FigureCanvasBase.get_supported_filetypes()))


def save_figure(fig, path, *, dpi: int = 200) -> None:
    """Save ``fig`` atomically in the format its file suffix names (one of
    :func:`figure_suffixes`), at ``dpi`` for raster formats, and close it.

    Raises
    ------
    OutputError
        The suffix is missing or names a format the canvas cannot write;
        nothing is written then.
    """
    from ..io import atomic_write
    p = Path(path)
    fmt = p.suffix.lstrip(".").lower()
    supported = fig.canvas.get_supported_filetypes()
    if fmt not in supported:
        found = f"suffix {p.suffix!r}" if fmt else "no suffix"
        raise OutputError(f"figure {str(path)!r} has {found}; the format comes from the "
                          f"suffix, one of {', '.join('.' + k for k in sorted(supported))}")
    with atomic_write(path, "wb") as fh:
        fig.savefig(fh, format=fmt, dpi=dpi)
    pyplot().close(fig)
    os.utime(path)
