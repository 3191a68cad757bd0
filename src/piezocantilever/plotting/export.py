"""Figures of an exported estimator or controller: the test record it was
written with, and the replay of that record by the compiled C step
(conventions: :mod:`._base`)."""

from __future__ import annotations

import numpy as np

from ._base import (axis_label, legend_outside, series_style, set_caption, si_scale, subplots,
                    time_scale)

__all__ = ["plot_test_record", "plot_replay"]

_UNITS = (("_n_per_s2", "N/s^2"), ("_n_per_s", "N/s"), ("_m_per_s2", "m/s^2"), ("_n", "N"),
          ("_m", "m"), ("_v", "V"), ("_s", "s"))


def _split(column: str) -> tuple[str, str]:
    """(quantity, SI unit) of a unit-suffixed column name."""
    for suffix, unit in _UNITS:
        if column.endswith(suffix):
            return column[:-len(suffix)].replace("_", " "), unit
    return column.replace("_", " "), "-"


def _time(columns: dict, n: int) -> tuple[np.ndarray, str]:
    """The time axis of a record in display units, and its label."""
    t = columns.get("time_s")
    if t is None:
        return np.arange(n, dtype=float), "sample index"
    factor, unit = time_scale(t)
    return np.asarray(t, dtype=float) * factor, axis_label("time", "t", unit)


def plot_test_record(columns: dict, *, name: str = "", title: str | None = None):
    """Every column of a test record (``test_vectors.csv``) against time,
    one panel per signal, inputs first, dropouts (NaN) left as gaps."""
    signals = [c for c in columns if c != "time_s"]
    n = len(next(iter(columns.values()))) if columns else 0
    t, tlabel = _time(columns, n)
    fig, axes = subplots(len(signals), 1, sharex=True, squeeze=False,
                         figsize=(7.0, 1.6 + 1.3 * len(signals)))
    for i, (ax, c) in enumerate(zip(axes[:, 0], signals)):
        quantity, unit = _split(c)
        factor, shown = si_scale(columns[c], unit)
        ax.plot(t, np.asarray(columns[c]) * factor, **series_style(i))
        ax.set_ylabel(axis_label(quantity, unit=shown), fontsize=8)
    axes[-1, 0].set_xlabel(tlabel)
    set_caption(fig, title or f"Test record of the export {name}".rstrip())
    return fig


def plot_replay(report, *, title: str | None = None):
    """Each output of the compiled step against the Python reference, and
    their difference, from a :class:`~piezocantilever.export.VerifyReport`."""
    cols = report.columns()
    outputs = list(report.outputs)
    t, tlabel = _time(cols, report.samples)
    fig, axes = subplots(len(outputs), 2, sharex=True, squeeze=False,
                         figsize=(9.0, 1.8 + 1.8 * len(outputs)))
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
    for ax in axes[-1]:
        ax.set_xlabel(tlabel)
    set_caption(fig, title or (f"Replay of {report.name} in {report.precision} precision: "
                               f"largest error {report.max_rel_error:.3g} of full scale"))
    return fig
