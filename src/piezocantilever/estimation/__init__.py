"""Force estimation from the piezoresistor's voltage and the base motion
(the paper's eqs. 13-25, made to work: docs/theory.md sections 6 and 7).

Each estimator is a class, constructed directly with its documented
parameters; :func:`make_estimator` and :func:`estimate_force` find the class
by its name:

``kalman``: :class:`KalmanEstimator`, the force as a random-walk state;
``inverse``: :class:`InverseEstimator`, the causal minimum-phase inverse
with a band limit; ``observer``: :class:`ObserverEstimator`, the paper's
path (observer-estimated V_o' into the differentiated inverse); ``lpm``:
:class:`LPMEstimator`, the lumped-model baseline; ``offline``:
:class:`OfflineInverter`, the non-causal exact stable inversion of a whole
record. Each states the samples at the ends of a record that its summary
numbers leave out, and its delay (:class:`Edges`, docs/theory.md section 21.3).
"""

from .base import (BASE_INPUTS, METHODS, EstimationError, EstimationResult, Estimator,
                   ForceEstimator, LinearFilterEstimator, NyquistWarning, estimate_force,
                   estimator_class, make_estimator)
from .edges import Edges
from .inverse import InverseEstimator
from .kalman import KalmanEstimator
from .lpm import LPMEstimator
from .observer_inverse import ChatteringWarning, ObserverEstimator
from .offline import OfflineInverter

__all__ = ["BASE_INPUTS", "METHODS", "ChatteringWarning", "Edges", "EstimationError",
           "EstimationResult", "Estimator", "ForceEstimator", "InverseEstimator",
           "KalmanEstimator", "LPMEstimator", "LinearFilterEstimator", "NyquistWarning",
           "ObserverEstimator", "OfflineInverter", "estimate_force", "estimator_class",
           "make_estimator"]
