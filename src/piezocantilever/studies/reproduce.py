"""Run every implemented study into one output folder.

Each study module listed in :data:`STUDIES` provides
``run(out_dir: pathlib.Path, *, quick: bool, progress) -> dict``: it writes
its figures (PNG) and tables (CSV) under ``out_dir`` atomically and returns a
JSON-ready summary, which goes into ``out_dir/summary.json``.
"""

from __future__ import annotations

import importlib
import sys
import time
from pathlib import Path

from ..errors import ParameterError
from ..io import write_json
from ..io.jsonio import document
from ..io.naming import snake_keys
from ..progress import enabled, progress as progress_bar

__all__ = ["STUDIES", "reproduce"]

# (name, module), in the order of the summary
STUDIES = [(name, f"{__package__}.{name}") for name in (
    "fig6", "convergence", "bode", "estimation", "noise", "control", "characterize", "fluid")]


def reproduce(out_dir, *, quick: bool = False, only=None, progress=None) -> dict:
    """Run the studies (all, or those named in ``only``) into ``out_dir``.

    A progress bar on stderr (:mod:`piezocantilever.progress`) follows the
    studies, in the order of :data:`STUDIES`; their own messages go to
    ``progress`` when given, else above the bar when it shows. The compiled
    loops come from numba's disk cache (``piezocantilever warm-up`` fills it;
    else the first study that needs one compiles it, once).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    names = [n for n, _ in STUDIES]
    unknown = [n for n in (only or ()) if n not in names]
    if unknown:
        raise ParameterError(f"unknown studies {', '.join(unknown)}; known: {', '.join(names)}")
    chosen = [(n, m) for n, m in STUDIES if not only or n in only]
    summary = {}
    with progress_bar(total=len(chosen), desc="reproduce", unit="study") as bar:
        def say(message: str) -> None:
            if progress is not None:
                progress(message)
            elif enabled():
                bar.write(message, file=sys.stderr)
        for name, module in chosen:
            bar.set_postfix_str(name)
            t0 = time.perf_counter()
            summary[name] = importlib.import_module(module).run(out / name, quick=quick,
                                                                progress=say)
            summary[name]["elapsed_s"] = round(time.perf_counter() - t0, 3)
            bar.update(1)
    summary = snake_keys(summary)
    write_json(out / "summary.json", document(summary))
    return summary
