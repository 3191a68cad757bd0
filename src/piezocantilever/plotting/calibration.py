"""Figures of a calibration: each data set against the fitted model.

The function takes a computed :class:`~piezocantilever.calibration.CalibrationResult`
and returns a matplotlib Figure, following the conventions of
:mod:`piezocantilever.plotting._base`; the models are those of
docs/theory.md section 12.
"""

from __future__ import annotations

import numpy as np

from ._base import (axis_label, describe_model, format_value, legend_outside, series_style,
                    set_caption, si_scale, subplots)

__all__ = ["plot_calibration"]

# how the caption names a fitted parameter: name -> (words, symbol)
_NAMES = {"thickness": ("thickness", "h"), "youngs_modulus": ("Young's modulus", "E"),
          "offset": ("resistor offset", "z"), "gauge": ("gauge factor scale", None),
          "tip_mass": ("tip mass", "m_t")}
# the response per base acceleration of each FRF kind: (symbol, SI unit)
_FRF = {"base-voltage": (r"V_o / \ddot S", "V s^2/m"), "base-tip": (r"w_L / \ddot S", "s^2")}


def _parameter(p) -> str:
    """``thickness $h$ = 3.3000 ± 0.0012 µm`` (or why it was not determined)."""
    if p.name in _NAMES:
        words, symbol = _NAMES[p.name]
    else:  # q1, q2, ...
        words, symbol = "quality factor", f"Q_{p.name[1:]}"
    name = f"{words} ${symbol}$" if symbol else words
    if not p.identifiable or p.value is None:
        return f"{name} not determined (held)"
    unit = "" if p.unit in ("-", "") else p.unit
    return f"{name} = {format_value(p.value, unit, uncertainty=p.std)}"


def _data_style(i: int, n: int) -> dict:
    """Markers of measured points: open circles, or dots when there are many."""
    if n > 100:
        return dict(ls="none", marker=".", ms=2.5, color=series_style(i)["color"])
    return dict(ls="none", marker="o", ms=3.5, mfc="none", color=series_style(i)["color"])


def _plain_log_ticks(ax) -> None:
    """Plain numbers on a logarithmic axis that spans less than a decade, where
    the default labels would read ``2 x 10^1``, ``3 x 10^1``."""
    from matplotlib.ticker import NullFormatter, ScalarFormatter
    for axis, (lo, hi) in ((ax.xaxis, ax.get_xlim()), (ax.yaxis, ax.get_ylim())):
        if axis.get_scale() == "log" and lo > 0 and hi / lo < 10:
            for which in ("major", "minor"):
                fmt = ScalarFormatter()
                fmt.set_scientific(False)
                getattr(axis, f"set_{which}_formatter")(fmt)
            if hi / lo < 1.5:  # a few minor ticks only: labels would crowd
                axis.set_minor_formatter(NullFormatter())


def plot_calibration(result, *, title: str | None = None):
    """Each data set of a :class:`~piezocantilever.calibration.CalibrationResult`
    against the fitted model (its ``model_curves``), one panel each, top to
    bottom: static bridge output against the reference force; the FRF's
    magnitude (:math:`|V_o/\\ddot S|` [V s²/m] for ``base-voltage`` data,
    :math:`|w_L/\\ddot S|` [s²] for ``base-tip``) and its phase [°]; the
    output noise density of the thermal spectrum. The fitted parameters with
    their one-sigma uncertainty and the DPM are in the caption; ``title`` is
    its first line (say there when the data are synthetic)."""
    curves = result.model_curves()
    panels = []
    for k in ("static", "frf", "thermal"):
        if k in curves:
            panels += ["frf", "phase"] if k == "frf" else [k]
    fig, axes = subplots(len(panels), 1, squeeze=False,
                         figsize=(7.5, 1.0 + 2.6 * len(panels)))
    ax = dict(zip(panels, axes[:, 0]))
    if "static" in ax:
        c, a = curves["static"], ax["static"]
        xf, xu = si_scale(np.concatenate([c["x"], c["model_x"]]), "N")
        yf, yu = si_scale(np.concatenate([c["data"], c["model"]]), "V")
        a.plot(c["x"] * xf, c["data"] * yf, label="static data", **_data_style(0, c["x"].size))
        a.plot(c["model_x"] * xf, c["model"] * yf, label="fitted model", lw=1.2,
               **series_style(1))
        a.set_xlabel(axis_label("reference force", "f", xu))
        a.set_ylabel(axis_label("bridge output", "V_o", yu))
    if "frf" in ax:
        c = curves["frf"]
        symbol, unit = _FRF[c["kind"]]
        ff, fu = si_scale(np.concatenate([c["x"], c["model_x"]]), "Hz", log=True)
        gf, gu = si_scale(np.abs(np.concatenate([c["data"], c["model"]])), unit)
        m, p = ax["frf"], ax["phase"]
        n = c["x"].size
        m.loglog(c["x"] * ff, np.abs(c["data"]) * gf, label="FRF data", **_data_style(0, n))
        m.loglog(c["model_x"] * ff, np.abs(c["model"]) * gf, label="fitted model", lw=1.2,
                 **series_style(1))
        m.set_ylabel(axis_label("response per base acceleration", f"|{symbol}|", gu))
        model_phase = np.degrees(np.unwrap(np.angle(c["model"])))
        data_phase = np.degrees(np.unwrap(np.angle(c["data"])))
        # a phase near +-180 degrees unwraps to either side: the data are drawn on
        # the model's turn
        turn = np.interp(c["x"], c["model_x"], model_phase) - data_phase
        data_phase = data_phase + 360.0 * np.round(np.median(turn) / 360.0)
        p.semilogx(c["x"] * ff, data_phase, label="FRF data", **_data_style(0, n))
        p.semilogx(c["model_x"] * ff, model_phase, label="fitted model", lw=1.2,
                   **series_style(1))
        p.set_ylabel(axis_label("phase", rf"\angle({symbol})", "\u00b0"))
        for a in (m, p):
            a.set_xlabel(axis_label("frequency", "f", fu))
    if "thermal" in ax:
        c, a = curves["thermal"], ax["thermal"]
        ff, fu = si_scale(np.concatenate([c["x"], c["model_x"]]), "Hz", log=True)
        data, model = np.sqrt(c["data"]), np.sqrt(c["model"])
        df, du = si_scale(np.concatenate([data, model]), "V/sqrt(Hz)", log=True)
        a.loglog(c["x"] * ff, data * df, label="thermal spectrum",
                 **_data_style(2, c["x"].size))
        a.loglog(c["model_x"] * ff, model * df, label="fitted model", lw=1.2,
                 **series_style(1))
        a.set_xlabel(axis_label("frequency", "f", fu))
        a.set_ylabel(axis_label("output noise density", r"\sqrt{S_V}", du))
    for a in ax.values():
        a.grid(alpha=0.3, which="both")
        _plain_log_ticks(a)
        legend_outside(a)
    model = describe_model(f"DPM-{result.n_modes}", form="static-correction")
    what = []
    if "static" in curves:
        what.append("static data: the exact static gain $C_{pz} D_2$ and a bridge offset")
    if "frf" in curves:
        what.append(f"FRF: {model}")
    if "thermal" in curves:
        what.append(f"thermal spectrum: thermomechanical noise of the {model} at "
                    f"{format_value(result.temperature, 'K')} and a white floor")
    fitted = "; ".join(_parameter(p) for p in result.parameters)
    set_caption(fig, title or "Calibration: measured data against the fitted model",
                model="; ".join(what) + "\nfitted: " + fitted)
    return fig
