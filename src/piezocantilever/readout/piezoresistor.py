"""The piezoresistive readout's transduction, strain over the resistor to
bridge voltage (docs/theory.md section 4). It lives in
:mod:`piezocantilever.models.piezoresistor`, since the models' voltage output
is built from it; the readout reads it from there."""

from ..models.piezoresistor import (gauge_factor, static_sensitivity, voltage_per_slope,
                                    voltage_per_strain)

__all__ = ["gauge_factor", "static_sensitivity", "voltage_per_slope", "voltage_per_strain"]
