"""Figures of a design optimisation (:mod:`piezocantilever.design.optimize`)."""

from __future__ import annotations

from ._base import subplots

__all__ = ["plot_design"]


def plot_design(result):
    """The minimum detectable force of the nominal design, the DPM optimum and
    the lumped optimum (as the DPM finds it and as the lumped figure claims),
    from a :class:`~piezocantilever.design.optimize.DesignResult`."""
    fig, ax = subplots(figsize=(7, 3.8), grid="y")
    labels = ["nominal", "DPM optimum", "lumped optimum\n(DPM figure)",
              "lumped optimum\n(lumped claim)"]
    values = [result.nominal["mdf_dpm"], result.optimum["mdf_dpm"],
              result.lumped_optimum["mdf_dpm"], result.lumped_optimum["mdf_lumped"]]
    ax.bar(labels, [v * 1e12 for v in values], color=["0.6", "k", "tab:red", "tab:orange"])
    ax.set_ylabel("minimum detectable force [pN]")
    ax.set_title(f"{result.band[0]:g} Hz .. {result.band[1]:g} Hz")
    return fig
