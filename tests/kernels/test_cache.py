"""Start-up: ``import piezocantilever`` stays light (kernels load lazily),
compiled kernels are cached on disk so that a second process loads them
instead of compiling, and a short run interprets the same loop without
importing numba. The seconds are measured by benchmarks/bench_import.py."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

SRC = str(Path(__file__).resolve().parents[2] / "src")

_PROBE = r"""
import json
from piezocantilever.kernels import warm_up, _jit
cost = warm_up()
stats = [loop.dispatcher.stats for loop in (_jit.modal, _jit.dense)]
print(json.dumps({"seconds": cost,
                  "hits": sum(sum(s.cache_hits.values()) for s in stats),
                  "misses": sum(sum(s.cache_misses.values()) for s in stats)}))
"""


def _run(code, env_extra):
    env = dict(os.environ, PYTHONPATH=SRC + os.pathsep + os.environ.get("PYTHONPATH", ""),
               **env_extra)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=env, timeout=300, check=True)
    return out


def test_second_process_loads_kernels_from_the_disk_cache(tmp_path):
    env = {"NUMBA_CACHE_DIR": str(tmp_path)}
    first = json.loads(_run(_PROBE, env).stdout)
    second = json.loads(_run(_PROBE, env).stdout)
    assert first["misses"] == 2 and first["hits"] == 0  # compiled: one signature each
    assert second["hits"] == 2 and second["misses"] == 0  # loaded, nothing compiled
    assert any(p.suffix == ".nbi" for p in tmp_path.rglob("*"))
    # (the seconds each costs are measured by benchmarks/bench_import.py, not here)


def test_short_run_is_interpreted_without_numba():
    code = ("import sys, numpy as np; from piezocantilever import presets; "
            "from piezocantilever.models import dpm; m = dpm(presets.prc400(), 2); "
            "t = np.arange(500) * 1e-7; m.simulate(t, force=np.ones(500) * 1e-7); "
            "print('numba' in sys.modules)")
    assert _run(code, {}).stdout.strip() == "False"


@pytest.mark.parametrize("n_in", [2, 4, 6])
def test_interpreted_and_compiled_loops_give_the_same_bits(monkeypatch, n_in):
    """The same function run by Python and by numba: IEEE doubles, no
    reassociation or contraction, so equal bits (what makes the
    interpreted short runs interchangeable with compiled ones); with 2, 4
    and 6 inputs, each count taking the loop's passes for inputs 1-2, 3-4
    and 5 and up."""
    from piezocantilever import presets
    from piezocantilever.kernels import _jit
    from piezocantilever.kernels.modal import Simulator, _as_inputs
    from piezocantilever.models import dpm
    model = dpm(presets.prc400(), 11, form="static-correction", points=[1e-4]).realization
    rng = np.random.default_rng(0)
    mix = rng.standard_normal((2, n_in))
    dm = model.discretize(1e-7)
    dm = type(dm)(Ad=dm.Ad, Bd=dm.Bd @ mix, C=dm.C, D=dm.D @ mix, dt=dm.dt)
    u = _as_inputs(rng.standard_normal((n_in, 700)) * 10.0, n_in)
    ys = []
    for fresh, work in ((True, 0.0), (False, float("inf"))):
        if fresh:  # a loop not compiled yet: the short run is interpreted
            monkeypatch.setattr(_jit, "modal", _jit._Loop(_jit._modal, slp=True))
        else:
            monkeypatch.undo()
        sim = Simulator.from_discrete(dm, states=True)
        y = sim.output_buffer(700)
        sim.advance(u, y, work=work)
        ys.append(y)
        assert (_jit.modal.dispatcher is None) == fresh
    assert np.array_equal(ys[0], ys[1])


def test_import_is_light():
    # the heavy libraries load only when used; the import time itself is measured
    # by benchmarks/bench_import.py
    code = ("import sys; import piezocantilever; "
            "print([m for m in ('numba', 'scipy', 'matplotlib', 'pint', 'h5py', 'dask') "
            "if m in sys.modules])")
    assert _run(code, {}).stdout.strip() == "[]"


@pytest.mark.parametrize("name", ["models", "kernels", "design", "presets"])
def test_subpackages_load_on_first_access(name):
    code = f"import piezocantilever as p, sys; p.{name}; print('numba' in sys.modules)"
    # accessible, and numba is imported only once a kernel runs
    assert _run(code, {}).stdout.strip() == "False"


def test_interpreting_stops_once_its_budget_is_spent():
    """Many short runs compile the loop once their sum is large, rather than
    each paying the interpreter."""
    from piezocantilever.kernels import _jit
    loop = _jit._Loop(_jit._dense)
    ad, bd, c, d = np.eye(1) * 0.5, np.ones((1, 1)), np.ones((1, 1)), np.zeros((1, 1))
    x, u, y, scratch = np.zeros(1), np.ones((1, 3)), np.empty((1, 3)), np.empty(1)
    share = _jit.INTERPRETED_WORK * 0.4
    for _ in range(2):
        loop(ad, bd, c, d, x, u, y, scratch, work=share)
        assert loop.dispatcher is None
    loop(ad, bd, c, d, x, u, y, scratch, work=share)
    assert loop.dispatcher is not None
    # x[k+1] = x[k] / 2 + 1 from 0, carried over the calls: x[k] = 2 (1 - 2^-k)
    assert y[0].tolist() == [2 * (1 - 2.0 ** -k) for k in (6, 7, 8)]
