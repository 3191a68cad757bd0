"""How the kernels are compiled: numba's own switch runs them as Python, the
first compilation of a process says so once, and ``warm-up`` compiles every
kernel the package calls from Python."""

import json
import os
import select
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from piezocantilever.cli.main import main
from piezocantilever.kernels import jit

ROOT = Path(__file__).resolve().parents[2]

# x[k+1] = a x[k] + 1 from rest, every loop form: x[k] = (1 - a^k) / (1 - a)
PROBE = """
import numpy as np
from piezocantilever.kernels import Simulator, lanes
a = 0.9
for method in ("modal", "dense"):
    sim = Simulator(Ad=np.array([[a]]), Bd=np.array([[1.0]]), C=np.array([[1.0]]),
                    D=np.array([[0.0]]), method=method)
    y = sim.run(np.ones((1, 40)))[0][0]
    k = np.arange(40)
    assert np.allclose(y, (1 - a ** k) / (1 - a), rtol=1e-13, atol=0), method
print("plain" if not hasattr(lanes.modal, "py_func") else "compiled")
"""


def _env(**extra):
    return dict(os.environ, PYTHONPATH=str(ROOT / "src"), **extra)


def test_numba_switch_runs_the_kernels_as_python():
    r = subprocess.run([sys.executable, "-c", PROBE], env=_env(NUMBA_DISABLE_JIT="1"),
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["plain"]


def _on_a_terminal(code, env):
    """Run ``code`` with stderr on a pseudo-terminal; returns (status, stderr text)."""
    master, slave = os.openpty()
    p = subprocess.Popen([sys.executable, "-c", code], env=env, stdout=subprocess.PIPE,
                         stderr=slave)
    os.close(slave)
    shown = b""
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline:
        ready, _, _ = select.select([master], [], [], 0.2)
        if ready:
            try:
                chunk = os.read(master, 4096)
            except OSError:
                break
            if not chunk:
                break
            shown += chunk
        elif p.poll() is not None:
            break
    p.wait(timeout=60)
    os.close(master)
    return p.returncode, shown.decode(errors="replace")


def test_the_first_compilation_says_so_once_and_a_cached_run_not(tmp_path):
    env = _env(NUMBA_CACHE_DIR=str(tmp_path / "cache"))  # an empty cache: a fresh install
    status, shown = _on_a_terminal(PROBE, env)
    assert status == 0
    lines = [ln for ln in shown.splitlines() if "compiling" in ln]
    assert len(lines) == 1
    assert lines[0].startswith("compiling the simulation kernels once, about ")
    assert lines[0].rstrip().endswith(" s")
    status, shown = _on_a_terminal(PROBE, env)  # the same cache, now filled
    assert status == 0 and "compiling" not in shown


def test_warm_up_compiles_every_kernel_called_from_python(capsys):
    assert main(["warm-up", "--json"]) == 0
    body = json.loads(capsys.readouterr().out)
    assert body["version"]["package"]
    assert set(body["kernels"]) == {k.__name__ for k in jit.ENTRIES}
    assert set(body["compiled"]) | set(body["loaded"]) == set(body["kernels"])
    assert all(k.signatures for k in jit.ENTRIES)


def test_warm_up_refuses_arguments_it_does_not_take(capsys):
    assert main(["warm-up", "--parts", "simulate"]) == 2
    assert "unrecognized arguments" in capsys.readouterr().err


def test_python_gives_the_plain_function():
    from piezocantilever.kernels import filters
    f = jit.python(filters.dense_run)
    assert not hasattr(f, "signatures")
    M = np.array([[0.5, 1.0], [1.0, 0.0]])  # x+ = 0.5 x + u, y = x
    x, y = np.zeros(1), np.empty((1, 3))
    f(M, x, np.ones((1, 3)), y, np.empty(1))
    assert y.tolist() == [[0.0, 1.0, 1.5]] and x.tolist() == [1.75]
