"""Figures of the beam modes and of the DPM's modal coefficients."""

from __future__ import annotations

import numpy as np

from ._base import subplots

__all__ = ["plot_mode_shapes", "plot_modal_contributions"]


def plot_mode_shapes(x, shapes, frequencies_hz):
    """Mode shapes phi_i(x) [1/sqrt(kg)], shape (n_modes, n_x), at the positions
    ``x`` [m], each scaled to a unit tip value and labelled with its frequency."""
    fig, ax = subplots(figsize=(7, 4))
    for phi, f in zip(shapes, frequencies_hz):
        ax.plot(x * 1e6, phi / phi[-1], lw=1.2, label=f"{f / 1e3:.4g} kHz")
    ax.axhline(0, color="0.7", lw=0.8)
    ax.set_xlabel("position x [um]")
    ax.set_ylabel("phi_i(x) / phi_i(L)")
    ax.legend(fontsize=8)
    return fig


def plot_modal_contributions(static_share, frequencies_hz):
    """Each mode's share of the static sensitivity, C_pz a_i psi_i / (C_pz D2),
    against its frequency: how fast the modal sum converges."""
    fig, ax = subplots(figsize=(7, 4), grid="both")
    ax.semilogy(np.arange(1, len(static_share) + 1), np.abs(static_share), "o-", ms=3)
    ax.set_xlabel("mode i")
    ax.set_ylabel("|share of the static V/N|")
    return fig
