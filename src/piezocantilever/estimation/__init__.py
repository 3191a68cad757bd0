"""Force estimation from the piezoresistor's voltage and the base motion
(the paper's eqs. 13-25, made to work: docs/theory.md sections 6 and 7).

Each estimator is a class, constructed directly or by its name through
:func:`make_estimator` and :func:`estimate_force` (:data:`METHODS`): ``kalman``
(the force as a random-walk state), ``inverse`` (the causal minimum-phase
inverse), ``observer`` (the paper's observer path), ``lpm`` (the lumped-model
baseline) and ``offline`` (the non-causal exact inversion of a whole record).
Each states its edges and delay (:class:`Edges`, docs/theory.md section 21.3).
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
