"""Figures the commands draw that no result object draws itself."""

from __future__ import annotations

import numpy as np

__all__ = ["plot_mode_shapes", "plot_design"]


def plot_mode_shapes(ms):
    """The mass-normalised mode shapes phi_i(x) of a ModeSet, scaled to 1 at the tip."""
    from ..plotting import pyplot
    plt = pyplot()
    x = np.linspace(0.0, ms.length, 200)
    phi = ms.shape(x)
    fig, ax = plt.subplots(figsize=(7, 4))
    for i, (row, f) in enumerate(zip(phi, ms.frequencies_hz), start=1):
        ax.plot(x * 1e6, row / row[-1], label=f"mode {i}, {f / 1e3:.4g} kHz")
    ax.set_xlabel("x [um]")
    ax.set_ylabel("phi_i(x) / phi_i(L)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def plot_design(result, rows):
    """Nominal design, DPM optimum and lumped optimum, each relative to nominal."""
    from ..plotting import pyplot
    plt = pyplot()
    names = [k for k, _, _ in rows]
    fig, ax = plt.subplots(figsize=(8, 4))
    xs = np.arange(len(names))
    for j, (label, d) in enumerate((("DPM optimum", result.optimum),
                                    ("lumped optimum", result.lumped_optimum))):
        ratio = [d[k] / result.nominal[k] if result.nominal[k] else np.nan for k in names]
        ax.bar(xs + (j - 0.5) * 0.4, ratio, width=0.4, label=label)
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set_xticks(xs, names, rotation=30, ha="right")
    ax.set_ylabel("value / nominal")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, axis="y")
    fig.tight_layout()
    return fig
