"""Figures of the grid sweeps of :mod:`piezocantilever.design.sweep`
(conventions: :mod:`._base`)."""

from __future__ import annotations

import re

import numpy as np

from ._base import axis_label, series_style, set_caption, si_scale, subplots

__all__ = ["plot_sweep", "SWEEP_LABELS"]

#: Sweep parameters and quantities: name -> (quantity in words, symbol).
SWEEP_LABELS = {
    "length": ("beam length", "L"),
    "width": ("beam width", "b"),
    "thickness": ("beam thickness", "h"),
    "tip_mass": ("tip mass", "m_t"),
    "start": ("resistor start", "L_1"),
    "end": ("resistor end", "L_2"),
    "offset": ("resistor offset from the neutral axis", "z"),
    "youngs_modulus": ("Young's modulus", "E"),
    "density": ("density", r"\rho"),
    "poisson_ratio": ("Poisson ratio", r"\nu"),
    "bias": ("bridge bias", "V_b"),
    "gain": ("amplifier gain", "G_a"),
    "stiffness": ("tip stiffness", "k"),
    "sensitivity": ("static sensitivity", "V_o/f"),
    "rhp_zero": ("right-half-plane zero of force to voltage", "z_1"),
    "rhp_zero_ratio": ("right-half-plane zero over first mode", r"z_1/\omega_1"),
    "tip_mass_ratio": ("tip-mass ratio", r"\mu"),
}

# per-mode columns: pattern -> (quantity in words, symbol), {} the mode number
_MODAL = ((r"f(\d+)_hz", "natural frequency of mode {}", "f_{{{}}}"),
          (r"fluid_f(\d+)_hz", "resonance of mode {} in the fluid", "f_{{R,{}}}"),
          (r"quality_factor_(\d+)", "quality factor of mode {}", "Q_{{{}}}"))


def _describe(name: str) -> tuple[str, str | None]:
    if name in SWEEP_LABELS:
        return SWEEP_LABELS[name]
    for pattern, words, symbol in _MODAL:
        if m := re.fullmatch(pattern, name):
            return words.format(m[1]), symbol.format(m[1])
    return name.replace("_", " "), None


def _label(name: str, values, unit: str) -> tuple[float, str]:
    factor, shown = si_scale(values, unit)
    quantity, symbol = _describe(name)
    return factor, axis_label(quantity, symbol, shown or "-")


def plot_sweep(result, quantity: str):
    """A heat map of ``quantity`` (a name of ``result.quantity_names()``) over
    the two-parameter grid of a :class:`~piezocantilever.design.sweep.SweepResult`,
    or a line over a one-parameter sweep; viridis (perceptually uniform,
    colour-blind safe), designs the model rejects (NaN) left blank."""
    units, names = result.column_units(), list(result.axes)
    q = result.quantity(quantity)
    qf, qlabel = _label(quantity, q, units.get(quantity, ""))
    fig, ax = subplots(figsize=(6.8, 4.9))
    scaled = [(result.axes[n], *_label(n, result.axes[n], units[n])) for n in names]
    if len(names) == 1:
        (x, xf, xlabel), = scaled
        ax.plot(x * xf, q * qf, lw=1.5, **series_style(0))
        ax.set_xlabel(xlabel)
        ax.set_ylabel(qlabel)
    else:
        (a, af, alabel), (b, bf, blabel) = scaled
        z = result.grid(quantity) * qf  # (len(a), len(b))
        mesh = ax.pcolormesh(b * bf, a * af, np.ma.masked_invalid(z), shading="auto",
                             cmap="viridis")
        fig.colorbar(mesh, ax=ax, label=qlabel)
        ax.set_xlabel(blabel)
        ax.set_ylabel(alabel)
        ax.grid(False)
    model = "exact Euler-Bernoulli beam with tip mass: static gain and eigenvalues " \
        "(infinite modes)" + ("" if result.fluid_frequencies_hz is None else
                              "; in the fluid, Sader's resonance and Q of each mode")
    set_caption(fig, f"{_describe(quantity)[0].capitalize()} over {result.n_designs} designs",
                model=model)
    return fig
