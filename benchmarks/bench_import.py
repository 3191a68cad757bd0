"""Start-up costs, each measured in a fresh process:

- ``import piezocantilever`` (goal < 0.5 s; kernels load lazily), from
  ``python -X importtime``;
- the first-call compile cost of the numba kernels with an empty disk cache;
- the same first call in a second process, which loads the cache instead.

    python benchmarks/bench_import.py
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

SRC = str(Path(__file__).resolve().parents[1] / "src")
PROBE = ("import json, time; t = time.perf_counter(); import piezocantilever.kernels as k; "
         "t_imp = time.perf_counter() - t; c = k.warm_up(); "
         "print(json.dumps({'import_s': t_imp, 'first_call_s': c}))")


def run(args, env_extra=None):
    env = dict(os.environ, PYTHONPATH=SRC, **(env_extra or {}))
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, env=env,
                          check=True)


def main() -> int:
    res = run(["-X", "importtime", "-c", "import piezocantilever"])
    line = [ln for ln in res.stderr.splitlines() if ln.rstrip().endswith("| piezocantilever")]
    us = int(line[0].split("|")[1])
    print(f"import piezocantilever: {us / 1e6:.3f} s cumulative (python -X importtime); "
          f"goal < 0.5 s: {'met' if us < 5e5 else 'NOT met'}")
    with tempfile.TemporaryDirectory() as cache:
        env = {"NUMBA_CACHE_DIR": cache}
        first = json.loads(run(["-c", PROBE], env).stdout)
        second = json.loads(run(["-c", PROBE], env).stdout)
    print(f"kernels, empty disk cache: import {first['import_s']:.3f} s, first call "
          f"(compile) {first['first_call_s']:.2f} s")
    print(f"kernels, second process:   import {second['import_s']:.3f} s, first call "
          f"(cache load) {second['first_call_s']:.2f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
