"""Desired-force trajectories of the loop: a signal spec or a tabulated CSV."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from ..io import Column, Schema, read_table
from ..signals import parse_signal

__all__ = ["TRAJECTORY", "TabulatedTrajectory", "Approach", "read_trajectory",
           "load_trajectory"]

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


@dataclass(frozen=True)
class Approach:
    """An approach at constant speed from off the surface, then a force
    protocol (docs/theory.md section 8.4, "Start and approach"): the demand
    ``k_a (v t - gap)`` until contact at t_c = gap / v, then rising at
    v k_a k / (k_a + k) (k the lever's ``stiffness``, k_a the
    ``assumed_stiffness``) up to the protocol's first value ``then(0)``,
    reached at :attr:`duration`, after which it is ``then(t - duration)``;
    given without its rate (derivatives 0), as the section explains.
    """

    gap: float  # [m]
    speed: float  # v [m/s]
    assumed_stiffness: float  # k_a [N/m]
    stiffness: float  # the lever's k [N/m]
    then: object  # f_d(t, derivative) [N, N/s, N/s^2]

    def __post_init__(self) -> None:
        for name, unit in (("gap", "m"), ("speed", "m/s"), ("assumed_stiffness", "N/m"),
                           ("stiffness", "N/m")):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and np.isfinite(value) and value > 0):
                raise ParameterError(f"approach {name} = {value!r} {unit} must be positive")
        if not self.then(np.zeros(1))[0] >= 0:
            raise ParameterError(f"approach: the protocol {getattr(self.then, 'spec', '')!r} "
                                 f"must start at a force >= 0")

    @property
    def contact_time(self) -> float:
        """t_c = gap / v [s]."""
        return self.gap / self.speed

    @property
    def press_rate(self) -> float:
        """v k_a k / (k_a + k) [N/s]."""
        ka, k = self.assumed_stiffness, self.stiffness
        return self.speed * ka * k / (ka + k)

    @property
    def duration(self) -> float:
        """When the protocol starts [s]."""
        return self.contact_time + float(self.then(np.zeros(1))[0]) / self.press_rate

    @property
    def spec(self) -> str:
        return (f"approach from {self.gap:.4g} m at {self.speed:.4g} m/s, then "
                f"{getattr(self.then, 'spec', 'a trajectory')}")

    def __call__(self, t, derivative: int = 0) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        after = np.asarray(self.then(t - self.duration, derivative), dtype=float)
        if derivative:
            return np.where(t < self.duration, 0.0, after)
        tc = self.contact_time
        ramp = np.where(t < tc, self.assumed_stiffness * self.speed, self.press_rate) * (t - tc)
        return np.where(t < self.duration, ramp, after)


def read_trajectory(path, *, units=None, columns=None) -> TabulatedTrajectory:
    """A :class:`TabulatedTrajectory` from a CSV, HDF5 or npy table with
    ``time`` [s] and ``force`` [N] columns (:func:`piezocantilever.io.read_table`;
    ``columns`` maps them to other headers, e.g. ``"time=t [ms],force=F [nN]"``).

    Raises
    ------
    InputError
        A column is missing, a cell is not finite, or time does not increase.
    """
    table = read_table(path, TRAJECTORY, units=units, columns=columns)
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
