"""Where a force estimate over a record is determined by the data: the
samples each end of the record leaves unreliable (a transient from an unknown
state still above :data:`EDGE_TOLERANCE`), and the estimate's low-frequency
delay, of the estimator through its own sampled model
(:func:`low_frequency_delay`) or of its band limit in closed form
(:func:`butterworth_delay`); docs/theory.md section 21.3.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ..errors import EstimationError

__all__ = ["EDGE_TOLERANCE", "Edges", "decay_samples", "butterworth_delay", "radius",
           "low_frequency_delay"]

EDGE_TOLERANCE = 1e-3  # a transient from an unknown state must fall below this fraction


@dataclass(frozen=True)
class Edges:
    """The unreliable samples at each end of an estimate and its delay.

    ``start_samples`` and ``end_samples`` count the samples at each end
    whose estimate still carries more than ``tolerance`` of a transient from
    an unknown initial or final state; ``delay_s`` [s] is the estimate's
    low-frequency lag (None where it has no closed form); ``how`` says what
    sets each number.
    """

    start_samples: int
    end_samples: int
    delay_s: float | None
    tolerance: float = EDGE_TOLERANCE
    how: str = ""

    def valid(self, n: int) -> slice:
        """The samples of an n-sample record between the edges (possibly empty)."""
        return slice(min(self.start_samples, n), max(min(self.start_samples, n),
                                                     n - self.end_samples))

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def decay_samples(rho: float, tolerance: float = EDGE_TOLERANCE) -> int:
    """Samples k for rho^k to fall below ``tolerance`` (0 <= rho < 1): the
    length of a transient of a recursion whose slowest mode has modulus rho."""
    if not 0.0 <= rho < 1.0:
        raise EstimationError(f"a decaying mode needs 0 <= rho < 1, got {rho!r}")
    return 1 if rho == 0.0 else int(math.ceil(math.log(tolerance) / math.log(rho)))


def radius(poles) -> float:
    """The largest modulus of ``poles`` (0 for none)."""
    p = np.abs(np.asarray(poles, dtype=complex))
    return float(p.max()) if p.size else 0.0


def butterworth_delay(order: int, cutoff_hz: float) -> float:
    """Low-frequency group delay [s] of an analogue Butterworth low-pass:
    sum over its poles p_k of -Re(p_k) / |p_k|^2, that is
    sum_k sin((2k - 1) pi / (2 n)) / omega_c (1 / omega_c for n = 1,
    sqrt(2) / omega_c for n = 2)."""
    wc = 2 * math.pi * cutoff_hz
    return sum(math.sin((2 * k - 1) * math.pi / (2 * order)) for k in range(1, order + 1)) / wc


def _response(A, B, C, D, z: complex, i: int, j: int) -> complex:
    """H_ij(z) = C (z I - A)^-1 B + D of one output i and input j."""
    n = A.shape[0]
    x = np.linalg.solve(z * np.eye(n) - A, B[:, j].astype(complex))
    return complex(C[i] @ x + D[i, j])


def low_frequency_delay(filt, model, *, filt_input: int = 0, fraction: float = 1e-4) -> float:
    """Low-frequency group delay [s] of an estimate through its own model:
    the force in, the model's voltage (output 0 of ``model``, input 0 the
    force) into the filter's input ``filt_input``, its output 0 the estimate.

    ``-arg T / omega`` of T = H(z) G(z) at z = exp(j omega dt), omega at
    ``fraction`` of the sampling rate (the phase is -omega tau + O(omega^3)).
    Both are DiscreteModels with the same ``dt``.
    """
    dt = float(filt.dt)
    w = 2 * math.pi * fraction / dt
    z = complex(math.cos(w * dt), math.sin(w * dt))
    T = (_response(filt.Ad, filt.Bd, filt.C, filt.D, z, 0, filt_input)
         * _response(model.Ad, model.Bd, model.C, model.D, z, 0, 0))
    return float(-np.angle(T) / w)
