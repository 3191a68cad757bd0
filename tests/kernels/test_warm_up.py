"""The warm-ups (``piezocantilever.kernels.WARM_UP``) compile each kernel for
the one signature the package's own calls use, although they build their
tiny jobs from the kernel modules' records alone (no sensor, no estimator
design): a call whose argument types differed would compile a second time,
in the user's process, which is what the background compilation is there
to avoid.

The types are those numba infers (``numba.typeof``) for the arguments of
every call of a kernel from Python; the calls run interpreted here, so
nothing is compiled."""

import numba
import numpy as np
import pytest

from piezocantilever import presets
from piezocantilever.control import (Acquisition, Faults, Hertz, KelvinVoigt, Spring, Stage,
                                     simulate_loop)
from piezocantilever.estimation import make_estimator
from piezocantilever.kernels import WARM_UP, _lazy, kernels_of
from piezocantilever.models import dpm

pytestmark = pytest.mark.filterwarnings("ignore::piezocantilever.estimation.NyquistWarning")


def signatures(monkeypatch, job) -> dict:
    """kernel name -> the set of argument types of its calls from Python in ``job()``."""
    seen = {}

    def call(self, *args, work=1.0):
        seen.setdefault(self.__name__, set()).add(tuple(numba.typeof(a) for a in args))
        return self.python(*args)
    with monkeypatch.context() as m:
        m.setattr(_lazy.Kernel, "__call__", call)
        job()
    return seen


def _estimators():
    rng = np.random.default_rng(1)
    for sensor in (presets.prc400(), presets.prc400().with_cantilever(tip_mass=2e-10)):
        for method, opts in (("kalman", {}), ("kalman", {"force_model": "integrated-random-walk"}),
                             ("inverse", {}), ("lpm", {}), ("observer", {})):
            yield sensor, method, opts, rng


def _batch():
    for sensor, method, opts, rng in _estimators():
        est = make_estimator(method, sensor, dt=1e-6, n_modes=3, **opts)
        v = 1e-3 * rng.standard_normal(40)
        b = 1e-9 * rng.standard_normal(40)
        est.update_many(v, b)
        if method != "observer":  # the paper path refuses missing samples
            v[5] = np.nan
            b[9] = np.nan
            est.update_many(v, b)


def _streaming():
    for sensor, method, opts, _ in _estimators():
        if method != "observer":
            est = make_estimator(method, sensor, dt=1e-6, n_modes=3, **opts)
            est.update(1e-3, 0.0)
            est.update(np.float64(np.nan), 0.0)


def _loops():
    sensor = presets.prc400()
    cases = [dict(sample=Spring(5.0), trajectory="step:100e-9:0"),
             dict(sample=KelvinVoigt(2.0, 1e-4), trajectory="ramp:0:200e-9:1e-4",
                  controller="pi", estimator="inverse",
                  stage=Stage(resonance_hz=2000, damping_ratio=1, voltage_limits=(-10, 100))),
             dict(sample=Hertz(1e6, 1e-6), trajectory="step:50e-9:0", plant_modes=3,
                  estimator_modes=2, acquisition=Acquisition(noise=False, voltage_lsb=0.0),
                  faults=Faults(dropouts=((2e-5, 5e-5),), dropout_sensor="both"))]
    for case in cases:
        simulate_loop(sensor, duration=1e-4, rate_hz=100e3, engine="compiled", **case)


def _simulations():
    rng = np.random.default_rng(2)
    t = np.arange(300) * 1e-7
    for n_modes, tip in ((2, 0.0), (9, 3.0)):
        m = dpm(presets.prc400(), n_modes, points=[2e-4])
        f = 1e-7 * rng.standard_normal(t.size)
        a = rng.standard_normal(t.size)
        m.simulate(t, force=f)
        m.simulate(t, force=f, base_acceleration=a, outputs=["voltage"])
        m.simulate(t, force=f, base_acceleration=a, return_states=True)


REAL = {"estimate": _batch, "step": _streaming, "loop": _loops, "simulate": _simulations}


@pytest.mark.parametrize("part", sorted(REAL))
def test_each_warm_up_compiles_the_signature_the_package_calls(monkeypatch, part):
    warm = signatures(monkeypatch, WARM_UP[part])
    real = signatures(monkeypatch, REAL[part])
    for k in kernels_of(part):
        assert len(warm[k.__name__]) == 1, k.__name__
        assert real.get(k.__name__), f"{k.__name__} not called by the package's {part} job"
        assert real[k.__name__] <= warm[k.__name__], k.__name__


def test_the_warm_ups_need_no_sensor():
    """What the compile children import: numba and the kernels alone."""
    import subprocess
    import sys
    code = ("import sys; from piezocantilever.kernels import warm_up; "
            "import piezocantilever.kernels._lazy as L; L._FORCE = False; "
            "L.Kernel.__call__ = lambda self, *a, work=1.0: self.python(*a); "
            "[warm_up([p]) for p in ('simulate', 'dense', 'estimate', 'step', 'loop')]; "
            "print(sorted(m for m in sys.modules if m.startswith('piezocantilever')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    loaded = eval(out)  # a list of module names
    heavy = [m for m in loaded if m.split(".")[1:2] and m.split(".")[1] in
             ("beam", "models", "presets", "estimation", "control", "readout", "design")]
    assert "piezocantilever.kernels.loop" in loaded and not heavy, heavy
