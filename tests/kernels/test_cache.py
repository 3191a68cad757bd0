"""Start-up costs: ``import piezocantilever`` stays light (kernels load
lazily), and compiled kernels are cached on disk so that a second process
loads them instead of compiling."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

SRC = str(Path(__file__).resolve().parents[2] / "src")

_PROBE = r"""
import json, time
t0 = time.perf_counter()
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
    assert second["seconds"] < first["seconds"]


def test_import_is_light_and_fast():
    code = ("import sys, time; t = time.perf_counter(); import piezocantilever; "
            "t = time.perf_counter() - t; "
            "print(t, [m for m in ('numba', 'scipy', 'matplotlib', 'pint', 'h5py', 'dask') "
            "if m in sys.modules])")
    out = _run(code, {}).stdout.split(maxsplit=1)
    assert float(out[0]) < 0.5
    assert out[1].strip() == "[]"


def test_importtime_report_under_half_a_second():
    res = _run("import piezocantilever", {"PYTHONPROFILEIMPORTTIME": "1"})
    line = [ln for ln in res.stderr.splitlines() if ln.rstrip().endswith("| piezocantilever")]
    assert len(line) == 1
    cumulative_us = int(line[0].split("|")[1])
    assert cumulative_us < 500_000


@pytest.mark.parametrize("name", ["models", "kernels", "design", "presets"])
def test_subpackages_load_on_first_access(name):
    code = f"import piezocantilever as p, sys; p.{name}; print('numba' in sys.modules)"
    # accessible, and numba is imported only once a kernel runs
    assert _run(code, {}).stdout.strip() == "False"
