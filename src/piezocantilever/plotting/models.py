"""Figures of the models and the paper studies (conventions: :mod:`._base`)."""

from __future__ import annotations

import numpy as np

from ._base import (COLORS, REFERENCE, axis_label, describe_model, integer_ticks,
                    legend_outside, panel_title, scale_axis, series_style, set_caption,
                    si_scale, signal_label, subplots, time_axis)

__all__ = ["plot_simulation", "plot_fig6", "plot_convergence", "plot_bode"]

_CLOSE = 0.02  # models within 2 % of the exact gain overlap it in Fig. 6 (a)


def plot_simulation(result, *, outputs=None, ax=None):
    """Signals of a :class:`~piezocantilever.models.simulate.SimulationResult`
    against time, one panel per signal (or one of the Axes ``ax``): ``outputs``
    (default the first two, bridge output and tip deflection) and the tip force
    below them, each in its SI unit with a prefix from its values; the model
    in the caption."""
    names = list(outputs or result.output_names[:2]) + ["force"]
    names = [n for n in names if n in result.output_names or n in result.input_names]
    if ax is None:
        ax = subplots(len(names), 1, sharex=True, figsize=(7, 1.9 * len(names) + 0.8))[1]
    axes = np.atleast_1d(ax)
    fig = axes[0].figure
    units = dict(zip(result.output_names, result.output_units or ())) | dict(
        zip(result.input_names, result.input_units or ()))
    tf = time_axis(axes[-1], result.t)
    for a, n in zip(axes, names):
        factor, shown = si_scale(result[n], units.get(n, ""))
        a.plot(result.t * tf, result[n] * factor, lw=1.0, color=COLORS[0])
        a.set_ylabel(signal_label(n, shown))
    set_caption(fig, "Simulated response", model=describe_model(result.model_name)
                if result.model_name else None)
    return fig


def _envelope(t: np.ndarray, v: np.ndarray, period: float) -> tuple[np.ndarray, ...]:
    """Upper and lower envelope of a ringing record: max and min over bins of
    one period (display decimation; the record itself is not changed)."""
    dt = float(t[1] - t[0]) if t.size > 1 else 1.0
    w = max(int(round(period / dt)), 1)
    n = (v.size // w) * w
    if n == 0:
        return t, v, v
    vb = v[:n].reshape(-1, w)
    tb = t[:n].reshape(-1, w).mean(axis=1)
    return tb, vb.max(axis=1), vb.min(axis=1)


def _ringing_period(t: np.ndarray, v: np.ndarray) -> float:
    """Period of the oscillation about the final value, from the spacing of
    its crossings (display only); the record length / 400 without ringing."""
    s = np.signbit(v - v[-1])
    k = np.flatnonzero(s[1:] != s[:-1])
    if k.size < 4:
        return float(t[-1] - t[0]) / 400
    return 2.0 * float(np.median(np.diff(t[k])))


def plot_fig6(res):
    """Figure 6 of the paper from a :class:`~piezocantilever.studies.fig6.Fig6Result`:
    (a) V_o against f: LPM, DPM-1..n (classical form), exact PDE and the
    synthetic experiments; (b) each model minus the exact PDE, where DPM-2..4
    separate; (c) the first oscillations of the step response; (d) the whole
    step record as its envelope over each period of the ringing (from the
    crossings of the first response about its final value), settling to each
    model's static gain."""
    fig, axs = subplots(2, 2, figsize=(11, 8))
    (a, b), (c, d) = axs
    names = [k for k in res.voltage if k != "exact"]
    style = {k: series_style(i, markers=True) for i, k in enumerate(names)}
    _fig6_static(a, b, res, names, style)
    period = _ringing_period(res.step_time, next(iter(res.step_response.values())))
    _fig6_steps(c, d, res, names, style, period)
    legend_outside(fig, ncols=5)
    dpms = [k for k in names if k.startswith("DPM-")]
    set_caption(fig, "Fig. 6: steady-state bridge output against tip force",
                model=(f"LPM and {dpms[0]}..{dpms[-1].split('-')[1]} in the classical form "
                       "(the paper's DPM-i), modal viscous damping; reference: exact PDE"
                       if dpms else "reference: exact PDE")
                + f"\nsynthetic experiments: exact model + Johnson noise in "
                  f"{res.noise_bandwidth_hz:g} Hz ({res.noise_rms_v * 1e9:.0f} nV rms), "
                  "not measurements")
    return fig


def _fig6_static(a, b, res, names: list, style: dict) -> None:
    """Panels (a), the steady state against force, and (b), its departure
    from the exact PDE for the models (a) cannot tell from the exact line."""
    for ax in (a, b):
        ff = scale_axis(ax, res.force, "N", "tip force", "f", axis="x")
    vf = scale_axis(a, res.voltage["exact"], "V", "steady-state bridge output", "V_o")
    a.plot(res.force * ff, res.voltage["exact"] * vf, label="exact PDE", **REFERENCE,
           zorder=3)
    dev = {k: res.voltage[k] - res.voltage["exact"] for k in names}
    close = [k for k in names if abs(res.errors[k]) < _CLOSE] or names
    far = [k for k in names if k not in close]
    df = scale_axis(b, np.concatenate([dev[k] for k in close]), "V", "model minus exact PDE",
                    r"V_o - V_{o,\mathrm{exact}}")
    b.axhline(0.0, **REFERENCE)
    for k in names:
        a.plot(res.force * ff, res.voltage[k] * vf, label=f"{k} ({res.errors[k]:+.2%})", lw=1.1,
               **style[k])
        if k in close:
            b.plot(res.force * ff, dev[k] * df, lw=1.1, **style[k])
    # the synthetic points, and their scatter about the exact line in (b)
    exp_exact = res.slopes["exact"] * res.experiment_forces
    for i, v in enumerate(res.experiments):
        kw = dict(marker=("*", "+", "x")[i % 3], ls="none", ms=7, color="0.35")
        a.plot(res.experiment_forces * ff, v * vf, label=f"synthetic experiment {i + 1}", **kw)
        b.plot(res.experiment_forces * ff, (v - exp_exact) * df, **kw)
    panel_title(a, "(a) steady state against force")
    panel_title(b, "(b) departure from the exact PDE"
                + (f" ({', '.join(far)} off scale)" if far else ""))


def _fig6_steps(c, d, res, names: list, style: dict, period: float) -> None:
    """Panels (c), the first oscillations of the step response, and (d), the
    whole record as its envelope over each ``period``."""
    t, steps = res.step_time, res.step_response
    for ax in (c, d):  # one time unit and one voltage unit for both
        tf = time_axis(ax, t)
        sf = scale_axis(ax, np.concatenate(list(steps.values())), "V", "bridge output", "V_o")
    v_ss = res.slopes["exact"] * res.step_force
    zoom = t <= t[0] + 6 * period
    for k in (k for k in names if k in steps):
        line = {"lw": 1.0, "color": style[k]["color"], "ls": style[k]["ls"]}
        c.plot(t[zoom] * tf, steps[k][zoom] * sf, **line)
        tb, hi, lo = _envelope(t, steps[k], period)
        d.plot(tb * tf, hi * sf, **line)
        d.plot(tb * tf, lo * sf, **line)
    for ax in (c, d):
        ax.axhline(v_ss * sf, color=REFERENCE["color"], lw=1.2, ls=":",
                   label="exact PDE, steady state")
    panel_title(c, f"(c) {res.step_force * 1e9:g} nN force step: first oscillations")
    panel_title(d, "(d) whole record, envelope over each period of mode 1")


def plot_convergence(res):
    """Errors of DPM-n against the exact PDE as n grows, both forms, from a
    :class:`~piezocantilever.studies.convergence.ConvergenceResult`: (a) the
    static error |G_n(0) / G(0) - 1|; (b) the largest frequency-response error
    below f_n / 2, relative to the static gain. Values at round-off are drawn
    at 1e-16."""
    fig, (a, b) = subplots(1, 2, figsize=(11, 4.4), grid="both")
    floor = 1e-16
    for i, (form, err) in enumerate(res.static_error.items()):
        style = series_style(i, markers=True, markevery=1)
        a.semilogy(res.n, np.maximum(np.abs(err), floor), lw=1.2, label=f"{form} form", **style)
        b.semilogy(res.n, np.maximum(res.frf_error[form], floor), lw=1.2, **style)
    a.set_ylabel(axis_label("static error", r"|G_n(0)/G(0) - 1|", "-"))
    b.set_ylabel(axis_label("frequency-response error",
                            r"\max |G_n - G| / |G(0)|", "-"))
    panel_title(a, "(a) static gain")
    panel_title(b, "(b) 100 Hz to $f_n/2$")
    for ax in (a, b):
        ax.set_xlabel(axis_label("number of modes", "n", "-"))
        integer_ticks(ax.xaxis)
        ax.axhline(floor, color="0.4", lw=0.8, ls=":")
    a.plot([], [], color="0.4", lw=0.8, ls=":", label="round-off floor, 1e-16")
    legend_outside(fig, ncols=3)
    set_caption(fig, "Convergence of DPM-n to the exact PDE",
                model="DPM-n in both forms against the exact PDE, both undamped; the "
                      "static-correction form is exact statically for every n (an error "
                      "of exactly zero is drawn on the dotted 1e-16 round-off floor)")
    return fig


def plot_bode(res, *, loss_factor: float | None = None):
    """Magnitude and phase of the force-to-voltage response G_f(i 2 pi f) [V/N]
    of each model of a :class:`~piezocantilever.studies.bode.BodeResult`; the
    exact curve's hysteretic ``loss_factor`` eta (docs/theory.md section 9.2,
    default the result's) is stated in the legend and the caption."""
    if loss_factor is None:
        loss_factor = getattr(res, "loss_factor", None)
    fig, (a, b) = subplots(2, 1, sharex=True, figsize=(7.5, 7.2), grid="both")
    fq = scale_axis(b, res.freq_hz, "Hz", "frequency", "f", axis="x", log=True)
    models = [k for k in res.response if k != "exact"]
    for k, g in res.response.items():
        # the exact curve underneath, wider: the models that match it stay visible on top
        kw = dict(REFERENCE, lw=2.6, zorder=1, alpha=0.85) if k == "exact" else dict(
            series_style(models.index(k)), lw=1.1, zorder=2)
        label = k if k != "exact" else "exact PDE" + (
            f" (\u03b7 = {loss_factor:.3g})" if loss_factor else "")
        a.loglog(res.freq_hz * fq, np.abs(g), label=label, **kw)
        b.semilogx(res.freq_hz * fq, np.degrees(np.unwrap(np.angle(g))), **kw)
    a.set_ylabel(axis_label("gain", r"|G_f| = |V_o / f|", "V/N"))
    b.set_ylabel(axis_label("phase", r"\angle G_f", "\u00b0"))
    legend_outside(fig, ncols=6)
    damping = ("DPM-n in the classical form; modal viscous damping for the DPM and LPM, "
               + ("hysteretic damping for the exact PDE" if loss_factor is None else
                  f"hysteretic damping for the exact PDE, loss factor \u03b7 = "
                  f"{loss_factor:.3g}"))
    set_caption(fig, "Force to bridge output: LPM, DPM-n and the exact PDE", model=damping)
    return fig
