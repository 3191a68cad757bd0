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


def _warm_estimate() -> None:
    import numpy as np

    from ..estimation import make_estimator
    from ..presets import prc400
    for method in ("kalman", "observer"):  # kernels.filters; kernels.observers
        make_estimator(method, prc400(), dt=1e-6, n_modes=2).update_many(np.zeros(16),
                                                                           np.zeros(16))


def _warm_step() -> None:
    from ..estimation import make_estimator
    from ..presets import prc400
    make_estimator("kalman", prc400(), dt=1e-6, n_modes=2).update(0.0, 0.0)


def _warm_loop() -> None:
    from ..control import Spring, Stage, simulate_loop
    from ..presets import prc400
    # (the kernel's signature does not depend on the numbers of modes)
    simulate_loop(prc400(), sample=Spring(5.0), trajectory="step:100e-9:0", duration=2e-4,
                  stage=Stage(), rate_hz=100e3, plant_modes=2, estimator_modes=2,
                  engine="compiled")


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


_LIGHT = ("simulate", "dense")  # parts whose warm-ups need numba alone


def serve_parts(workers: int, parts) -> None:
    """What :func:`background`'s children run
    (:func:`piezocantilever.kernels._lazy.serve`) on ``parts``, in order, in
    two stages: the simulation loops, which need numba alone, started as
    soon as it is imported; and the estimators and the closed loop, whose
    warm-ups build a sensor and its estimators, in a process that imports
    those once."""
    from ._lazy import serve

    def light() -> None:
        import numba  # noqa: F401

    def heavy() -> None:
        from .. import control, estimation  # noqa: F401
        from ..presets import prc400
        prc400()
    serve(workers, [(light, [p for p in parts if p in _LIGHT]),
                    (heavy, [p for p in parts if p not in _LIGHT])],
          run=lambda part: warm_up([part]))
