"""The paper's Fig. 6: steady-state voltage against tip force, LPM against
DPM-1..4 (classical form, the paper's DPM-i), judged against the exact PDE,
with synthetic "experiment" points and a force-step check of each model's
static gain (docs/theory.md section 5.5).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import presets
from ..io.naming import label_key
from ..models import dpm, exact_frequency_response, lpm
from ..parameters import Sensor
from ..readout.noise import bridge_johnson_density
from ..results import Result
from . import write_outputs

__all__ = ["Fig6Result", "fig6", "run"]

N_SERIES = 3  # synthetic experiment series, one marker each in the figure


@dataclass(frozen=True)
class Fig6Result(Result):
    """Steady-state voltage against force.

    ``voltage`` maps a model name to an array of shape (n_force,) [V];
    ``slopes`` to its V/f [V/N]; ``errors`` to (slope / exact slope - 1).
    ``experiments`` holds (n_series, n_points) synthetic measured voltages at
    ``experiment_forces``; ``experiment_slopes`` their least-squares slopes
    through the origin with standard errors [V/N].
    """

    force: np.ndarray  # (n_force,) [N]
    voltage: dict
    slopes: dict
    errors: dict
    experiment_forces: np.ndarray  # (n_points,) [N]
    experiments: np.ndarray  # (n_series, n_points) [V]
    experiment_slopes: np.ndarray  # (n_series, 2): slope, standard error [V/N]
    noise_bandwidth_hz: float
    noise_rms_v: float
    step_time: np.ndarray  # (n_time,) [s]
    step_response: dict  # model name -> (n_time,) voltage for a step of step_force [V]
    step_force: float  # [N]

    def columns(self) -> dict:
        """Force and each model's steady-state voltage (fig6_data.csv)."""
        return {"force_n": self.force,
                **{f"voltage_{label_key(k)}_v": v for k, v in self.voltage.items()}}

    def slope_table(self) -> dict:
        """Each model's V/f and its error against the exact model, one row per model."""
        names = list(self.slopes)
        return {"model": np.array(names, dtype=str),
                "slope_v_per_n": np.array([self.slopes[k] for k in names]),
                "error_vs_exact": np.array([self.errors[k] for k in names])}

    def experiment_table(self) -> dict:
        """The synthetic experiments' forces and voltages, one column per series."""
        return {"force_n": self.experiment_forces,
                **{f"series{i + 1}_v": v for i, v in enumerate(self.experiments)}}

    def to_dict(self) -> dict:
        return {"slopes_v_per_n": self.slopes, "errors_vs_exact": self.errors,
                "experiment_slopes_v_per_n": self.experiment_slopes[:, 0].tolist(),
                "experiment_slope_se_v_per_n": self.experiment_slopes[:, 1].tolist(),
                "noise_bandwidth_hz": self.noise_bandwidth_hz, "noise_rms_v": self.noise_rms_v,
                "step_final_over_gain": {k: float(v[-1] / (self.slopes[k] * self.step_force))
                                         for k, v in self.step_response.items()}}

    def plot(self, **options):
        from ..plotting import plot_fig6
        return plot_fig6(self, **options)


def fig6(sensor: Sensor, *, max_force: float = 1e-6, n_force: int = 51,
         n_modes: int = 4, bandwidth_hz: float = 1e3, n_points: int = 11,
         seed: int = 2008, step_force: float = 100e-9) -> Fig6Result:
    """The Fig. 6 study for ``sensor``: ``n_force`` forces from 0 to
    ``max_force`` [N], DPM-1 .. DPM-``n_modes``, synthetic experiments of
    ``n_points`` forces in a ``bandwidth_hz`` measurement band with noise
    seeded by ``seed``, and a ``step_force`` [N] step."""
    force = np.linspace(0.0, max_force, n_force)
    exact = float(exact_frequency_response(sensor, [0.0])[0].real)
    models = {"LPM": lpm(sensor),
              **{f"DPM-{n}": dpm(sensor, n, form="classical") for n in range(1, n_modes + 1)}}
    slopes = {"exact": exact, **{k: m.sensitivity() for k, m in models.items()}}
    voltage = {k: s * force for k, s in slopes.items()}
    errors = {k: s / exact - 1 for k, s in slopes.items()}

    rng = np.random.default_rng(seed)
    sigma = bridge_johnson_density(sensor) * np.sqrt(bandwidth_hz)
    fx = np.linspace(max_force / (n_points - 1), max_force, n_points - 1)
    fx = np.concatenate([[max_force / (4 * (n_points - 1))], fx])
    exps = exact * fx[None, :] + sigma * rng.standard_normal((N_SERIES, len(fx)))
    # least squares through the origin: slope = sum(f v) / sum(f^2), se = sigma / ||f||
    sl = exps @ fx / (fx @ fx)
    resid = exps - sl[:, None] * fx[None, :]
    se = np.sqrt((resid ** 2).sum(1) / (len(fx) - 1)) / np.sqrt(fx @ fx)
    # step responses: settle to the static gain (damping of the config)
    w1 = 2 * np.pi * models["DPM-1"].modes.frequencies_hz[0]
    t_end = min(12.0 / (sensor.damping.zeta(1)[0] * w1), 5e-2)
    dt = 2 * np.pi / w1 / 40
    t = np.arange(int(t_end / dt) + 1) * dt
    steps = {k: m.simulate(t, force=np.full(len(t), step_force))["voltage"]
             for k, m in models.items()}
    return Fig6Result(force=force, voltage=voltage, slopes=slopes, errors=errors,
                      experiment_forces=fx, experiments=exps,
                      experiment_slopes=np.column_stack([sl, se]),
                      noise_bandwidth_hz=bandwidth_hz, noise_rms_v=sigma,
                      step_time=t, step_response=steps, step_force=step_force)


def run(out_dir: Path, *, quick: bool = False, progress=print) -> dict:
    """Write fig6.png, fig6_data.csv, fig6_slopes.csv; return the slope table."""
    res = fig6(presets.prc400(), n_force=11 if quick else 51)
    write_outputs(out_dir, {"fig6_data.csv": res.columns(), "fig6_slopes.csv": res.slope_table(),
                            "fig6_experiments.csv": res.experiment_table()},
                  {"fig6.png": res.plot()})
    for k in res.slopes:
        progress(f"  {k:>6}: {res.slopes[k]:9.2f} V/N  {res.errors[k]:+.3%}")
    return res.to_dict()
