"""Start-up: ``import piezocantilever`` stays light (kernels load lazily),
and compiled kernels are cached on disk so that a second process loads them
instead of compiling. The seconds are measured by benchmarks/bench_import.py."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

SRC = str(Path(__file__).resolve().parents[2] / "src")

_PROBE = r"""
import json
from piezocantilever.kernels import warm_up, _jit
cost = warm_up()
stats = {name: getattr(_jit, name).stats for name in ("modal_folded", "modal_general", "dense")}
print(json.dumps({"seconds": cost,
                  "hits": sum(sum(s.cache_hits.values()) for s in stats.values()),
                  "misses": sum(sum(s.cache_misses.values()) for s in stats.values())}))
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
    assert first["misses"] == 3 and first["hits"] == 0  # compiled: one signature each
    assert second["hits"] == 3 and second["misses"] == 0  # loaded, nothing compiled
    assert any(p.suffix == ".nbi" for p in tmp_path.rglob("*"))
    # (the seconds each costs are measured by benchmarks/bench_import.py, not here)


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
