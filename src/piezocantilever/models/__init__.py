"""State-space models of the cantilever: DPM-n (both forms), the LPM, and
their exact zero-order-hold simulation."""

from .cantilever import (FORMS, INPUTS, MODELS, CantileverModel, ModalCoefficients,
                         build_model, dpm, exact_frequency_response, lpm, lumped_sensitivity,
                         modal_coefficients)
from .many import BatchSimulation, simulate_many
from .simulate import SimulationResult, simulate_linear
from .statespace import DiscreteModel, LinearModel, zoh

__all__ = ["FORMS", "INPUTS", "MODELS", "BatchSimulation", "CantileverModel",
           "DiscreteModel", "LinearModel", "ModalCoefficients", "build_model", "dpm",
           "exact_frequency_response", "lpm", "lumped_sensitivity", "modal_coefficients",
           "SimulationResult", "simulate_linear", "simulate_many", "zoh"]
