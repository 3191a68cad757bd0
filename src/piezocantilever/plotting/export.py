"""Figures of an exported estimator or controller: the test record it was
written with, and the replay of that record by the compiled C step
(conventions: :mod:`._base`)."""

from __future__ import annotations

import numpy as np

from ._base import (axis_label, legend_outside, series_style, set_caption, si_scale, subplots,
                    time_axis)

__all__ = ["plot_test_record", "plot_replay"]

_UNITS = (("_n_per_s2", "N/s^2"), ("_n_per_s", "N/s"), ("_m_per_s2", "m/s^2"), ("_n", "N"),
          ("_m", "m"), ("_v", "V"), ("_s", "s"))


def _split(column: str) -> tuple[str, str]:
    """(quantity, SI unit) of a unit-suffixed column name."""
    for suffix, unit in _UNITS:
        if column.endswith(suffix):
            return column[:-len(suffix)].replace("_", " "), unit
    return column.replace("_", " "), "-"


def _time(axes, columns: dict, n: int) -> np.ndarray:
    """The time of a record in display units, labelled on each of ``axes``."""
    t = columns.get("time_s")
    if t is None:
        for ax in axes:
            ax.set_xlabel("sample index")
        return np.arange(n, dtype=float)
    return np.asarray(t, dtype=float) * [time_axis(ax, t) for ax in axes][0]


def plot_test_record(columns: dict, *, name: str = "", title: str | None = None):
    """Every column of a test record (``test_vectors.csv``) against time,
    one panel per signal, inputs first, dropouts (NaN) left as gaps."""
    signals = [c for c in columns if c != "time_s"]
    n = len(next(iter(columns.values()))) if columns else 0
    fig, axes = subplots(len(signals), 1, sharex=True, squeeze=False,
                         figsize=(7.0, 1.6 + 1.3 * len(signals)))
    t = _time(axes[-1], columns, n)
    for i, (ax, c) in enumerate(zip(axes[:, 0], signals)):
        quantity, unit = _split(c)
        factor, shown = si_scale(columns[c], unit)
        ax.plot(t, np.asarray(columns[c]) * factor, **series_style(i))
        ax.set_ylabel(axis_label(quantity, unit=shown), fontsize=8)
    set_caption(fig, title or f"Test record of the export {name}".rstrip())
    return fig


def plot_replay(report, *, title: str | None = None):
    """Each output of the compiled step against the Python reference, and
    their difference, from a :class:`~piezocantilever.export.VerifyReport`."""
    cols = report.columns()
    outputs = list(report.outputs)
    fig, axes = subplots(len(outputs), 2, sharex=True, squeeze=False,
                         figsize=(9.0, 1.8 + 1.8 * len(outputs)))
    t = _time(axes[-1], cols, report.samples)
    for row, c in zip(axes, outputs):
        quantity, unit = _split(c)
        factor, shown = si_scale(cols[f"{c}_python"], unit)
        row[0].plot(t, cols[f"{c}_python"] * factor, label="Python", **series_style(0))
        row[0].plot(t, cols[f"{c}_c"] * factor, label=f"C ({report.precision})",
                    **series_style(1))
        row[0].set_ylabel(axis_label(quantity, unit=shown), fontsize=8)
        efactor, eshown = si_scale(cols[f"{c}_error"], unit)
        row[1].plot(t, cols[f"{c}_error"] * efactor, **series_style(2))
        row[1].set_ylabel(axis_label(f"C - Python, {quantity}", unit=eshown), fontsize=8)
    legend_outside(axes[0, 0])
    set_caption(fig, title or (f"Replay of {report.name} in {report.precision} precision: "
                               f"largest error {report.max_rel_error:.3g} of full scale"))
    return fig
