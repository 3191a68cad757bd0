"""Convergence of DPM-n to the exact PDE solution, for both forms: the static
V/f error, and the frequency-response error below the n-th mode
(docs/theory.md sections 3 and 3.7, which states the comparison's set-up).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import presets
from ..models import FORMS, dpm, exact_frequency_response
from ..parameters import Sensor
from ..results import Result
from . import write_outputs

__all__ = ["ConvergenceResult", "convergence", "run"]


@dataclass(frozen=True)
class ConvergenceResult(Result):
    """Errors of DPM-n, arrays of shape (n_max,) per form (keys of FORMS)."""

    n: np.ndarray  # (n_max,) mode counts 1..n_max
    static_error: dict  # form -> (n_max,) relative V/f error
    frf_error: dict  # form -> (n_max,) max |G_n - G| / |G(0)| below f_n / 2

    def columns(self) -> dict:
        """Mode count and each form's static and frequency-response errors."""
        return {"modes": self.n, **{f"{kind}_error_{f.replace('-', '_')}": err[f]
                                    for kind, err in (("static", self.static_error),
                                                      ("frf", self.frf_error)) for f in FORMS}}

    def to_dict(self) -> dict:
        return {kind: {f.replace("-", "_"): v.tolist() for f, v in err.items()}
                for kind, err in (("static_error", self.static_error),
                                  ("frf_error", self.frf_error))}

    def plot(self, **options):
        from ..plotting import plot_convergence
        return plot_convergence(self, **options)


def convergence(sensor: Sensor, *, n_max: int = 20, n_freq: int = 200) -> ConvergenceResult:
    """Static and dynamic errors of DPM-1 .. DPM-``n_max`` in both forms."""
    undamped = sensor.with_damping(1e12)
    exact0 = float(exact_frequency_response(undamped, [0.0])[0].real)
    ns = np.arange(1, n_max + 1)
    static = {f: np.empty(n_max) for f in FORMS}
    frf = {f: np.empty(n_max) for f in FORMS}
    for i, n in enumerate(ns):
        models = {f: dpm(undamped, int(n), form=f) for f in FORMS}
        fn = models["classical"].modes.frequencies_hz[-1]
        freq = np.logspace(2, np.log10(fn / 2), n_freq)
        ex = exact_frequency_response(undamped, freq)
        for f, m in models.items():
            static[f][i] = m.sensitivity() / exact0 - 1
            frf[f][i] = np.max(np.abs(m.frequency_response(freq) - ex)) / abs(exact0)
    return ConvergenceResult(n=ns, static_error=static, frf_error=frf)


def run(out_dir: Path, *, quick: bool = False, progress=print) -> dict:
    res = convergence(presets.prc400(), n_max=8 if quick else 20,
                      n_freq=40 if quick else 200)
    write_outputs(out_dir, {"convergence.csv": res.columns()}, {"convergence.png": res.plot()})
    return res.to_dict()
