"""The control study of the paper's section IV (Fig. 4): force tracking on a
5 N/m spring with the PRC-400 preset, stage hysteresis and sensor noise on,
over trajectories x controllers x force feedbacks, with the true force's
tracking figures. Grid, figures and error windows: docs/theory.md section 8.9.
"""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np

from .. import presets
from . import write_outputs

__all__ = ["TRAJECTORIES", "run", "run_case"]

# name -> (spec, duration [s], metrics start [s]); quick durations in brackets
TRAJECTORIES = {
    "step": ("step:100e-9:0.005", 0.1, 0.0),
    "ramp": ("ramp:10e-9:500e-9:0.1", 0.12, 0.02),
    "sine": ("sine:245e-9:10:255e-9", 0.22, 0.02),
}
QUICK_DURATION = {"step": 0.05, "ramp": 0.12, "sine": 0.12}
CONTROLLERS = ("mrcpe", "pi")
ESTIMATORS = ("kalman", "lpm")


def run_case(sensor, *, trajectory: str, controller: str, estimator: str, quick: bool,
             seed: int = 0):
    """One run of the grid: (LoopResult, metrics dict)."""
    from ..control import Acquisition, Numerics, Spring, Stage, simulate_loop
    spec, duration, start = TRAJECTORIES[trajectory]
    r = simulate_loop(sensor, sample=Spring(5.0), trajectory=spec,
                      duration=QUICK_DURATION[trajectory] if quick else duration,
                      controller=controller, estimator=estimator, stage=Stage(),
                      acquisition=Acquisition(rate_hz=100e3),
                      numerics=Numerics(plant_modes=8, estimator_modes=4), seed=seed)
    m = r.to_dict(start=start)
    m.pop("tracking")  # its figures are the row's own; its warnings stay
    w = r.t >= start
    fd, ft = r["desired_force"][w], r["true_force"][w]
    m["gain_true_over_desired"] = float(fd @ ft / (fd @ fd))
    # the last 10 % of the run: where a static error has settled
    tail = r.t >= 0.9 * r.t[-1]
    m["final_true_over_desired"] = float(np.mean(r["true_force"][tail])
                                         / np.mean(r["desired_force"][tail]))
    return r, m


def _line(traj: str, label: str, m: dict) -> str:
    """One progress line of a run of the grid."""
    st = m["settling_time_s"]
    return (f"[control] {traj:5s} {label:12s} rms {m['rms_error_n'] * 1e9:7.3f} nN"
            f" ({100 * (m['rms_error_relative'] or 0):6.2f} %), max "
            f"{m['max_error_n'] * 1e9:7.2f} nN, gain {m['gain_true_over_desired']:.4f}"
            + (f", settling {st * 1e3:.3g} ms" if st is not None else ""))


def _table(rows: list) -> dict:
    """The columns of ``control_table.csv``, one row per run."""
    def col(key):
        return [r[key] for r in rows]
    return {
        "trajectory": np.array(col("trajectory"), dtype=str),
        "controller": np.array([r["label"].split("+")[0] for r in rows], dtype=str),
        "estimator": np.array([r["label"].split("+")[1] for r in rows], dtype=str),
        **{k: col(k) for k in ("rms_error_n", "max_error_n", "rms_error_relative",
                               "gain_true_over_desired", "final_true_over_desired")},
        "settling_time_s": [np.nan if v is None else v for v in col("settling_time_s")],
        "command_rate_rms_v_per_s": col("command_rate_rms_v_per_s"),
        "command_range_v": col("command_range_v"),
        "saturated": np.array([str(bool(v)) for v in col("saturated")], dtype=str),
    }


def _summary(rows: list, *, quick: bool) -> dict:
    """The study's JSON-ready figures: PI over MRC-PE, the MRC-PE + Kalman
    figures and the LPM-based loop's gains."""
    by = {(r["trajectory"], r["label"]): r for r in rows}

    def per(label: str, key: str) -> dict:
        return {t: by[(t, label)][key] for t in TRAJECTORIES}
    ratio = {f"{t}_{e}": by[(t, f"pi+{e}")]["rms_error_n"] / by[(t, f"mrcpe+{e}")]["rms_error_n"]
             for t in TRAJECTORIES for e in ESTIMATORS}
    return {"runs": rows, "pi_over_mrcpe_rms": ratio,
            "mrcpe_kalman_relative_rms": per("mrcpe+kalman", "rms_error_relative"),
            "mrcpe_kalman_step_settling_s": by[("step", "mrcpe+kalman")]["settling_time_s"],
            "lpm_gain_true_over_desired": per("mrcpe+lpm", "gain_true_over_desired"),
            "lpm_final_true_over_desired": per("mrcpe+lpm", "final_true_over_desired"),
            "quick": quick}


def run(out_dir: Path, *, quick: bool, progress) -> dict:
    """Run the grid, write ``control_table.csv`` and one figure per trajectory."""
    from ..plotting import plot_loop_comparison
    sensor = presets.prc400()
    rows = []
    for traj in TRAJECTORIES:
        runs = {}  # every controller and estimator on the trajectory
        for ctrl, est in itertools.product(CONTROLLERS, ESTIMATORS):
            label = f"{ctrl}+{est}"
            runs[label], m = run_case(sensor, trajectory=traj, controller=ctrl, estimator=est,
                                      quick=quick)
            rows.append(dict(m, trajectory=traj, label=label))
            progress(_line(traj, label, rows[-1]))
        write_outputs(out_dir, figures={
            f"tracking_{traj}.png": plot_loop_comparison(
                runs, title=f"{traj}: true force, 5 N/m spring, hysteresis and noise on"),
            f"loop_{traj}_mrcpe_kalman.png": runs["mrcpe+kalman"].plot()})
    write_outputs(out_dir, {"control_table.csv": _table(rows)})
    return _summary(rows, quick=quick)
