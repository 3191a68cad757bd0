"""Figures of the readout noise (docs/theory.md section 11,
:mod:`piezocantilever.readout.noise`): the noise budget, the integrated
noise of each source, the minimum detectable force against the bandwidth
and the bias trade-off (conventions: :mod:`._base`)."""

from __future__ import annotations

import numpy as np

from ._base import (COLORS, REFERENCE, axis_label, describe_model, format_value,
                    legend_outside, readable_log_ticks, scale_axis, series_style, set_caption,
                    subplots)

__all__ = ["plot_noise_budget", "plot_resolution", "plot_mdf_bandwidth", "plot_bias_tradeoff"]

_NAMES = {"johnson": "Johnson", "hooge": "Hooge 1/f", "amplifier": "amplifier",
          "thermomechanical": "thermomechanical", "base_sensor": "base sensor"}


def _referred(n_modes) -> str:
    """The model through which the noise is referred to the tip force."""
    return "noise referred to the tip force through " + (
        "the DPM's $G_f$" if n_modes is None else
        f"$G_f$ of the {describe_model(f'DPM-{n_modes}', form='static-correction')}")


def _band(band) -> str:
    return f"{format_value(band[0], 'Hz')} to {format_value(band[1], 'Hz')}"


def plot_noise_budget(budget, *, ax=None, title: str | None = None):
    """Amplitude density of each noise source (sources zero everywhere left
    out) and of the total (black) at the bridge output, and the force noise
    density, from a :class:`~piezocantilever.readout.noise.NoiseBudget`; two
    log-log panels sharing the frequency axis, or drawn into ``ax`` (two Axes).
    ``title`` is the caption's first line."""
    if ax is None:
        ax = subplots(2, 1, sharex=True, figsize=(7.5, 6.2))[1]
    axes = np.atleast_1d(ax)
    fig = axes[0].figure
    f = np.asarray(budget.freq, dtype=float)
    ff = scale_axis(axes[-1], f, "Hz", "frequency", "f", axis="x", log=True)
    vd = np.asarray(budget.voltage_density, dtype=float)
    vf = scale_axis(axes[0], vd, "V/sqrt(Hz)", "output noise density", r"\sqrt{S_V}", log=True)
    shown = [k for k, v in budget.sources.items() if np.any(np.asarray(v) > 0)]
    for i, k in enumerate(shown):
        axes[0].loglog(f * ff, np.sqrt(budget.sources[k]) * vf, lw=1.1, label=_NAMES[k],
                       **series_style(i))
    axes[0].loglog(f * ff, vd * vf, label="total", **REFERENCE)
    # a source far below the total (a base sensor at low frequency) would squeeze the
    # decades that matter: the axis starts at the lowest value drawn, at most four
    # decades under the total's minimum
    drawn = np.concatenate([np.sqrt(np.asarray(budget.sources[k], float)) for k in shown]
                           + [vd])
    lowest = max(float(np.min(drawn[drawn > 0])), float(np.min(vd[vd > 0])) * 1e-4)
    axes[0].set_ylim(bottom=lowest * vf / 1.5)
    legend_outside(axes[0])
    if len(axes) > 1:
        fd = np.asarray(budget.force_density, dtype=float)
        nf = scale_axis(axes[1], fd, "N/sqrt(Hz)", "force noise density",
                        r"\sqrt{S_V} / |G_f|", log=True)
        axes[1].loglog(f * ff, fd * nf, label=r"total, referred through $G_f$", **REFERENCE)
        legend_outside(axes[1])
        readable_log_ticks(axes[1])
    for a in axes:
        a.grid(alpha=0.3, which="both")
    model = _referred(getattr(budget, "n_modes", None))
    if getattr(budget, "temperature", None) is not None:
        model += f"; resistors and beam at {format_value(budget.temperature, 'K')}"
    bias, resistance = getattr(budget, "bias", None), getattr(budget, "resistance", None)
    if bias is not None and resistance is not None:
        model += (f"; bias $V_b$ = {format_value(bias, 'V')}, arm resistance "
                  f"R = {format_value(resistance, 'ohm')}")
    set_caption(fig, (title or "Noise budget at the bridge output")
                + f" over {_band((f.min(), f.max()))}", model=model)
    return fig


def plot_resolution(res):
    """Bar chart of each source's rms output voltage over the band and their
    total (black), each bar labelled with its value, and the minimum detectable
    forces in the caption, from a :class:`~piezocantilever.readout.noise.Resolution`."""
    names = list(res.rms)
    values = np.array([res.rms[k] for k in names] + [res.total_rms], dtype=float)
    fig, ax = subplots(figsize=(7.5, 4.2), grid="y")
    factor = scale_axis(ax, values, "V", "rms output noise over the band", r"V_\mathrm{rms}")
    colors = [COLORS[i % len(COLORS)] for i in range(len(names))] + [REFERENCE["color"]]
    ticks = [_NAMES.get(k, k.replace("_", " ")).replace("thermomechanical", "thermo-\nmechanical")
             for k in names] + ["total"]
    bars = ax.bar(ticks, values * factor, color=colors)
    ax.bar_label(bars, labels=[f"{v * factor:.3g}" for v in values], fontsize=8, padding=2)
    ax.margins(y=0.15)
    mdf = (f"minimum detectable force {format_value(res.mdf_dynamic, 'N')} through $G_f$, "
           f"{format_value(res.mdf_static, 'N')} through the static gain, "
           f"{format_value(res.mdf_lumped, 'N')} through the LPM's gain")
    set_caption(fig, f"Noise at the bridge output over {_band(res.band)}; {mdf}",
                model=_referred(getattr(res, "n_modes", None)))
    return fig


def plot_mdf_bandwidth(f_hi, curves, *, f_lo: float = 1.0, n_modes: int | None = None,
                       title: str | None = None):
    """Minimum detectable force over [``f_lo``, f_hi] [Hz] against the upper band
    edge ``f_hi`` (n,): ``curves`` maps a label to the force [N] at each edge,
    drawn in order, told apart by line style and marker. ``n_modes`` (the
    DPM the noise is referred through) and ``f_lo`` go into the caption."""
    f = np.asarray(f_hi, dtype=float)
    ys = {k: np.asarray(v, dtype=float) for k, v in curves.items()}
    fig, ax = subplots(figsize=(7.5, 4.4), grid="both")
    ff = scale_axis(ax, f, "Hz", "upper band edge", r"f_\mathrm{hi}", axis="x", log=True)
    mf = scale_axis(ax, np.concatenate(list(ys.values())), "N", "minimum detectable force",
                    r"f_\mathrm{min}", log=True)
    for i, (label, y) in enumerate(ys.items()):
        ax.loglog(f * ff, y * mf, lw=1.3, label=label, **series_style(i, markers=True))
    legend_outside(ax)
    set_caption(fig, title or f"Minimum detectable force over {format_value(f_lo, 'Hz')} to "
                "$f_\\mathrm{hi}$", model=_referred(n_modes) + "; the static and lumped "
                "figures divide the total rms noise by the exact static gain and by the LPM's")
    return fig


def plot_bias_tradeoff(tradeoff, *, band=None):
    """Force resolution (through the DPM and through the static gain) and the
    self-heating per arm V_b^2 / 4R against the bridge bias, from a
    :class:`~piezocantilever.readout.noise.BiasTradeoff`: two log-log axes
    sharing the bias axis, the legend below them; ``band`` [Hz] (default
    ``tradeoff.band``) labels the curves."""
    vb, mdf, power = (np.asarray(v, dtype=float) for v in (
        tradeoff.bias, tradeoff.mdf_dynamic, tradeoff.power_per_arm))
    band = tradeoff.band if band is None else band
    fig, ax = subplots(figsize=(7, 4.6), grid="both")
    ax2 = ax.twinx()
    mf = scale_axis(ax, mdf, "N", "minimum detectable force", r"f_\mathrm{min}", log=True)
    pf = scale_axis(ax2, power, "W", "self-heating per arm", "P", log=True)
    ax.loglog(vb, mdf * mf, lw=1.5, label="minimum detectable force" + (
        "" if band is None else f" over {_band(band)}") + ", through $G_f$", **series_style(0))
    ax.loglog(vb, np.asarray(tradeoff.mdf_static, dtype=float) * mf, lw=1.2,
              label="the same, through the static gain", **series_style(2))
    ax.set_xlabel(axis_label("bridge bias", "V_b", "V"))
    ax2.loglog(vb, power * pf, lw=1.5, label=r"self-heating per arm $V_b^2/(4R)$",
               **series_style(1))
    ax.yaxis.label.set_color(COLORS[0])
    ax2.yaxis.label.set_color(COLORS[1])
    (h1, l1), (h2, l2) = ax.get_legend_handles_labels(), ax2.get_legend_handles_labels()
    legend_outside(fig, ncols=2, handles=h1 + h2, labels=l1 + l2)
    set_caption(fig, "Bias trade-off: force resolution against self-heating",
                model="noise referred to the tip force through the DPM's $G_f$ "
                      "(docs/theory.md section 11.7)")
    return fig
