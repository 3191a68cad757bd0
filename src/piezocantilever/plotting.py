"""Figures. The core never imports this module; it imports the core.

Every function takes computed results and returns a matplotlib Figure; it
computes nothing of its own.
"""

from __future__ import annotations

import numpy as np

__all__ = ["plot_simulation", "save_figure"]

_SCALE = {"V": (1e3, "mV"), "m": (1e9, "nm"), "N": (1e9, "nN"), "m/s^2": (1.0, "m/s^2")}


def _pyplot():
    import matplotlib
    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    return plt


def plot_simulation(result, *, outputs=None, ax=None):
    """Outputs of a :class:`~piezocantilever.models.simulate.SimulationResult`
    against time, one panel per signal, in display units (mV, nm, nN, us)."""
    plt = _pyplot()
    names = list(outputs or result.output_names[:2]) + ["force"]
    names = [n for n in names if n in result.output_names or n in result.input_names]
    if ax is None:
        fig, axes = plt.subplots(len(names), 1, sharex=True, figsize=(7, 2.2 * len(names)))
        axes = np.atleast_1d(axes)
    else:
        axes, fig = np.atleast_1d(ax), np.atleast_1d(ax)[0].figure
    units = dict(zip(result.output_names, result.output_units or ())) | dict(
        zip(result.input_names, result.input_units or ()))
    for a, n in zip(axes, names):
        scale, label = _SCALE.get(units.get(n, ""), (1.0, units.get(n, "")))
        a.plot(result.t * 1e6, result[n] * scale, lw=1)
        a.set_ylabel(f"{n} [{label}]")
        a.grid(alpha=0.3)
    axes[-1].set_xlabel("time [us]")
    axes[0].set_title(result.model_name)
    fig.tight_layout()
    return fig


def save_figure(fig, path) -> None:
    """Save ``fig`` atomically (PNG, PDF or SVG by the suffix) and close it."""
    import os
    from pathlib import Path

    from .io import atomic_write
    plt = _pyplot()
    fmt = Path(path).suffix.lstrip(".") or "png"
    with atomic_write(path, "wb") as fh:
        fig.savefig(fh, format=fmt, dpi=130)
    plt.close(fig)
    os.utime(path)
