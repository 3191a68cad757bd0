"""Calibration: fitting a cantilever model to measurements of a real sensor.

``data`` reads the measured data sets (static V_o against a reference force,
a base-excitation or vibrometer FRF, a thermal-noise PSD) from CSV files
with units; ``fit`` fits the parameters that are never known well
(thickness or E h^3, the resistor's offset or gauge factor, modal Q's, tip
mass) with uncertainties, correlations and an identifiability check.
"""

from .data import (CalibrationDataError, FRFData, StaticData, ThermalData, read_frf,
                   read_static, read_thermal)
from .fit import CalibrationError, CalibrationResult, FittedParameter, calibrate

__all__ = ["CalibrationDataError", "CalibrationError", "CalibrationResult", "FRFData",
           "FittedParameter", "StaticData", "ThermalData", "calibrate", "read_frf",
           "read_static", "read_thermal"]
