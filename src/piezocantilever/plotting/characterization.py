"""Figures of sample characterization: one curve's fit, a batch's histogram
and map (docs/conventions.md: units in the axis labels, legends outside the
data, a caption naming the record, the model and the fitted values). Each
function takes computed results and returns a matplotlib Figure."""

from __future__ import annotations

import numpy as np

from ._base import (COLORS, DASHED, REFERENCE, SEGMENTS, axis_label, format_value,
                    integer_ticks, legend_outside, scale_axis, series_style, set_caption, si_scale,
                    subplots, zero_line)
from ._labels import LAWS, PARAMETERS, values_text

__all__ = ["plot_identification", "plot_batch_histogram", "plot_batch_map"]



def _segments(ax, c, force, scale, kind: str = "", **style) -> None:
    """The approach, dwell and retract of the record ``c`` in their colours."""
    for name, i in SEGMENTS:
        m = c["segment"] == name
        # a few points at a turnaround are no dwell: no legend entry for them
        if np.count_nonzero(m) >= max(5, 0.01 * m.size):
            ax.plot(c["indentation"][m] * scale[0], force[m] * scale[1], ".", alpha=0.35,
                    color=COLORS[i], label=f"{name} ({kind})" if kind else name, **style)


def plot_identification(ident):
    """Force against indentation with the fit, the baseline-corrected record
    (approach, dwell and retract in their colours), the contact point, the
    residuals, and the record as read with its baseline, of an
    :class:`piezocantilever.characterization.Identification`."""
    c = ident.curve
    # the record as read (third panel) exists only with the curve behind the fit
    fig, ax = subplots(3 if c else 2, 1, figsize=(7.5, 8.5 if c else 6.4),
                       gridspec_kw={"height_ratios": [3, 1, 1.4] if c else [3, 1]})
    # what the points are: a simulated probing run, or a record read from a file
    simulated = bool(ident.truth) or (ident.source or "").startswith("probing")
    kind = "simulated" if simulated else "recorded"
    d_f, d_u = si_scale(np.concatenate([np.ravel(c["indentation"] if c else ident.indentation),
                                        ident.indentation]), "m")
    f_f = scale_axis(ax[0], np.concatenate([np.ravel(c["force"] if c else ident.force),
                                            ident.force]), "N", "force less baseline", "f - f_b")
    if c:
        _segments(ax[0], c, c["force"], (d_f, f_f), kind, ms=1.5)
    else:
        ax[0].plot(ident.indentation * d_f, ident.force * f_f, ".", ms=2, alpha=0.4,
                   color=COLORS[0], label=kind)
    law = LAWS.get(ident.model, ident.model)
    if c and "law_indentation" in c:
        ax[0].plot(c["law_indentation"] * d_f, c["law_force"] * f_f, label=f"fit: {law}",
                   **dict(series_style(3), lw=1.6))
    elif ident.fitted.size:
        ax[0].plot(ident.indentation * d_f, ident.fitted * f_f, ".", ms=1, color=COLORS[3],
                   label=f"fit: {law}")
    ax[0].axvline(0.0, **dict(DASHED, lw=0.8), label=r"contact point $\delta_0$")
    ax[0].axhline(0.0, color=REFERENCE["color"], lw=0.5)
    ax[0].set_xlabel(axis_label("indentation", r"d = \delta - \delta_0", d_u))
    legend_outside(ax[0], markerscale=4)
    _zoom_to_contact(ax[0], ident, d_f)
    r_f = scale_axis(ax[1], ident.residuals, "N", "residual")
    zero_line(ax[1])
    ax[1].plot(ident.indentation * d_f, ident.residuals * r_f, ".", ms=1.5, alpha=0.5,
               color=COLORS[0], label="fitted points")
    ax[1].set_xlabel(axis_label("indentation", "d", d_u))
    legend_outside(ax[1], markerscale=4)
    if c:
        raw = c["force"] + c["baseline"]
        b_f = scale_axis(ax[2], raw, "N", "force as read", "f")
        _segments(ax[2], c, raw, (d_f, b_f), ms=1.2)
        ax[2].plot(c["indentation"] * d_f, c["baseline"] * b_f, label="baseline",
                   **dict(REFERENCE, lw=1.0))
        ax[2].axvline(0.0, **dict(DASHED, lw=0.8))
        ax[2].set_xlabel(axis_label("tip position from the contact point",
                                    r"\delta - \delta_0", d_u))
        legend_outside(ax[2], markerscale=4)
    flags = ", ".join(ident.quality.get("flags", [])) or "none"
    values = {k: ident.values.get(k) for k in PARAMETERS}  # in the table's order
    model = (f"fitted (1 sigma): {values_text(values, ident.units, ident.uncertainties)}"
             f"; quality {ident.quality.get('score', 0):.2f}, flags: {flags}"
             ) if ident.ok else ident.status
    set_caption(fig, f"{ident.source or 'record'}: force against indentation, {law} law, "
                f"{ident.segment}", model=model)
    return fig


def _zoom_to_contact(ax, ident, d_f: float) -> None:
    """The indentation axis around the fitted range in contact (d >= 0), with
    0.6 of its width of the approach before it, so the contact region fills
    the panel however long the fitted baseline."""
    lo, hi = (float(v) * d_f for v in ident.fit_range_m)
    lo = max(lo, 0.0) if hi > 0 else lo
    span = hi - lo
    if not (np.isfinite(span) and span > 0):
        return
    left, right = ax.get_xlim()
    ax.set_xlim(max(left, lo - 0.6 * span), min(right, hi + 0.1 * span))


def _label(key: str, shown: str) -> str:
    words, sym, _ = PARAMETERS.get(key, (key.replace("_", " "), None, ""))
    return axis_label(words, sym, shown)


def plot_batch_histogram(batch):
    """Histogram of the main quantity (E, E* or k_s) over the curves fitted."""
    key, vals, unit = batch.quantity()
    fig, ax = subplots(figsize=(6.5, 4.5))
    f, shown = si_scale(vals if vals.size else [1.0], unit)
    if vals.size:
        pos, mid = vals[vals > 0] * f, float(np.median(vals)) * f
        spread = pos.size > 1 and pos.max() > 1.01 * pos.min()
        # values within 1 % of each other: bins over +-5 % of their median, so that the
        # axis reads the values themselves, not an offset and a round-off spread
        ax.hist(vals * f, bins=np.geomspace(pos.min(), pos.max(), 30) if spread else
                np.linspace(0.95 * mid, 1.05 * mid, 11), color=COLORS[0], alpha=0.8,
                label="curves")
        if spread:
            ax.set_xscale("log")
        else:
            ax.ticklabel_format(axis="x", useOffset=False, style="plain")
        ax.axvline(mid, **DASHED, label="median")
        legend_outside(ax)
    ax.set_xlabel(_label(key, shown))
    ax.set_ylabel(axis_label("curves", None, "-"))
    integer_ticks(ax.yaxis)
    model = batch.options.model if batch.options is not None else ""
    med = format_value(float(np.median(vals)), unit) if vals.size else "none"
    set_caption(fig, f"{vals.size} of {batch.n_curves} curves identified, "
                f"{key.replace('_', ' ')} median {med}", model=f"{LAWS.get(model, model)} law")
    return fig


def plot_batch_map(batch):
    """The main quantity at each curve's grid position (force maps)."""
    key, vals, unit = batch.quantity()
    shown = batch.positions()[1] & batch.ok_mask()
    xy = np.column_stack([batch.rows["position_x"], batch.rows["position_y"]])[shown]
    v = np.asarray(batch.rows[key], float)[shown]
    fig, ax = subplots(figsize=(6.5, 5.5))
    x_f, x_u = si_scale(xy.ravel(), "m")
    v_f, v_u = si_scale(v, unit)
    sc = ax.scatter(xy[:, 0] * x_f, xy[:, 1] * x_f, c=v * v_f, s=60, marker="s",
                    cmap="viridis")
    fig.colorbar(sc, ax=ax, label=_label(key, v_u))
    ax.set_xlabel(axis_label("position", "x", x_u))
    ax.set_ylabel(axis_label("position", "y", x_u))
    ax.set_aspect("equal", adjustable="datalim")
    model = batch.options.model
    set_caption(fig, f"{key.replace('_', ' ')} over the map, {v.size} curves",
                model=f"{LAWS.get(model, model)} law")
    return fig
