"""piezocantilever: distributed-parameter models, force estimation and force
control for piezoresistive microcantilever sensors."""

from .parameters import (Bridge, Cantilever, Damping, Material, ParameterError,
                         Piezoresistor, Sensor)

__version__ = "0.1.0"
__all__ = ["Bridge", "Cantilever", "Damping", "Material", "ParameterError",
           "Piezoresistor", "Sensor", "__version__"]
