"""Test vectors of an export: a representative record of the step's inputs and
the outputs Python computes for them (docs/theory.md section 14.6). The
estimator's and the controller's records and the CSV they are written as are
specified in docs/theory.md section 14.9; their length in section 14.7.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np

from ..control import Faults, simulate_loop
from ..errors import ExportError, InputError
from ..io import Column, Schema, read_table
from ..io.tables import write_csv
from ..models import dpm
from ..readout.noise import bridge_johnson_density
from ..validation import integer
from .manifest import step_columns
from .realization import Design

__all__ = ["TestTrajectory", "estimator_record", "controller_record", "record",
           "record_length", "write_vectors", "read_vectors", "N_SAMPLES", "MAX_SAMPLES",
           "TIME_CONSTANTS"]

N_SAMPLES = 4000  # shortest test record
MAX_SAMPLES = 200_000  # longest test record (about 40 MB of CSV for a controller)
TIME_CONSTANTS = 5.0  # the record spans this many time constants of the slowest pole


def record_length(design: Design, *, n: int | None = None) -> dict:
    """How long the test record is, and whether it shows the slowest pole
    (docs/theory.md section 14.7): ``TIME_CONSTANTS`` time constants
    1 / (1 - |p|) of the slowest pole of the recursions the step runs (the
    criterion's figures, ``design.info["single_precision"]``), at least
    ``N_SAMPLES`` and at most ``MAX_SAMPLES`` samples, unless ``n`` is given.

    Returns
    -------
    dict
        ``samples``; ``slowest_pole_margin`` 1 - |p| and ``slowest_recursion``;
        ``samples_needed`` TIME_CONSTANTS / (1 - |p|); ``covers_slowest_pole``;
        ``message``.
    """
    per = design.info.get("single_precision", {}).get("recursions", {})
    margins = {k: v["margin"] for k, v in per.items()}
    slowest = min(margins, key=margins.get) if margins else None
    m = margins[slowest] if slowest else 1.0
    need = math.inf if m <= 0 else math.ceil(TIME_CONSTANTS / m)
    n = int(min(max(need, N_SAMPLES), MAX_SAMPLES)) if n is None else \
        integer(n, where="n_samples", lo=10, error=ExportError)
    covers = bool(n >= need)
    msg = (f"the test record holds {int(n)} samples, {n * m:.3g} time constants of the "
           f"slowest pole ({slowest}: 1 - |p| = {m:.3g})")
    if not covers:
        msg += (f"; showing its rounding error takes {need:.3g} samples: the verification "
                "covers this record only")
    return {"samples": int(n), "slowest_recursion": slowest, "slowest_pole_margin": m,
            "samples_needed": float(need), "time_constants": TIME_CONSTANTS,
            "covers_slowest_pole": covers, "message": msg}


def _raised(t, t0, w, d):
    """0 -> 1 raised-cosine edge over [t0, t0 + w], or its d-th derivative."""
    x = np.clip((t - t0) / w, 0.0, 1.0)
    if d == 0:
        return 0.5 * (1 - np.cos(math.pi * x))
    a = math.pi / w
    edge = 0.5 * a * np.sin(math.pi * x) if d == 1 else 0.5 * a * a * np.cos(math.pi * x)
    return np.where((t > t0) & (t < t0 + w), edge, 0.0)


class TestTrajectory:
    """The controller record's desired force f_d(t) [N] (docs/theory.md section 14.9).

    ``trajectory(t, derivative)`` for derivative 0, 1, 2 [N, N/s, N/s^2], as
    :func:`~piezocantilever.control.simulate_loop` calls it. Over a record
    of length T: a rise to 100 nN over [0.05 T, 0.15 T]; from 0.25 T a
    30 nN sine at min(200 Hz, 10 / T); a 12 uN step up at 0.6 T (rise 0.005 T),
    beyond the stage's reach, and back at 0.9 T.
    """

    kind = "export-test"
    spec = "export test record: rise to 100 nN, 30 nN sine, 12 uN step up and back"
    __test__ = False  # not a pytest class

    def __init__(self, duration: float) -> None:
        self.T = float(duration)
        self.args = ()

    def __call__(self, t, derivative: int = 0):
        t, T, d = np.asarray(t, dtype=float), self.T, derivative
        w = 2 * math.pi * min(200.0, 10.0 / T)
        ph = w * (t - 0.25 * T)
        sine = [np.sin(ph), w * np.cos(ph), -w * w * np.sin(ph)][d]
        f = 100e-9 * _raised(t, 0.05 * T, 0.1 * T, d) + np.where(t >= 0.25 * T, 30e-9 * sine, 0.0)
        return f + 12e-6 * (_raised(t, 0.6 * T, 0.005 * T, d) - _raised(t, 0.9 * T, 0.005 * T, d))


def estimator_record(design: Design, *, n: int = N_SAMPLES, seed: int = 7) -> dict:
    """Inputs and Python outputs of an estimator export (docs/theory.md section 14.9).

    Returns
    -------
    dict of str -> ndarray, each of shape (n,)
        ``time_s``, the input columns, ``force_estimate_n``.
    """
    sensor, dt = design.sensor, design.dt
    T, t, fs = n * dt, np.arange(n) * dt, 1.0 / dt
    wb = 2 * math.pi * min(2e3, fs / 50)
    S, A = 20e-9 * (1 - np.cos(wb * t)), 20e-9 * wb ** 2 * np.cos(wb * t)
    wsin = 2 * math.pi * min(5e3, fs / 20)
    pulse = (t >= 0.7 * T) & (t <= 0.75 * T)
    f = (100e-9 * _raised(t, 0.1 * T, 0.02 * T, 0)
         + np.where(t >= 0.3 * T, 30e-9 * np.sin(wsin * (t - 0.3 * T)), 0.0)
         + np.where(pulse, 2e-6 * np.sin(math.pi * (t - 0.7 * T) / (0.05 * T)), 0.0))
    truth = dpm(sensor, design.options.get("n_modes", 4) + 4, form="static-correction")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        V = truth.simulate(t, force=f, base_acceleration=A)["voltage"]
    rng = np.random.default_rng(seed)
    V = V + rng.standard_normal(n) * bridge_johnson_density(sensor) * math.sqrt(0.5 / dt)
    vmax = abs(truth.sensitivity()) * 1e-6
    V = np.clip(V, -vmax, vmax)
    base = S + rng.standard_normal(n) * 0.1e-9 if design.base_input == "position" else \
        A + rng.standard_normal(n) * 1e-3
    for signals, at, width in (((V,), 0.4, 10), ((base,), 0.55, 3), ((V, base), 0.6, 1)):
        for x in signals:
            x[int(at * n):int(at * n) + width] = np.nan
    est = design.estimator_object
    est.reset()
    out = np.array([est.update(vk, bk) for vk, bk in zip(V, base)])
    est.reset()
    cols = [c for c, _ in step_columns(design.kind, design.base_input)[0]]
    return {"time_s": t, cols[0]: V, cols[1]: base, "force_estimate_n": out}


def controller_record(design: Design, *, n: int = N_SAMPLES,
                      seed: int = 11) -> tuple[dict, object]:
    """Inputs and the loop's outputs of a controller export (docs/theory.md section 14.9).

    Returns
    -------
    (dict of str -> ndarray (n,), LoopResult)
        ``time_s``, the five input columns, ``force_estimate_n``,
        ``stage_command_v``; and the loop run they come from.
    """
    dt = design.dt
    T = n * dt
    traj = TestTrajectory(T)
    faults = Faults(dropouts=((0.3 * T, 0.3 * T + 20 * dt), (0.62 * T, 0.62 * T + 5 * dt)),
                    dropout_sensor="both")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = simulate_loop(design.sensor, trajectory=traj, duration=T, faults=faults,
                            seed=seed, **design.loop)
    design.estimator_object.reset()
    return columns_from_loop(res, traj, dropout_sensor="both"), res


def columns_from_loop(res, trajectory, *, dropout_sensor: str) -> dict:
    """The controller's inputs and outputs as a loop run saw and produced them.

    ``dropout_sensor`` is the run's ``Faults.dropout_sensor``: which measured
    signal to set to NaN where the loop flagged a dropout.
    """
    t, drop = res.t, res["dropout"] > 0
    v, a = res["voltage_measured"].copy(), res["base_measured"].copy()
    v[drop & (dropout_sensor in ("voltage", "both"))] = np.nan
    a[drop & (dropout_sensor in ("position", "both"))] = np.nan
    return {"time_s": t, "voltage_v": v, "stage_position_m": a,
            **{c: np.asarray(trajectory(t, d), float) for d, c in enumerate((
                "desired_force_n", "desired_force_rate_n_per_s",
                "desired_force_accel_n_per_s2"))},
            "force_estimate_n": res["estimated_force"].copy(),
            "stage_command_v": res["stage_command"].copy()}


def record(design: Design, *, n: int = N_SAMPLES) -> dict:
    """The test record of ``design``: :func:`estimator_record` or the
    columns of :func:`controller_record`."""
    if design.kind == "estimator":
        return estimator_record(design, n=n)
    return controller_record(design, n=n)[0]


def write_vectors(path, columns: dict) -> Path:
    """Write the columns as CSV (docs/theory.md section 14.9) through the project's CSV
    writer (:func:`piezocantilever.io.tables.write_csv`); returns the path."""
    return write_csv(path, {c: np.asarray(v, dtype=float) for c, v in columns.items()})


def read_vectors(path, names) -> dict:
    """The columns ``names`` of a ``test_vectors.csv``, read back through
    :func:`piezocantilever.io.read_table`: name -> float array (NaN kept).

    Raises
    ------
    ExportError
        The file cannot be read or lacks one of the columns.
    """
    # the names carry their unit suffix already: read as written
    schema = Schema("test vectors", tuple(Column(n, "") for n in names), min_rows=1)
    try:
        return dict(read_table(path, schema).columns)
    except InputError as exc:
        raise ExportError(str(exc)) from None
