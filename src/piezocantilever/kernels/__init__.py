"""Compiled simulation kernels: exact zero-order-hold runs of linear models
in modal coordinates, chunked runs that carry their state, and long runs
streamed to disk at bounded memory.

The loops live in :mod:`piezocantilever.kernels._jit` and are imported
on the first simulation, never by ``import piezocantilever``. They are
compiled by numba for the one signature each uses, once, and cached on
disk (``cache=True``), so a later process loads them instead; a short run
in a process that has not loaded them yet runs the same loop interpreted,
which costs less than importing numba. :func:`warm_up` pays the
compilation up front, and :func:`background` pays it in a second process
while this one goes on. ``benchmarks/bench_import.py`` measures these costs
and ``benchmarks/bench_simulate.py`` the speed, against plain compiled
loops, scipy and python-control.

See :mod:`piezocantilever.kernels.modal` for the method and
:mod:`piezocantilever.kernels.stream` for long records.
"""

import importlib

# the public names of the submodules, imported on first use (PEP 562): the
# compile children and reproduce start before numpy's linear algebra loads
_LAZY = {"COND_LIMIT": "modal", "ModalForm": "modal", "Simulator": "modal",
         "modal_form": "modal", "StreamResult": "stream", "read_stream": "stream",
         "signal_inputs": "stream", "stream_simulation": "stream"}

__all__ = ["COND_LIMIT", "ModalForm", "Simulator", "modal_form", "StreamResult",
           "read_stream", "signal_inputs", "stream_simulation", "WARM_UP", "warm_up",
           "kernels_of", "background", "serve_parts"]


def __getattr__(name: str):
    if name in _LAZY:
        value = getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _warm_simulation(method: str) -> None:
    import numpy as np

    from .modal import Simulator, _as_inputs
    sim = Simulator(Ad=np.diag([0.5, 0.25]), Bd=np.ones((2, 1)), C=np.ones((2, 2)),
                    D=np.zeros((2, 1)), method=method)
    sim.advance(_as_inputs(np.ones((1, 4)), 1), sim.output_buffer(4))


def _recursion():
    """A two-state dense :class:`~piezocantilever.kernels.filters.Recursion`
    with a prediction step: the record types every estimator passes."""
    import numpy as np

    from .filters import build
    A, B, C, D = 0.5 * np.eye(2), np.ones((2, 2)), np.ones((1, 2)), np.zeros((1, 2))
    return build(A, B, C, D, predictor=(A, B, C, D), form="dense")[0]


def _warm_estimate() -> None:
    import numpy as np

    from .filters import run_outputs
    from .observers import PaperPath, paper_run
    n = 4
    v = np.zeros(n)
    run_outputs(*_recursion(), v, v, np.zeros((n, 1)))
    r = _recursion()
    path = PaperPath(*([1e-6, 1.0, True] + [1.0] * 9))
    paper_run(v, v, *path, np.zeros(7), r.M, r.x, r.y, r.xn, np.zeros((n, 4)))


def _warm_step() -> None:
    from .filters import step_parts
    step_parts(*_recursion(), 0.0, 0.0)


def _warm_loop() -> None:
    from .loop import example, run_loop
    run_loop(*example())


WARM_UP = {"simulate": lambda: _warm_simulation("modal"),
           "dense": lambda: _warm_simulation("dense"), "estimate": _warm_estimate,
           "step": _warm_step, "loop": _warm_loop}


def kernels_of(part: str) -> tuple:
    """The kernels :func:`warm_up` compiles for ``part`` (their callees with them)."""
    from . import _jit, filters, loop, observers
    return {"simulate": (_jit.modal,), "dense": (_jit.dense,),
            "estimate": (filters.run_outputs, observers.paper_run),
            "step": (filters.step_parts,), "loop": (loop.run_loop,)}[part]


def warm_up(parts=("simulate", "dense"), *, report=None) -> float:
    """Load (or, the first time on this machine, compile) the kernels of
    ``parts``, a subset of :data:`WARM_UP`: ``"simulate"`` (the modal
    simulation loop), ``"dense"`` (its dense fallback), ``"estimate"`` (the
    estimators' batch loops), ``"step"`` (their streaming step), ``"loop"``
    (the closed loop), by running each on a tiny job.

    Returns the seconds it took: the first-call cost a user would otherwise
    pay inside their first long run (short ones run interpreted until the
    kernels are loaded; :mod:`piezocantilever.kernels._lazy`). ``report(part)``
    is called as each part is done.
    """
    import time

    from ._lazy import compiling
    t0 = time.perf_counter()
    with compiling():
        for part in parts:
            WARM_UP[part]()
            if report is not None:
                report(part)
    return time.perf_counter() - t0


def background(parts):
    """A :class:`~piezocantilever.kernels._lazy.Background` compiling ``parts``
    (of :data:`WARM_UP`, in the order they will be needed) in child
    processes: ``with background(parts): ...``."""
    from ._lazy import Background
    parts = tuple(parts)
    return Background(parts, lambda: {p: kernels_of(p) for p in parts},
                      serve="piezocantilever.kernels.serve_parts")


def _first_compile() -> None:
    """numba's own set-up, which the first compile of a process pays, done
    once in the first child before it forks its siblings."""
    import numba
    import numpy as np

    def first(a):  # pragma: no cover - compiled
        s = 0.0
        for i in range(a.shape[0]):
            s += abs(a[i])
        return s, np.zeros(1)
    numba.njit(first)(np.ones(2))


def serve_parts(workers: int, parts) -> None:
    """What :func:`background`'s children run
    (:func:`piezocantilever.kernels._lazy.serve`) on ``parts``, in order.
    Every warm-up runs its kernels on a tiny job built from the kernel
    modules' own records, so the children import numba and this
    subpackage alone, then fork."""
    from ._lazy import serve
    serve(workers, [(_first_compile, list(parts))], run=lambda part: warm_up([part]))
