"""Figures of force estimation: a force recovered from a recorded voltage, and
estimators compared on test forces (conventions: :mod:`._base`)."""

from __future__ import annotations

import numpy as np

from ..errors import ParameterError
from ._base import (COLORS, DASHED, describe_model, legend_outside, scale_axis, series_style,
                    set_caption, subplots, time_axis, zero_line)

__all__ = ["plot_force_estimate", "plot_estimator_comparison", "plot_estimation_errors"]

_METHODS = {"kalman": "Kalman input estimation", "inverse": "reflected causal inverse",
            "offline": "offline stable inversion", "observer": "observer-based inverse",
            "lpm": "lumped-model inverse"}


def plot_force_estimate(estimate, *, voltage=None, true_force=None, title: str | None = None):
    """The tip force of an :class:`~piezocantilever.estimation.EstimationResult`
    (with its one-sigma band when the method gives one), under the recorded
    bridge output ``voltage`` [V] and over the ``true_force`` [N] with the
    estimation error f_hat - f below, when given (each shaped as
    ``estimate.t``); the method and ``metadata["model"]`` in the caption,
    ``title`` its first line.

    Raises
    ------
    ParameterError
        ``voltage`` or ``true_force`` does not have the shape of ``estimate.t``.
    """
    t, f_hat = np.asarray(estimate.t, dtype=float), np.asarray(estimate.force, dtype=float)
    arrays = {name: np.asarray(x, dtype=float) for name, x in
              (("voltage", voltage), ("true_force", true_force)) if x is not None}
    for name, x in arrays.items():
        if x.shape != t.shape:
            raise ParameterError(f"{name} has shape {x.shape}; the estimate's time has "
                                 f"shape {t.shape}")
    truth = arrays.get("true_force")
    panels = {"voltage": 2} if voltage is not None else {}
    panels |= {"force": 3, **({"error": 2} if truth is not None else {})}
    fig, axes = subplots(len(panels), 1, sharex=True, squeeze=False,
                         figsize=(7.5, 1.2 + 1.9 * len(panels)),
                         gridspec_kw={"height_ratios": list(panels.values())})
    ax = dict(zip(panels, axes[:, 0]))
    tf = time_axis(axes[-1, 0], t)
    if "voltage" in ax:
        v = arrays["voltage"]
        ax["voltage"].plot(t * tf, v * scale_axis(ax["voltage"], v, "V", "bridge output", "V_o"),
                           lw=0.7, color=COLORS[2])
    a = ax["force"]
    ff = scale_axis(a, np.concatenate([f_hat] + ([] if truth is None else [truth])), "N",
                    "tip force")
    if truth is not None:
        a.plot(t * tf, truth * ff, label="true $f$", **DASHED)
    a.plot(t * tf, f_hat * ff, lw=0.9, label=r"estimated $\hat f$", zorder=3,
           **series_style(0))
    std = getattr(estimate, "force_std", None)
    if std is not None:
        std = np.asarray(std, dtype=float)
        a.fill_between(t * tf, (f_hat - std) * ff, (f_hat + std) * ff, alpha=0.3, lw=0,
                       color=COLORS[0], label=r"$\hat f \pm 1\sigma$")
    legend_outside(a)
    if "error" in ax:
        err, e = f_hat - truth, ax["error"]
        ef = scale_axis(e, err, "N", "estimation error", r"\hat f - f")
        zero_line(e)
        e.plot(t * tf, err * ef, lw=0.7, label=r"$\hat f - f$", **series_style(0))
        if std is not None:
            e.fill_between(t * tf, -std * ef, std * ef, alpha=0.25, lw=0, color=COLORS[1],
                           label=r"$\pm 1\sigma$")
        legend_outside(e)
    model = (estimate.metadata or {}).get("model") if hasattr(estimate, "metadata") else None
    set_caption(fig, title or "Tip force recovered from the bridge output",
                model=f"{_METHODS.get(estimate.method, estimate.method)}"
                + (f", {describe_model(model)}" if model else ""))
    return fig


def plot_estimator_comparison(t, forces, estimates, *, windows=None, truth: str | None = None,
                              estimator_model: str | None = None,
                              title: str | None = None):
    """Several estimators on several test forces, one row per test: left the
    estimates over the true force (black, dashed), right the estimate minus the
    truth; one legend below.

    ``forces`` maps a test to its true force [N] at ``t`` [s], ``estimates`` a
    test to {estimator label: estimated force [N]}; ``windows`` (test -> slice)
    zooms each row on where the estimators differ, time keeping one unit.
    ``truth`` and ``estimator_model`` name the models (:func:`describe_model`)
    for the caption, ``title`` its first line.
    """
    t, names, windows = np.asarray(t, dtype=float), list(forces), dict(windows or {})
    labels = list(next(iter(estimates.values())))
    fig, axes = subplots(len(names), 2, squeeze=False, figsize=(9.0, 1.2 + 2.0 * len(names)))
    tf, _ = (time_axis(a, t) for a in axes[-1])  # both columns of the last row
    for (a, b), name in zip(axes, names):
        w = windows.get(name, slice(None))
        f = np.asarray(forces[name], dtype=float)[w]
        est = {lb: np.asarray(estimates[name][lb], dtype=float)[w] for lb in labels}
        ff = scale_axis(a, np.concatenate([f, *est.values()]), "N", f"{name}: tip force", "f")
        ef = scale_axis(b, np.concatenate([e - f for e in est.values()]), "N", "error",
                        r"\hat f - f")
        for i, lb in enumerate(labels):
            a.plot(t[w] * tf, est[lb] * ff, lw=0.9, label=lb, **series_style(i))
            b.plot(t[w] * tf, (est[lb] - f) * ef, lw=0.9, label=lb, **series_style(i))
        a.plot(t[w] * tf, f * ff, label="true force", **DASHED)
        zero_line(b)
    legend_outside(fig, ncols=min(4, len(labels) + 1))
    model = "; ".join(([f"record: {describe_model(truth)}"] if truth else []) + (
        [f"estimators on the {describe_model(estimator_model)}"] if estimator_model else []))
    set_caption(fig, title or "Force estimators against the true force", model=model or None)
    return fig


def plot_estimation_errors(errors, *, title: str | None = None, model: str | None = None):
    """Grouped bars on a log axis: ``errors`` maps a test to {estimator label:
    rms estimation error [N]} (the ``rms_n`` of
    :func:`piezocantilever.studies.estimation.metrics`); ``title`` and
    ``model`` are the caption's lines."""
    tests = list(errors)
    labels = list(next(iter(errors.values())))
    values = np.array([[errors[s][lb] for lb in labels] for s in tests], dtype=float)
    fig, ax = subplots(figsize=(8.5, 4.0), grid="y")
    factor = scale_axis(ax, values, "N", "rms estimation error", r"(\hat f - f)_\mathrm{rms}",
                        log=True)
    width = 0.8 / len(labels)
    x = np.arange(len(tests))
    for i, lb in enumerate(labels):
        ax.bar(x + (i - (len(labels) - 1) / 2) * width, values[:, i] * factor, width,
               label=lb, color=COLORS[i % len(COLORS)])
    ax.set_xticks(x, tests)
    ax.set_yscale("log")
    legend_outside(ax)
    set_caption(fig, title or "Estimation error of each estimator on each test force",
                model=model)
    return fig
