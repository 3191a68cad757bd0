"""The result protocol (piezocantilever.results): every public result class
of the package speaks it, found by walking the package, and results built
here return a dict that is strict JSON, equal-length columns, a frame with
those columns and a figure."""

from __future__ import annotations

import importlib
import inspect
import json
import pkgutil
import shutil

import numpy as np
import pytest

import piezocantilever
from piezocantilever import presets
from piezocantilever.results import Result

# names that mark a class as a result of a computation
_RESULT_NAMES = ("Result", "Budget", "Report", "Identification", "Tradeoff", "Resolution",
                 "ModeSet", "ModalCoefficients")


def _result_classes():
    found = {}
    for info in pkgutil.walk_packages(piezocantilever.__path__, "piezocantilever."):
        if ".cli" in info.name or ".plotting" in info.name:
            continue
        mod = importlib.import_module(info.name)
        for name, cls in inspect.getmembers(mod, inspect.isclass):
            if cls.__module__ != mod.__name__ or name.startswith("_") or cls is Result:
                continue
            if issubclass(cls, Result) or name.endswith(_RESULT_NAMES):
                found[f"{info.name}.{name}"] = cls
    return found


CLASSES = _result_classes()


def test_the_walk_finds_the_results():
    names = {k.rsplit(".", 1)[1] for k in CLASSES}
    assert {"SimulationResult", "EstimationResult", "LoopResult", "SweepResult",
            "NoiseBudget", "CalibrationResult", "Identification"} <= names


@pytest.mark.parametrize("qualname", sorted(CLASSES))
def test_every_result_has_the_four_methods(qualname):
    cls = CLASSES[qualname]
    assert issubclass(cls, Result), f"{qualname} does not derive from Result"
    for method in ("to_dict", "columns", "plot"):
        assert getattr(cls, method) is not getattr(Result, method), \
            f"{qualname}.{method} is not implemented"
    assert callable(getattr(cls, "to_frame"))


def _check(result):
    pd = pytest.importorskip("pandas")
    doc = json.loads(result.to_json())
    assert doc["version"]["package"] == piezocantilever.__version__
    cols = result.columns()
    lengths = {len(np.asarray(v)) for v in cols.values()}
    assert len(lengths) <= 1, f"columns of unequal length: {lengths}"
    frame = result.to_frame()
    from piezocantilever.io.tables import column_name
    units = result.column_units()
    assert isinstance(frame, pd.DataFrame) and list(frame.columns) == [
        column_name(k, units.get(k)) for k in cols]
    import matplotlib.figure
    fig = result.plot()
    assert isinstance(fig, matplotlib.figure.Figure) and fig.axes
    import matplotlib.pyplot as plt
    plt.close(fig)


def test_study_results():
    from piezocantilever.studies.bode import bode
    from piezocantilever.studies.convergence import convergence
    from piezocantilever.studies.fig6 import fig6
    sensor = presets.prc400()
    for r in (bode(sensor, n_freq=40, n_modes=2), convergence(sensor, n_max=3, n_freq=20),
              fig6(sensor, n_force=5, n_modes=2)):
        _check(r)


def test_simulation_and_noise_results():
    from piezocantilever.models import dpm
    from piezocantilever.readout.noise import NoiseModel, noise_budget
    m = dpm(presets.prc400(), 2)
    t = np.arange(500) * 1e-7
    _check(m.simulate(t, force=np.full(500, 1e-7)))
    _check(noise_budget(presets.prc400(), NoiseModel(), np.logspace(0, 4, 50)))


def test_estimation_and_batch_results():
    from piezocantilever.estimation import estimate_force
    from piezocantilever.models import dpm, simulate_many
    sensor = presets.prc400()
    m = dpm(sensor, 2)
    dt = 1e-6
    t = np.arange(2000) * dt
    sim = m.simulate(t, force=np.full(t.shape, 1e-7))
    _check(estimate_force("kalman", sensor, t=t, voltage=sim["voltage"], warn_nyquist=False))
    u = np.zeros((2, 2, t.shape[0]))
    u[0, 1] = 1e-7  # inputs [base_acceleration, force]
    _check(simulate_many(m, t, u))


@pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler 'cc' on this machine")
def test_export_results(tmp_path):
    from piezocantilever.export import design_estimator, export, verify
    d = design_estimator(presets.prc400(), estimator="kalman", n_modes=2, rate_hz=100e3)
    r = export(d, out=tmp_path / "e", n_samples=400)
    _check(r)
    rep = verify(tmp_path / "e", batches=1, steps_per_batch=100, run_check=False)
    assert rep.max_rel_error <= 1e-12
    _check(rep)
