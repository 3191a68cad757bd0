"""Figures of a calibration (docs/theory.md section 12): each data set against
the fitted model (conventions: :mod:`._base`)."""

from __future__ import annotations

import numpy as np

from ._base import (COLORS, describe_model, format_value, legend_outside, readable_log_ticks,
                    scale_axis, series_style, set_caption, subplots)

__all__ = ["plot_calibration"]

# how the caption names a fitted parameter: name -> (words, symbol)
_NAMES = {"thickness": ("thickness", "h"), "youngs_modulus": ("Young's modulus", "E"),
          "offset": ("resistor offset", "z"), "gauge": ("gauge factor scale", None),
          "tip_mass": ("tip mass", "m_t")}
# the response of each FRF kind (calibration.data.FRF_KINDS): (symbol, SI unit, what per what)
_FRF = {"base-voltage": (r"V_o / \ddot S", "V s^2/m", "response per base acceleration"),
        "base-tip": (r"w_L / \ddot S", "s^2", "response per base acceleration"),
        "force-voltage": (r"V_o / f", "V/N", "response per tip force"),
        "force-tip": (r"w_L / f", "m/N", "response per tip force")}


def _parameter(p) -> str:
    """``thickness $h$ = 3.3000 ± 0.0012 µm`` (or why it was not determined)."""
    words, symbol = _NAMES.get(p.name, ("quality factor", f"Q_{p.name[1:]}"))  # or q1, q2..
    name = f"{words} ${symbol}$" if symbol else words
    if not p.identifiable or p.value is None:
        return f"{name} not determined (held)"
    unit = "" if p.unit in ("-", "") else p.unit
    return f"{name} = {format_value(p.value, unit, uncertainty=p.std)}"


def _phases(c) -> tuple[np.ndarray, np.ndarray]:
    """The unwrapped phases [°] of the FRF data and model; a phase near +-180
    degrees unwraps to either side: the data are drawn on the model's turn."""
    data, model = (np.degrees(np.unwrap(np.angle(c[k]))) for k in ("data", "model"))
    turn = np.interp(c["x"], c["model_x"], model) - data
    return data + 360.0 * np.round(np.median(turn) / 360.0), model


def plot_calibration(result, *, title: str | None = None):
    """Each data set of a :class:`~piezocantilever.calibration.CalibrationResult`
    against the fitted model (its ``model_curves``), one panel each, top to
    bottom: static bridge output against the reference force; the FRF's
    magnitude (:math:`|V_o/\\ddot S|` [V s²/m] for ``base-voltage`` data,
    :math:`|w_L/\\ddot S|` [s²] for ``base-tip``, :math:`|V_o/f|` [V/N] and
    :math:`|w_L/f|` [m/N] for ``force-voltage`` and ``force-tip``) and its phase [°]; the
    output noise density of the thermal spectrum. The fitted parameters with
    their one-sigma uncertainty and the DPM are in the caption; ``title`` is
    its first line (say there when the data are synthetic)."""
    curves = result.model_curves()
    symbol, unit, per = _FRF[curves["frf"]["kind"]] if "frf" in curves else ("", "", "")
    # panel -> (data set, its data and model drawn, their unit, label, legend, colour)
    spec = {"static": ("static", lambda c: (c["data"], c["model"]), "V",
                       ("bridge output", "V_o"), "static data", 0),
            "frf": ("frf", lambda c: (np.abs(c["data"]), np.abs(c["model"])), unit,
                    (per, f"|{symbol}|"), "FRF data", 0),
            "phase": ("frf", _phases, "deg", ("phase", rf"\angle({symbol})"), "FRF data", 0),
            "thermal": ("thermal", lambda c: (np.sqrt(c["data"]), np.sqrt(c["model"])),
                        "V/sqrt(Hz)", ("output noise density", r"\sqrt{S_V}"),
                        "thermal spectrum", 2)}
    panels = [p for p, v in spec.items() if v[0] in curves]
    fig, axes = subplots(len(panels), 1, squeeze=False, grid="both",
                         figsize=(7.5, 1.0 + 2.6 * len(panels)))
    for a, p in zip(axes[:, 0], panels):
        kind, drawn, yunit, (words, sym), label, i = spec[p]
        c, static = curves[kind], p == "static"
        data, model = drawn(c)
        xf = scale_axis(a, np.concatenate([c["x"], c["model_x"]]), "N" if static else "Hz",
                        "reference force" if static else "frequency", "f", axis="x",
                        log=not static)
        yf = scale_axis(a, np.concatenate([data, model]), yunit, words, sym, log=p == "thermal")
        draw = {"static": a.plot, "phase": a.semilogx}.get(p, a.loglog)
        many = {"marker": ".", "ms": 2.5} if c["x"].size > 100 else {
            "marker": "o", "ms": 3.5, "mfc": "none"}  # dots when there are many points
        draw(c["x"] * xf, data * yf, label=label, ls="none", color=COLORS[i], **many)
        draw(c["model_x"] * xf, model * yf, label="fitted model", lw=1.2, **series_style(1))
        readable_log_ticks(a)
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
