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
    from piezocantilever.kernels._lazy import Kernel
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
            monkeypatch.setattr(_jit, "modal", Kernel(_jit._modal, slp=True))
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
    from piezocantilever.kernels._lazy import Kernel
    loop = Kernel(_jit._dense, budget=_jit.INTERPRETED_WORK)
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


def test_short_estimation_runs_without_numba():
    """A short record through every causal estimator, streaming and batch,
    in a fresh process: interpreted, numba never imported."""
    code = ("import sys, numpy as np; from piezocantilever import presets; "
            "from piezocantilever.estimation import make_estimator; "
            "v = np.random.default_rng(0).standard_normal(2000) * 1e-4; b = np.zeros(2000); "
            "[make_estimator(m, presets.prc400(), dt=1e-6, n_modes=2).update_many(v, b) "
            " for m in ('kalman', 'inverse', 'lpm', 'observer')]; "
            "e = make_estimator('kalman', presets.prc400(), dt=1e-6, n_modes=2); "
            "[e.update(1e-4, 0.0) for _ in range(50)]; "
            "print('numba' in sys.modules)")
    assert _run(code, {}).stdout.strip() == "False"


@pytest.mark.parametrize("method", ["kalman", "inverse", "observer"])
def test_interpreted_and_compiled_estimators_give_the_same_bits(monkeypatch, method):
    """The estimators' loops (kernels.filters, kernels.observers), their
    callees included, interpreted and compiled: the same bits, NaN samples
    (prediction and hold) included."""
    from piezocantilever import presets
    from piezocantilever.estimation import make_estimator
    from piezocantilever.kernels import filters, observers
    rng = np.random.default_rng(3)
    v = rng.standard_normal(3000) * 1e-4
    b = rng.standard_normal(3000) * 1e-10
    if method != "observer":  # the paper path refuses missing samples
        v[[100, 101, 2000]] = np.nan
        b[[500, 2500]] = np.nan
    kernels = (filters.run_outputs, observers.paper_run)
    runs = []
    for interpreted in (True, False):
        for k in kernels:  # not compiled in this process yet, and budget to spare
            monkeypatch.setattr(k, "dispatcher", None if interpreted else k.jitted())
            monkeypatch.setattr(k, "budget", 1e12 if interpreted else 0.0)
            monkeypatch.setattr(k, "interpreted", 0.0)
        est = make_estimator(method, presets.prc400(), dt=1e-6, n_modes=2)
        runs.append(np.concatenate([est.update_many(v[:1700], b[:1700]),
                                    est.update_many(v[1700:], b[1700:])]))
        assert (sum(k.interpreted for k in kernels) > 0) == interpreted
        monkeypatch.undo()
    assert np.isfinite(runs[1][2600:]).all()
    assert np.array_equal(runs[0], runs[1], equal_nan=True)


_BACKGROUND_PROBE = r"""
import json, numpy as np
from piezocantilever import presets
from piezocantilever.estimation import make_estimator
from piezocantilever.kernels import background, filters
est = make_estimator("kalman", presets.prc400(), dt=1e-6, n_modes=2)
with background(["estimate"]) as bg:
    filters.run_outputs.budget = 0.0  # this process compiles at once: it must wait
    est.update_many(np.zeros(100), np.zeros(100))
    started = bg.started
s = filters.run_outputs.jitted().stats
print(json.dumps({"started": started, "hits": sum(s.cache_hits.values()),
                  "misses": sum(s.cache_misses.values())}))
"""


def test_background_compiles_into_the_cache_and_this_process_loads_it(tmp_path):
    """A kernel another process is compiling is waited for and then loaded
    from the disk cache, not compiled a second time."""
    res = json.loads(_run(_BACKGROUND_PROBE, {"NUMBA_CACHE_DIR": str(tmp_path)}).stdout)
    if len(os.sched_getaffinity(0)) < 2:  # nothing starts on one core
        assert not res["started"]
        return
    assert res["started"]
    assert res["hits"] == 1 and res["misses"] == 0


_SERVE_PROBE = r"""
import os, sys
from piezocantilever.kernels._lazy import serve
serve(3, [(lambda: None, ["a", "b", "c"]), (lambda: None, []),
          (lambda: None, ["d", "e", "f", "g"])],  # what the work prints stays off the output
      run=lambda part: (os.write(2, f"pid {os.getpid()} {part} "
                                    f"{os.getpriority(os.PRIO_PROCESS, 0)}\n".encode()),
                        print(part * 3)))
"""


def test_the_children_take_every_part_once():
    """Each part goes to exactly one of the children, and each is named on
    the output once done, alone on its line; the call returns after its
    siblings. A part runs at a niceness of NICE_STEP per part ahead of it
    (up to 19), or more: the parts needed first get the cores first."""
    from piezocantilever.kernels._lazy import NICE_STEP
    out = _run(_SERVE_PROBE, {})
    done = out.stdout.split()
    assert sorted(done) == list("abcdefg")
    ran = [line.split() for line in out.stderr.splitlines() if line.startswith("pid ")]
    assert sorted(p for _, _, p, _ in ran) == list("abcdefg")
    assert 1 <= len({pid for _, pid, _, _ in ran}) <= 3
    base = os.getpriority(os.PRIO_PROCESS, 0)
    for _, _, part, nice in ran:
        rank = "abcdefg".index(part)
        assert int(nice) >= max(base, min(19, NICE_STEP * rank)), (part, nice)


_SLOW_SERVE = '''
import time
from piezocantilever.kernels._lazy import serve as _serve


def serve(workers, parts):
    _serve(workers, [(lambda: None, parts[:1]), (lambda: None, parts[1:])],
           run=lambda part: time.sleep(120))
'''


@pytest.mark.skipif(os.name != "posix" or len(os.sched_getaffinity(0)) < 2,
                    reason="children start on two cores or more, in a process group")
def test_an_error_in_the_block_stops_every_child(tmp_path, monkeypatch):
    """The children (the first and the siblings it forked) are stopped at
    once when the block raises, not left compiling."""
    import time

    from piezocantilever.kernels._lazy import Background
    (tmp_path / "slow_serve.py").write_text(_SLOW_SERVE)
    monkeypatch.setenv("PYTHONPATH", str(tmp_path))
    t0 = time.monotonic()
    with pytest.raises(RuntimeError, match="stop"):
        with Background(["a", "b"], {}, serve="slow_serve.serve") as bg:
            assert bg.started
            group = bg._proc.pid
            time.sleep(2.0)  # the siblings are forked by now
            raise RuntimeError("stop")
    assert time.monotonic() - t0 < 30
    for _ in range(100):  # the siblings, orphaned, are reaped by the system
        try:
            os.killpg(group, 0)
        except ProcessLookupError:
            return
        time.sleep(0.1)
    pytest.fail(f"processes of group {group} outlived the block")
