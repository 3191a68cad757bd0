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
from ..io.naming import snake_keys

__all__ = ["STUDIES", "reproduce"]

# (name, module), in the order of the summary
STUDIES = [
    ("fig6", "piezocantilever.studies.fig6"),
    ("convergence", "piezocantilever.studies.convergence"),
    ("bode", "piezocantilever.studies.bode"),
    ("estimation", "piezocantilever.studies.estimation"),
    ("noise", "piezocantilever.studies.noise"),
    ("control", "piezocantilever.studies.control"),
    ("characterize", "piezocantilever.studies.characterize"),
    ("fluid", "piezocantilever.studies.fluid"),
]

# the compiled kernels each study runs (parts of piezocantilever.kernels.WARM_UP)
KERNELS = {"fig6": ("simulate",), "convergence": (), "bode": (),
           "estimation": ("simulate", "estimate"), "noise": (), "control": ("loop",),
           "characterize": ("loop", "simulate"), "fluid": ("simulate", "estimate")}


def reproduce(out_dir, *, quick: bool = False, only=None, progress=None) -> dict:
    """Run the studies (all, or those named in ``only``) into ``out_dir``.

    A progress bar on stderr (:mod:`piezocantilever.progress`) follows the
    studies; their own messages go to ``progress`` when given, else above
    the bar when it shows.

    The studies that run no compiled kernel (:data:`KERNELS`) run first,
    the others in the order of :data:`STUDIES` (the summary keeps that
    order); meanwhile the kernels the others need are compiled, or loaded
    from the disk cache, in child processes
    (:func:`piezocantilever.kernels.background`), so that on a fresh install
    the compilation costs little more time than loading would.
    """
    import sys

    from ..errors import ParameterError
    from ..io.jsonio import document
    from ..progress import enabled
    from ..progress import progress as progress_bar
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    names = [n for n, _ in STUDIES]
    unknown = [n for n in (only or ()) if n not in names]
    if unknown:
        raise ParameterError(f"unknown studies {', '.join(unknown)}; known: {', '.join(names)}")
    chosen = [(n, m) for n, m in STUDIES if not only or n in only]
    from ..kernels import background
    order = sorted(chosen, key=lambda c: bool(KERNELS[c[0]]))  # stable: kernel-free first
    # the kernels of the first study compile here, unless it needs none
    first = set(KERNELS[order[0][0]]) if order else set()
    parts = [p for n, _ in order for p in KERNELS[n] if p not in first]
    summary = {}
    with background(dict.fromkeys(parts)), \
            progress_bar(total=len(chosen), desc="reproduce", unit="study") as bar:
        def say(message: str) -> None:
            if progress is not None:
                progress(message)
            elif enabled():
                bar.write(message, file=sys.stderr)
        for name, module in order:
            bar.set_postfix_str(name)
            t0 = time.perf_counter()
            summary[name] = importlib.import_module(module).run(out / name, quick=quick,
                                                                progress=say)
            summary[name]["elapsed_s"] = round(time.perf_counter() - t0, 3)
            bar.update(1)
    summary = snake_keys({n: summary[n] for n, _ in chosen})
    write_json(out / "summary.json", document(summary))
    return summary
