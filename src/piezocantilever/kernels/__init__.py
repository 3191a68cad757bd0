"""Compiled simulation kernels: exact zero-order-hold runs of linear models
in modal coordinates, chunked runs that carry their state, and long runs
streamed to disk at bounded memory.

The loops live in :mod:`piezocantilever.kernels._jit` and are imported
on the first simulation, never by ``import piezocantilever``. They are
compiled by numba for the one signature each uses, once, and cached on
disk (``cache=True``), so a later process loads them instead; a short run
in a process that has not loaded them yet runs the same loop interpreted,
which costs less than importing numba. :func:`warm_up` pays the
compilation up front. ``benchmarks/bench_import.py`` measures these costs
and ``benchmarks/bench_simulate.py`` the speed, against plain compiled
loops, scipy and python-control.

See :mod:`piezocantilever.kernels.modal` for the method and
:mod:`piezocantilever.kernels.stream` for long records.
"""

from .modal import COND_LIMIT, ModalForm, Simulator, modal_form
from .stream import StreamResult, read_stream, signal_inputs, stream_simulation

__all__ = ["COND_LIMIT", "ModalForm", "Simulator", "modal_form", "StreamResult",
           "read_stream", "signal_inputs", "stream_simulation", "warm_up"]


def warm_up() -> float:
    """Load (or, the first time on this machine, compile) both loops.

    Returns the seconds it took: the first-call cost a user would otherwise
    pay inside their first long simulation (short ones run interpreted
    until the loops are loaded; :mod:`piezocantilever.kernels._jit`).
    """
    import time

    import numpy as np

    from .modal import _as_inputs
    t0 = time.perf_counter()
    for method in ("modal", "dense"):
        sim = Simulator(Ad=np.diag([0.5, 0.25]), Bd=np.ones((2, 1)), C=np.ones((2, 2)),
                        D=np.zeros((2, 1)), method=method)
        sim.advance(_as_inputs(np.ones((1, 4)), 1), sim.output_buffer(4), work=float("inf"))
    return time.perf_counter() - t0
