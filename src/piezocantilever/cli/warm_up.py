"""``piezocantilever warm-up``: compile every simulation kernel once.

numba compiles each kernel on its first call and keeps it in its disk cache
(``cache=True``); this command pays that up front, running each public path
that calls a kernel on a tiny job, with a progress bar.
"""

from __future__ import annotations

import time
import warnings

import numpy as np

from .common import add_output_arguments, command, conclude


def _simulation() -> None:
    from .. import presets
    from ..models import dpm
    model = dpm(presets.prc400(), 2)
    t = np.arange(64) * 1e-7
    model.simulate(t, force=np.ones(64) * 1e-9, outputs=["voltage"])


def _dense_simulation() -> None:
    from ..kernels.modal import Simulator
    Simulator(Ad=0.5 * np.eye(2), Bd=np.ones((2, 1)), C=np.ones((1, 2)), D=np.zeros((1, 1)),
              method="dense").run(np.ones((1, 4)))


def _estimators() -> None:
    from .. import presets
    from ..estimation import make_estimator
    sensor = presets.prc400()
    v, b = np.zeros(16), np.zeros(16)
    for name in ("kalman", "observer"):
        est = make_estimator(name, sensor, dt=1e-6, warn_nyquist=False)
        est.update_many(v, b)
        est.update(0.0, 0.0)


def _observers() -> None:
    from ..estimation.observer import LevantDifferentiator, VariableStructureObserver
    q = np.zeros(16)
    VariableStructureObserver(dt=1e-6, k0=1.0, k1=1.0, k2=1.0).update_many(q)
    LevantDifferentiator(dt=1e-6, lipschitz=1.0).update_many(q)


def _closed_loop() -> None:
    from .. import presets
    from ..control import Numerics, Spring, simulate_loop
    from ..kernels.loop import bouc_wen_jump, solve_contact
    solve_contact(0, 1.0, 0.0, 1e-9, 0.0, 1.0, 0.0)
    bouc_wen_jump(0.0, 1.0, 1.0, 1.0, 1.0)
    for engine in ("compiled", "python"):  # the python engine calls the loop's steps
        simulate_loop(presets.prc400(), sample=Spring(5.0), trajectory="step:1e-9",
                      duration=2e-4, estimator="kalman",
                      numerics=Numerics(plant_modes=2, estimator_modes=2, engine=engine))


def _characterization() -> None:
    from ..characterization import FitOptions, identify_arrays
    # a Hertz contact on a drifting baseline, approach and retract, long
    # enough for the block means: every stage runs, so every kernel of
    # kernels.indentation and kernels.regression is compiled
    rng = np.random.default_rng(0)
    a = np.r_[np.linspace(0.0, 4e-6, 2100), np.linspace(4e-6, 0.0, 2100)]
    f = 4e3 / 3 * np.sqrt(5e-6) * np.maximum(a - 2.4e-6, 0.0) ** 1.5
    f += 1e-14 * np.arange(a.size) + rng.normal(0.0, 1e-13, a.size)
    for model in ("hertz", "sneddon-sphere"):  # a power law and a law that is not one
        identify_arrays(FitOptions(model=model, tip_radius=5e-6), force=f, advance=a,
                        cantilever_stiffness=0.02, t=np.arange(a.size) * 1e-3)


# (what it compiles, the tiny job that does it), in the order they run
JOBS = (("simulation", _simulation), ("dense simulation", _dense_simulation),
        ("estimators", _estimators), ("observers", _observers),
        ("closed loop", _closed_loop), ("characterization", _characterization))


def warm_up(*, report=None) -> float:
    """Run every job of :data:`JOBS` (compiling or loading every kernel they call),
    calling ``report(name)`` as each ends; returns the seconds it took."""
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the tiny jobs' own warnings (sampling rates)
        for name, job in JOBS:
            job()
            if report is not None:
                report(name)
    return time.perf_counter() - t0


def register(sub) -> None:
    p = command(sub, "warm-up", run, config=False, help="compile every simulation kernel once "
                                                        "(numba's disk cache), so that no later "
                                                        "command waits for it")
    add_output_arguments(p, out=None)


def run(args) -> int:
    from ..kernels import filters, indentation, jit, lanes, loop, observers, regression  # noqa: F401
    from ..progress import progress
    with progress(total=len(JOBS), desc="warm-up", unit="job") as bar:
        def done(name: str) -> None:
            bar.set_postfix_str(name)
            bar.update(1)
        seconds = warm_up(report=done)
    entries = jit.ENTRIES
    compiled = [k.__name__ for k in entries if sum(k.stats.cache_misses.values())]
    loaded = [k.__name__ for k in entries if sum(k.stats.cache_hits.values())]
    body = {"kernels": [k.__name__ for k in entries], "compiled": compiled, "loaded": loaded,
            "seconds": round(seconds, 3), "jobs": [name for name, _ in JOBS]}
    return conclude(args, body, text=lambda: print(
        f"{len(entries)} kernels ready in {seconds:.1f} s ({len(compiled)} compiled, "
        f"{len(loaded)} loaded from numba's cache)"))
