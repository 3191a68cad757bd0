"""Compiled simulation kernels: exact zero-order-hold runs of linear models
in modal coordinates, chunked runs that carry their state, and long runs
streamed to disk at bounded memory.

The numba loops live in :mod:`piezocantilever.kernels._jit` and are
imported on the first simulation, never by ``import piezocantilever``;
they are compiled once and cached on disk (numba ``cache=True``), so a
second process loads them instead of compiling again. Measured on the
2-core reference machine (``benchmarks/bench_import.py``): the first call
with an empty cache costs about 3 s (compilation); in later processes the
first call costs about 0.8 s, most of it numba's own import.
:func:`warm_up` pays that cost up front.

Speed (``benchmarks/bench_simulate.py``, DPM-8 with the paper's four
inputs, voltage output, 1e6 samples): about 30 ns a sample for the
kernel, against 2.5-4 us for ``scipy.signal.lsim(interp=False)`` and
4-8 us for ``control.forced_response``, on the same model in the same run,
with outputs equal to lsim's to 1e-12 relative.

See :mod:`piezocantilever.kernels.modal` for the method and
:mod:`piezocantilever.kernels.stream` for long records.
"""

from .modal import COND_LIMIT, ModalForm, Simulator, modal_form
from .stream import StreamResult, read_stream, signal_inputs, stream_simulation

__all__ = ["COND_LIMIT", "ModalForm", "Simulator", "modal_form", "StreamResult",
           "read_stream", "signal_inputs", "stream_simulation", "warm_up"]


def warm_up() -> float:
    """Load (or, the first time on this machine, compile) every kernel.

    Returns the seconds it took: the first-call cost a user would
    otherwise pay inside their first simulation.
    """
    import time

    import numpy as np
    t0 = time.perf_counter()
    for states, outputs in ((False, 1), (False, 2)):
        sim = Simulator(Ad=np.diag([0.5, 0.25]), Bd=np.ones((2, 1)), C=np.ones((outputs, 2)),
                        D=np.zeros((outputs, 1)), states=states)
        sim.run(np.ones((1, 4)))
    Simulator(Ad=np.eye(2), Bd=np.ones((2, 1)), C=np.ones((1, 2)), D=np.zeros((1, 1)),
              method="dense").run(np.ones((1, 4)))
    return time.perf_counter() - t0
