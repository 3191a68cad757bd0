"""Figures of a calibration (docs/theory.md section 12): each data set against
the fitted model (conventions: :mod:`._base`)."""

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
    words, symbol = _NAMES.get(p.name, ("quality factor", f"Q_{p.name[1:]}"))  # or q1, q2..
    name = f"{words} ${symbol}$" if symbol else words
    if not p.identifiable or p.value is None:
        return f"{name} not determined (held)"
    unit = "" if p.unit in ("-", "") else p.unit
    return f"{name} = {format_value(p.value, unit, uncertainty=p.std)}"


def _data_style(i: int, n: int) -> dict:
    """Markers of measured points: open circles, or dots when there are many."""
    many = {"marker": ".", "ms": 2.5} if n > 100 else {"marker": "o", "ms": 3.5, "mfc": "none"}
    return dict(ls="none", **many, color=series_style(i)["color"])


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


def _draw(a, c, xf, data, model, label: str, i: int = 0, draw: str = "plot") -> None:
    """The measured points of the data set ``c`` and the fitted model, on ``a``."""
    getattr(a, draw)(c["x"] * xf, data, label=label, **_data_style(i, c["x"].size))
    getattr(a, draw)(c["model_x"] * xf, model, label="fitted model", lw=1.2, **series_style(1))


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
    panels = [p for k in ("static", "frf", "thermal") if k in curves
              for p in (("frf", "phase") if k == "frf" else (k,))]
    fig, axes = subplots(len(panels), 1, squeeze=False,
                         figsize=(7.5, 1.0 + 2.6 * len(panels)))
    ax = dict(zip(panels, axes[:, 0]))
    if "static" in ax:
        c, a = curves["static"], ax["static"]
        xf, xu = si_scale(np.concatenate([c["x"], c["model_x"]]), "N")
        yf, yu = si_scale(np.concatenate([c["data"], c["model"]]), "V")
        _draw(a, c, xf, c["data"] * yf, c["model"] * yf, "static data")
        a.set_xlabel(axis_label("reference force", "f", xu))
        a.set_ylabel(axis_label("bridge output", "V_o", yu))
    if "frf" in ax:
        c = curves["frf"]
        symbol, unit = _FRF[c["kind"]]
        ff, fu = si_scale(np.concatenate([c["x"], c["model_x"]]), "Hz", log=True)
        gf, gu = si_scale(np.abs(np.concatenate([c["data"], c["model"]])), unit)
        _draw(ax["frf"], c, ff, np.abs(c["data"]) * gf, np.abs(c["model"]) * gf, "FRF data",
              draw="loglog")
        ax["frf"].set_ylabel(axis_label("response per base acceleration", f"|{symbol}|", gu))
        model_phase = np.degrees(np.unwrap(np.angle(c["model"])))
        data_phase = np.degrees(np.unwrap(np.angle(c["data"])))
        # a phase near +-180 degrees unwraps to either side: the data are drawn on
        # the model's turn
        turn = np.interp(c["x"], c["model_x"], model_phase) - data_phase
        data_phase = data_phase + 360.0 * np.round(np.median(turn) / 360.0)
        _draw(ax["phase"], c, ff, data_phase, model_phase, "FRF data", draw="semilogx")
        ax["phase"].set_ylabel(axis_label("phase", rf"\angle({symbol})", "\u00b0"))
        for a in (ax["frf"], ax["phase"]):
            a.set_xlabel(axis_label("frequency", "f", fu))
    if "thermal" in ax:
        c, a = curves["thermal"], ax["thermal"]
        ff, fu = si_scale(np.concatenate([c["x"], c["model_x"]]), "Hz", log=True)
        data, model = np.sqrt(c["data"]), np.sqrt(c["model"])
        df, du = si_scale(np.concatenate([data, model]), "V/sqrt(Hz)", log=True)
        _draw(a, c, ff, data * df, model * df, "thermal spectrum", 2, draw="loglog")
        a.set_xlabel(axis_label("frequency", "f", fu))
        a.set_ylabel(axis_label("output noise density", r"\sqrt{S_V}", du))
    for a in ax.values():
        a.grid(alpha=0.3, which="both")
        _plain_log_ticks(a)
        legend_outside(a)
    model = describe_model(f"DPM-{result.n_modes}", form="static-correction")
    what = {"static": "static data: the exact static gain $C_{pz} D_2$ and a bridge offset",
            "frf": f"FRF: {model}",
            "thermal": f"thermal spectrum: thermomechanical noise of the {model} at "
                       f"{format_value(result.temperature, 'K')} and a white floor"}
    fitted = "; ".join(_parameter(p) for p in result.parameters)
    set_caption(fig, title or "Calibration: measured data against the fitted model",
                model="; ".join(v for k, v in what.items() if k in curves)
                + "\nfitted: " + fitted)
    return fig
