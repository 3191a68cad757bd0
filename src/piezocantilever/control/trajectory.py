"""Desired-force trajectories of the loop: a signal spec or a tabulated CSV."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..io import Column, Schema, read_table
from ..signals import parse_signal

__all__ = ["TRAJECTORY", "TabulatedTrajectory", "read_trajectory", "load_trajectory"]

TRAJECTORY = Schema("trajectory", (Column("time", "s"), Column("force", "N")))


@dataclass(frozen=True)
class TabulatedTrajectory:
    """A desired force read from a table (columns ``time`` [s], ``force`` [N]),
    linearly interpolated and held past its ends; the derivatives are those
    of the interpolant (piecewise constant, no second derivative)."""

    time: np.ndarray
    force: np.ndarray
    spec: str = "csv"

    def __call__(self, t, derivative: int = 0) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        if derivative == 0:
            return np.interp(t, self.time, self.force)
        if derivative == 1:
            slope = np.diff(self.force) / np.diff(self.time)
            i = np.clip(np.searchsorted(self.time, t, side="right") - 1, 0, len(slope) - 1)
            inside = (t >= self.time[0]) & (t < self.time[-1])
            return np.where(inside, slope[i], 0.0)
        return np.zeros_like(t)


def read_trajectory(path, *, units=None) -> TabulatedTrajectory:
    """A :class:`TabulatedTrajectory` from a CSV, HDF5 or npy table with
    ``time`` [s] and ``force`` [N] columns (:func:`piezocantilever.io.read_table`).

    Raises
    ------
    InputError
        A column is missing, a cell is not finite, or time does not increase.
    """
    table = read_table(path, TRAJECTORY, units=units)
    table.check_finite(TRAJECTORY.names)
    t = table.increasing("time")
    return TabulatedTrajectory(time=t, force=table["force"], spec=str(path))


def load_trajectory(spec: str, *, duration: float):
    """A force trajectory: a signal spec (``step:1e-7``, ``ramp:0:2e-7:0.05``,
    ``sine:AMP:FREQ:OFFSET``, ``staircase``, ``triangle``, ...) or the path
    of a table (``.csv``, ``.h5``, ``.npy``) read by :func:`read_trajectory`."""
    if str(spec).lower().endswith((".csv", ".h5", ".hdf5", ".npy")):
        return read_trajectory(spec)
    return parse_signal(spec, duration=duration, name="--trajectory", unit="N")
