"""State-space models of the cantilever: DPM-n (both forms), the LPM, and
their exact zero-order-hold simulation."""

from .cantilever import (FORMS, INPUTS, CantileverModel, build_model, dpm,
                         exact_frequency_response, lpm)
from .statespace import DiscreteModel, LinearModel, zoh

__all__ = ["FORMS", "INPUTS", "CantileverModel", "DiscreteModel", "LinearModel",
           "build_model", "dpm", "exact_frequency_response", "lpm", "zoh"]
