"""The project's errors: one base class, one subclass per kind of refusal.

Every error the project raises on purpose derives from
:class:`PiezocantileverError`, itself a :class:`ValueError`, so that code
written against plain ``ValueError`` keeps working (a missing optional
dependency is also an :class:`ImportError`). The command line turns
exactly these into a one-line message and exit status 2; anything else
that escapes is a bug and shows its traceback.

Messages say what was expected and what was found, and name the value, the
field or file, and the rule: ``"piezoresistor end L2 = 450 um lies beyond
the beam length L = 400 um"``.
"""

from __future__ import annotations

from typing import Any

__all__ = ["shown", "PiezocantileverError", "ParameterError", "ConfigError", "UnitError",
           "InputError", "OutputError", "ResourceError", "MissingDependencyError",
           "EstimationError", "LoopError", "IdentificationError", "CalibrationError",
           "DesignError", "ExportError"]


def shown(value: Any, limit: int = 60) -> str:
    """``value`` as a message quotes it: the repr of the plain Python value,
    never a numpy repr (``np.float64(0.05)`` reads ``0.05``, ``np.str_('x')``
    reads ``'x'``), cut to ``limit`` characters."""
    item = getattr(value, "item", None)
    if callable(item) and getattr(value, "shape", None) == ():
        value = item()  # a numpy scalar or 0-d array: its Python value
    text = repr(value)
    return text if len(text) <= limit else text[:limit] + "..."


class PiezocantileverError(ValueError):
    """Base of every error the project raises for input it cannot use."""


class ParameterError(PiezocantileverError):
    """An impossible or inconsistent physical parameter or option."""


class ConfigError(ParameterError):
    """A configuration file that cannot describe a sensor."""


class UnitError(ParameterError):
    """A quantity or unit string that cannot be read, or has the wrong dimension."""


class InputError(PiezocantileverError):
    """A data file that cannot be used (the message names file, row, column)."""


class OutputError(PiezocantileverError):
    """An output that would destroy data, or that cannot be written."""


class ResourceError(PiezocantileverError):
    """A request beyond the memory, disk, time or numerical limits."""


class MissingDependencyError(PiezocantileverError, ImportError):
    """An optional extra is needed and not installed (the message names it).

    Also an :class:`ImportError`, so that ``except ImportError`` around an
    optional feature catches it as it catches the missing import itself."""


class EstimationError(ParameterError):
    """Input a force estimator cannot use (bad option, bad samples, unstable design)."""


class LoopError(ParameterError):
    """A closed-loop set-up that cannot be simulated as asked."""


class IdentificationError(PiezocantileverError):
    """Data from which the asked sample model cannot be identified."""


class CalibrationError(ParameterError):
    """A calibration that cannot be posed or solved as asked."""


class DesignError(ParameterError):
    """A design problem that cannot be posed as asked."""


class ExportError(ParameterError):
    """An estimator or controller that cannot be exported as asked."""
