"""How the package's loops are compiled: numba's ``njit`` with ``cache=True``.

Every loop of the package is a plain function decorated with :func:`kernel`.
numba compiles it on its first call and stores the object code in its disk
cache (``__pycache__`` beside the source), which later processes load;
``piezocantilever warm-up`` compiles every kernel once, with a progress bar.

Interpreted runs, for tests and debugging, use numba's own switch: with the
environment variable ``NUMBA_DISABLE_JIT=1`` set before the package is
imported, every kernel is its plain Python function. :func:`python` gives
that function in either case (a Python callable passed into a kernel, such as
a user's contact law, needs it).

The first real compilation in a process (not a load from the cache) prints
once on stderr ``compiling the simulation kernels once, about N s``, N
estimated from the kernels the cache does not hold yet; like the progress
bars, only where they show (stderr a terminal, no ``--json``;
:func:`piezocantilever.progress.enabled`).

No kernel uses ``fastmath``: every sum runs in the order written in its
source, so a record split into chunks gives the same bits as one run
(docs/theory.md section 10.5).
"""

from __future__ import annotations

import math
import sys

import numba
from numba.core import config, event

from ..progress import enabled

__all__ = ["OPTIONS", "ENTRIES", "COMPILE_S", "kernel", "python", "cached", "notice"]

OPTIONS = dict(cache=True, nogil=True, fastmath=False, error_model="numpy")
ENTRIES = []  # the kernels called from Python (the others compile into their callers;
# the closed loop's Python engine, the loop body run uncompiled, calls its steps)
COMPILE_S = 35.0  # about what compiling every kernel from scratch takes on one core [s]
_SLP = set()  # the Python functions compiled with LLVM's SLP vectoriser on


def kernel(func=None, *, entry: bool = False, inline: bool = False, slp: bool = False,
           **options):
    """``numba.njit`` with :data:`OPTIONS`; ``@kernel`` or ``@kernel(...)``.

    Parameters
    ----------
    entry : bool
        Called from Python (:data:`ENTRIES`, what ``warm-up`` must compile);
        else only from other kernels, compiled into them.
    inline : bool
        Inline into compiled callers (small per-sample steps).
    slp : bool
        Compile with LLVM's SLP vectoriser on (numba leaves it off): it turns
        the per-lane statements of :mod:`piezocantilever.kernels.lanes` into
        SIMD instructions.
    **options
        Further ``numba.njit`` options.
    """
    def wrap(f):
        k = numba.njit(**{**OPTIONS, **options, **({"inline": "always"} if inline else {})})(f)
        ENTRIES.extend([k] if entry else [])
        _SLP.update([f] if slp else [])
        return k
    return wrap if func is None else wrap(func)


def python(k):
    """The plain Python function of kernel ``k`` (``k`` itself when numba is off)."""
    return getattr(k, "py_func", k)


def cached(k) -> bool:
    """Whether numba's disk cache holds kernel ``k`` compiled from its current
    source, for some signature (its index, which numba drops when the source
    changes, is not empty)."""
    try:
        return bool(k._cache._cache_file._load_index())
    except (AttributeError, OSError):  # numba off, or a numba without this layout
        return True


def notice() -> str:
    """The line printed before the first compilation of a process."""
    share = sum(not cached(k) for k in ENTRIES) / len(ENTRIES) if ENTRIES else 1.0
    seconds = max(5, 5 * math.ceil(COMPILE_S * max(share, 0.1) / 5))
    return f"compiling the simulation kernels once, about {seconds} s"


class _Compiling(event.Listener):
    """numba's compile event (fired on a cache miss, never on a load): the
    notice, once per process, and the SLP vectoriser for the kernels that ask
    for it (numba holds its compiler lock while the event runs)."""

    def __init__(self):
        self.said, self.saved = False, []

    def on_start(self, ev):
        f = ev.data["dispatcher"].py_func
        self.saved.append(config.SLP_VECTORIZE)
        if f in _SLP:
            config.SLP_VECTORIZE = 1
        if not self.said and f.__module__.startswith(__package__) and enabled():
            self.said = True
            print(notice(), file=sys.stderr, flush=True)

    def on_end(self, ev):
        config.SLP_VECTORIZE = self.saved.pop()


event.register("numba:compile", _Compiling())
