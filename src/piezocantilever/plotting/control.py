"""Figures of the force loop and of sample characterisation (conventions:
:mod:`._base`). Symbols are those of docs/theory.md section 8.1: the stage
advance a toward the sample, the surface position z_s along it, the
indentation d."""

from __future__ import annotations

import numpy as np

from ..io.naming import key
from ._base import (COLORS, DASHED, REFERENCE, describe_model, format_value, legend_outside,
                    panel_title, scale_axis, series_style, set_caption, subplots, time_axis,
                    zero_line)
from ._labels import LAWS, PARAMETERS, values_text

__all__ = ["plot_loop", "plot_loop_comparison", "plot_characterization", "loop_caption"]

_CONTROLLERS = {"mrcpe": "MRC-PE", "pi": "PI"}
_ESTIMATORS = {"kalman": "Kalman", "lpm": "LPM", "inverse": "inverse",
               "observer": "observer-based inverse", "offline": "offline"}
_NAMES = {**LAWS, "hertz": "Hertz", "pyramid": "pyramid"}  # the loop's samples, in short
# sample kind -> its parameters (:data:`PARAMETERS`) in the caption
_SAMPLE_FIELDS = {"spring": ("stiffness",), "kelvin-voigt": ("stiffness", "damping"),
                  "hertz": ("modulus", "tip_radius")}


def _sample_text(sample: dict) -> str:
    """A sample's ``to_dict()`` (unit-suffixed SI keys) in words."""
    kind = sample.get("kind", "")
    values = {k: sample.get(key(k, PARAMETERS[k][2])) for k in _SAMPLE_FIELDS.get(kind, ())}
    if values and None not in values.values():
        return f"{_NAMES[kind]} sample " + values_text(values, {})
    return f"{kind} sample" if kind else "sample"


def loop_caption(info: dict) -> str:
    """The model line of a loop figure, from a ``LoopResult.info``: controller,
    estimator and its DPM, simulated plant, sample and rate."""
    ctrl = info.get("controller", {})
    name = ctrl.get("name", "") if isinstance(ctrl, dict) else str(ctrl or "")
    est = str(info.get("estimator", "") or "")
    parts = []  # a part whose name the info does not hold (runs compared) is left out
    if name:
        parts.append(f"{_CONTROLLERS.get(name, name)} controller")
    if est:
        parts.append(f"{_ESTIMATORS.get(est, est)} force estimate"
                     + (f" ({describe_model('DPM-%d-sc' % info['estimator_modes'])})"
                        if "estimator_modes" in info and est not in ("lpm",) else ""))
    if "plant_modes" in info:
        parts.append(f"plant {describe_model('DPM-%d-sc' % info['plant_modes'])}")
    if isinstance(info.get("sample"), dict):
        parts.append(_sample_text(info["sample"]))
    if "rate_hz" in info:
        parts.append(f"{format_value(info['rate_hz'], 'Hz')} loop rate")
    return "; ".join(parts)


def plot_loop(result):
    """A closed-loop run (:class:`~piezocantilever.control.LoopResult`): (a)
    desired, true and estimated tip force; (b) the tracking error f - f_d,
    which (a) cannot show at its scale, with its mean over blocks of 1 % of the
    record and that of the estimation error f_hat - f, so that a bias shows
    under the noise; (c) the stage advance past the surface, a - z_s(0), true
    and desired (docs/theory.md section 8.1); (d) the stage command u."""
    t = result.t
    fig, ax = subplots(4, 1, sharex=True, figsize=(7.5, 8.2),
                       gridspec_kw={"height_ratios": [3, 2, 2, 2]})
    tf = time_axis(ax[3], t)
    fd, ft, fe = result["desired_force"], result["true_force"], result["estimated_force"]
    ff = scale_axis(ax[0], np.concatenate([fd, ft]), "N", "tip force")
    ax[0].plot(t * tf, ft * ff, lw=1.0, label="true $f$", **series_style(0))
    ax[0].plot(t * tf, fe * ff, lw=0.7, alpha=0.8, label=r"estimated $\hat f$",
               **series_style(1))
    ax[0].plot(t * tf, fd * ff, label="desired $f_d$", **DASHED)
    track, est = ft - fd, fe - ft
    ef = scale_axis(ax[1], track, "N", "force error")
    w = max(t.size // 100, 1)  # means over 1 % of the record show a bias under the noise
    n = (t.size // w) * w
    tb, track_mean, est_mean = (x[:n].reshape(-1, w).mean(axis=1) if n else x
                                for x in (t, track, est))
    zero_line(ax[1])
    ax[1].plot(t * tf, track * ef, lw=0.5, alpha=0.35, label="tracking $f - f_d$",
               color=COLORS[0])
    ax[1].plot(tb * tf, track_mean * ef, lw=1.4, label="tracking, mean over\n1 % of the record",
               **series_style(0))
    ax[1].plot(tb * tf, est_mean * ef, lw=1.4, label="estimation $\\hat f - f$,\nsame mean",
               **series_style(1))
    z0 = result.info["surface_position_m"]
    adv, adv_d = result["base_position"] - z0, result["base_desired"] - z0
    af = scale_axis(ax[2], np.concatenate([adv, adv_d]), "m", "advance", r"a - z_s(0)")
    # the desired advance under the true one, dashed, so that both show where they agree
    ax[2].plot(t * tf, adv_d * af, label="desired $a_d$", **dict(REFERENCE, lw=1.6, ls="--"))
    ax[2].plot(t * tf, adv * af, lw=0.9, label="true $a$", **series_style(0))
    u = result["stage_command"]
    ax[3].plot(t * tf, u * scale_axis(ax[3], u, "V", "stage command", "u"), lw=0.6,
               color=COLORS[2])
    for i, a in enumerate(ax):
        panel_title(a, f"({'abcd'[i]})")
        if i < 3:
            legend_outside(a)
    fig.align_ylabels(ax)
    set_caption(fig, "Force control; $a$: stage advance, $z_s(0)$: surface position at the "
                "start (docs/theory.md section 8.1)", model=loop_caption(result.info))
    return fig


def plot_loop_comparison(results: dict, *, title: str = ""):
    """True force and tracking error of several closed-loop runs (label ->
    LoopResult), the first one's desired force as the reference; ``title`` is
    the caption's first line."""
    first = next(iter(results.values()))
    fig, ax = subplots(2, 1, sharex=True, figsize=(7.5, 5.8))
    tf = time_axis(ax[1], first.t)
    ff = scale_axis(ax[0], first["desired_force"], "N", "true tip force", "f")
    ef = scale_axis(ax[1], np.concatenate([r.error() for r in results.values()]), "N",
                    "tracking error", "f - f_d")
    ax[0].plot(first.t * tf, first["desired_force"] * ff, label="desired $f_d$", **DASHED)
    for i, (label, r) in enumerate(results.items()):
        st = series_style(i)
        ax[0].plot(r.t * tf, r["true_force"] * ff, lw=0.8, label=label, **st)
        ax[1].plot(r.t * tf, r.error() * ef, lw=0.6, **st)
    legend_outside(fig, ncols=3)
    set_caption(fig, title or "Force control: runs compared",
                model=loop_caption({k: v for k, v in first.info.items()
                                    if k in ("plant_modes", "sample", "rate_hz")}))
    return fig


_LAWS = {"spring": "$f = k_s d$", "kelvin-voigt": r"$f = k_s d + c_s \dot d$",
         "hertz": r"$f = \frac{4}{3} E^* \sqrt{R}\, d^{3/2}$"}


def plot_characterization(ident, *, force_model: str | None = None):
    """Force against indentation d = delta - delta_0, delta = a_meas - w_L
    (docs/theory.md section 13.1), with the fitted law, and the residuals, of
    an :class:`~piezocantilever.characterization.Identification`; its values
    (the baseline terms left out) with unit and 1 sigma in the caption, with
    ``force_model``, how the force was obtained."""
    fig, ax = subplots(2, 1, sharex=True, figsize=(7, 6),
                       gridspec_kw={"height_ratios": [3, 1.3]})
    d = ident.indentation * scale_axis(ax[1], ident.indentation, "m", "indentation", "d",
                                       axis="x")
    f_f = scale_axis(ax[0], ident.force, "N", "estimated tip force", r"\hat f")
    r_f = scale_axis(ax[1], ident.residuals, "N", "residual", r"\hat f - f_\mathrm{fit}")
    ax[0].plot(d, ident.force * f_f, ".", ms=2, alpha=0.4, label="measured", color=COLORS[0])
    name = _NAMES.get(ident.model, ident.model)
    law = _LAWS.get(ident.model, f"({name} law)")
    if ident.model == "kelvin-voigt":  # the fit depends on the rate too: a loop, not a curve
        ax[0].plot(d, ident.fitted * f_f, ".", ms=1, label=f"fit {law}", color=COLORS[3])
    else:
        order = np.argsort(d)
        ax[0].plot(d[order], ident.fitted[order] * f_f, lw=1.3, label=f"fit {law}",
                   **series_style(3))
    legend_outside(ax[0], markerscale=4)
    zero_line(ax[1])
    ax[1].plot(d, ident.residuals * r_f, ".", ms=2, alpha=0.4, color=COLORS[0])
    model = "identified (1 sigma): " + values_text(
        ident.values, getattr(ident, "units", None) or {}, ident.uncertainties)
    if force_model:
        model += f"; force from {force_model}"
    set_caption(fig, f"{name} sample: force against indentation", model=model)
    return fig
