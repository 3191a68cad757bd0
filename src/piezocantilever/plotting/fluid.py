"""Figures of the beam in its medium (docs/theory.md section 16): responses in
vacuum, air and water, a force step estimated with two designs, and the
self-heating profiles."""

from __future__ import annotations

import numpy as np

from ._base import legend_outside, series_style, si_scale, subplots, time_scale

__all__ = ["plot_fluid_responses", "plot_fluid_step", "plot_self_heating", "plot_fluid_modes"]


def plot_fluid_modes(fm):
    """Vacuum and fluid resonances and Q of a
    :class:`~piezocantilever.beam.fluid.FluidModes`."""
    fig, (a, b) = subplots(2, 1, sharex=True)
    n = np.arange(1, fm.n_modes + 1)
    a.semilogy(n, fm.frequency_hz, "o-", label="vacuum")
    a.semilogy(n, fm.fluid_frequency_hz, "s-", label="fluid")
    a.set_ylabel("resonance [Hz]")
    b.semilogy(n, fm.quality_factor, "s-")
    b.set_ylabel("Q [-]")
    b.set_xlabel("mode")
    legend_outside(a)
    return fig


def plot_fluid_responses(freq_hz, responses: dict, *, unit: str = "V/N"):
    """Magnitude and phase of each labelled response (label -> complex array, (n_freq,))."""
    fig, (a, b) = subplots(2, 1, sharex=True, figsize=(7.5, 6.5))
    freq_hz = np.asarray(freq_hz)
    fq, fu = si_scale(freq_hz, "Hz", log=True)
    for i, (label, g) in enumerate(responses.items()):
        style = series_style(i)
        a.loglog(freq_hz * fq, np.abs(g), label=label, **style)
        b.semilogx(freq_hz * fq, np.degrees(np.unwrap(np.angle(g))), **style)
    a.set_ylabel(f"|G| [{unit}]")
    b.set_ylabel("phase [deg]")
    b.set_xlabel(f"frequency [{fu}]")
    legend_outside(a)
    return fig


def plot_fluid_step(t, force, estimates: dict):
    """A force step and its estimates (label -> (n_time,) array) [N]."""
    fig, ax = subplots()
    ts, tu = time_scale(t)
    ax.plot(t * ts, force * 1e9, color="k", lw=2, label="applied")
    for i, (label, fh) in enumerate(estimates.items()):
        ax.plot(t * ts, fh * 1e9, label=label, **series_style(i))
    ax.set_xlabel(f"time [{tu}]")
    ax.set_ylabel("force [nN]")
    legend_outside(ax)
    return fig


def plot_self_heating(profiles: dict):
    """Temperature rise along the beam: label -> a
    :class:`~piezocantilever.readout.thermal.SelfHeating`."""
    fig, ax = subplots()
    for i, (label, r) in enumerate(profiles.items()):
        ax.plot(r.x * 1e6, r.rise, label=label, **series_style(i))
    ax.set_xlabel("x [um]")
    ax.set_ylabel("temperature rise [K]")
    legend_outside(ax)
    return fig
