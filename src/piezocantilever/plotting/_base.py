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

The units, labels and captions are written by :mod:`piezocantilever.plotting._labels`
(importable from here); the palette, the styles, the layout and saving live
here. Figures are made with :func:`subplots` (constrained layout, the palette as
the colour cycle) and drawn only from computed results: the figure
functions compute nothing of the physics.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..errors import OutputError
from ._labels import (SIGNALS, axis_label, describe_model, format_value, set_caption,
                      si_scale, signal_label, time_scale)

__all__ = ["PALETTE", "COLORS", "REFERENCE", "SIGNALS", "axis_label", "describe_model",
           "figure_suffixes", "format_value", "integer_ticks", "legend_outside",
           "readable_log_ticks", "save_figure", "pyplot", "series_style", "set_caption",
           "si_scale", "signal_label", "subplots", "time_scale"]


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
