"""Compiled loops: the one recursion x[k+1] = Ad x[k] + Bd u[k] and the
loops built on it (numba, ``njit(cache=True)``; :mod:`.jit`).

- :mod:`.filters`: the one realisation (the real block-diagonal modal form,
  dense where its eigenvectors are ill-conditioned) and the step/run family
  with the missing-sample rule, which the estimators and the closed loop run;
- :mod:`.lanes`: the same modal recursion in SIMD lanes, for simulation;
- :mod:`.modal`: :class:`~.modal.Simulator`, a model run chunk by chunk;
- :mod:`.observers`: the derivative observers and the paper's estimation path;
- :mod:`.loop`: the closed force loop;
- :mod:`.indentation`: the loops of force-curve characterization.

``piezocantilever warm-up`` compiles every loop once; ``NUMBA_DISABLE_JIT=1``
runs them as plain Python (:mod:`.jit`).
"""

from .filters import COND_LIMIT
from .modal import ModalForm, Simulator, modal_form

__all__ = ["COND_LIMIT", "ModalForm", "Simulator", "modal_form"]
