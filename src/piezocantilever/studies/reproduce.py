"""Run every implemented study into one output folder.

Each study module listed in :data:`STUDIES` provides
``run(out_dir: pathlib.Path, *, quick: bool, progress) -> dict``: it writes
its figures (PNG) and tables (CSV) under ``out_dir`` atomically and returns a
JSON-ready summary, which goes into ``out_dir/summary.json``.
"""

from __future__ import annotations

import importlib
import time
from pathlib import Path

from ..io import write_json

__all__ = ["STUDIES", "reproduce"]

# (name, module) in run order
STUDIES = [
    ("fig6", "piezocantilever.studies.fig6"),
    ("convergence", "piezocantilever.studies.convergence"),
    ("bode", "piezocantilever.studies.bode"),
    ("estimation", "piezocantilever.studies.estimation"),
    ("noise", "piezocantilever.studies.noise"),
    ("control", "piezocantilever.studies.control"),
    ("characterize", "piezocantilever.studies.characterize"),
]


def reproduce(out_dir, *, quick: bool = False, only=None, progress=print) -> dict:
    """Run the studies (all, or those named in ``only``) into ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    names = [n for n, _ in STUDIES]
    if only:
        unknown = [n for n in only if n not in names]
        if unknown:
            raise ValueError(f"unknown studies {unknown}; known: {names}")
    summary = {}
    for name, module in STUDIES:
        if only and name not in only:
            continue
        progress(f"[reproduce] {name} ...")
        t0 = time.perf_counter()
        summary[name] = importlib.import_module(module).run(out / name, quick=quick,
                                                            progress=progress)
        summary[name]["elapsed_s"] = round(time.perf_counter() - t0, 3)
        progress(f"[reproduce] {name} done in {summary[name]['elapsed_s']} s")
    write_json(out / "summary.json", summary)
    return summary
