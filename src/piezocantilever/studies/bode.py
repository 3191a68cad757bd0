"""Bode plot of the force-to-voltage response: DPM-1..4 (classical form),
the LPM and the exact PDE, 1 kHz to 1 MHz.

The DPM and LPM carry the config's modal damping (zeta = 1/(2Q)); the exact
curve uses the hysteretic loss factor eta = 1/Q_1, which matches the first
mode's peak.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import presets
from ..io.naming import label_key
from ..models import dpm, exact_frequency_response, lpm
from ..parameters import Sensor
from ..results import Result
from . import write_outputs

__all__ = ["BodeResult", "bode", "run"]


@dataclass(frozen=True)
class BodeResult(Result):
    """``response`` maps a model name to G(i 2 pi f) in V/N, shape (n_freq,);
    ``loss_factor`` is the hysteretic loss factor eta of the exact curve
    (docs/theory.md section 9.2), which the figure states."""

    freq_hz: np.ndarray  # (n_freq,)
    response: dict
    loss_factor: float | None = None  # eta of the "exact" response [-]

    def columns(self) -> dict:
        """Frequency, and each model's magnitude [V/N] and unwrapped phase [rad]."""
        cols = {"frequency_hz": self.freq_hz}
        for k, g in self.response.items():
            cols[f"magnitude_{label_key(k)}_v_per_n"] = np.abs(g)
            cols[f"phase_{label_key(k)}_rad"] = np.unwrap(np.angle(g))
        return cols

    def max_error_below(self, f_hz: float) -> dict:
        """Each model's largest |G / G_exact - 1| below ``f_hz``."""
        ex = self.response["exact"]
        band = self.freq_hz < f_hz
        return {k: float(np.max(np.abs(g / ex - 1)[band]))
                for k, g in self.response.items() if k != "exact"}

    def to_dict(self) -> dict:
        return {"loss_factor": self.loss_factor,
                "max_rel_error_below_150khz": self.max_error_below(150e3)}

    def plot(self, **options):
        from ..plotting import plot_bode
        return plot_bode(self, **options)


def bode(sensor: Sensor, *, f_min: float = 1e3, f_max: float = 1e6, n_freq: int = 800,
         n_modes: int = 4) -> BodeResult:
    """Force-to-voltage responses of the LPM, DPM-1..n and the exact model."""
    f = np.logspace(np.log10(f_min), np.log10(f_max), n_freq)
    eta = 2 * float(sensor.damping.zeta(1)[0])  # 1 / Q_1: the first peak of the modal models
    resp = {"exact": exact_frequency_response(sensor, f, loss_factor=eta),
            "LPM": lpm(sensor).frequency_response(f),
            **{f"DPM-{n}": dpm(sensor, n, form="classical").frequency_response(f)
               for n in range(1, n_modes + 1)}}
    return BodeResult(freq_hz=f, response=resp, loss_factor=eta)


def run(out_dir: Path, *, quick: bool = False, progress=print) -> dict:
    res = bode(presets.prc400(), n_freq=200 if quick else 800)
    write_outputs(out_dir, {"bode.csv": res.columns()}, {"bode.png": res.plot()})
    return {"max_rel_error_below_f2": res.max_error_below(150e3)}
