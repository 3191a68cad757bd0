"""piezocantilever: distributed-parameter models, force estimation and force
control for piezoresistive microcantilever sensors.

``import piezocantilever`` loads only the parameter classes; every
subpackage (``piezocantilever.models``, ``.kernels``, ``.design``, ...) is
imported on first access, so the numerical stack (scipy, numba, pint) is
paid for only when used.
"""

import importlib

from .errors import ParameterError
from .parameters import Bridge, Cantilever, Damping, Material, Piezoresistor, Sensor

__version__ = "0.1.0"
__all__ = ["Bridge", "Cantilever", "Damping", "Material", "ParameterError",
           "Piezoresistor", "Sensor", "__version__"]

_SUBMODULES = frozenset({"beam", "calibration", "characterization", "cli", "cluster",
                         "config", "control", "design", "errors", "estimation", "export", "io",
                         "kernels", "limits", "models", "plotting", "presets", "progress",
                         "readout", "results", "signals", "studies", "units", "validation"})


def __getattr__(name: str):
    # PEP 562: import a subpackage on first attribute access
    if name in _SUBMODULES:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
