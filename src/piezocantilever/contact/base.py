"""What every contact law is (docs/theory.md sections 8.3 and 13): f = M g(d)
for an indentation d > 0, none for d <= 0, the shape g fixed by the tip's
geometry and M a stiffness k_s [N/m] or the reduced modulus E* [Pa] (linear
in M: every law fits by variable projection), and the record that names it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from ..validation import fmt, positive

__all__ = ["LawInfo", "ContactLaw", "PowerLaw"]


@dataclass(frozen=True)
class LawInfo:
    """The metadata of one contact law: its ``key`` in options and files
    (``hertz``), the ``parameter`` key of M in results (``reduced_modulus``)
    and its SI ``unit``, the tip's ``geometry`` parameters (``("tip_radius",)``)
    and their ``geometry_units``, its ``code`` in the compiled loop
    (:func:`piezocantilever.kernels.loop.solve_contact`; None: not compiled)."""

    key: str
    parameter: str
    unit: str
    geometry: tuple = ()
    geometry_units: tuple = ()
    code: int | None = None


class ContactLaw:
    """A law f = M g(d) (module docstring); subclasses are frozen dataclasses
    holding the tip geometry and a class attribute ``info``."""

    info: LawInfo

    name = property(lambda self: self.info.key)
    parameter = property(lambda self: self.info.parameter)
    unit = property(lambda self: self.info.unit)

    def __post_init__(self):
        # every geometry parameter is a positive number (an angle below pi/2)
        for name, unit in zip(self.info.geometry, self.info.geometry_units):
            if getattr(self, name) is None:
                raise ParameterError(f"the {self.info.key} law needs its "
                                     f"{name.replace('_', ' ')} [{unit}]")
            v = positive(getattr(self, name), where=name, unit=unit)
            if unit == "rad" and v >= math.pi / 2:
                raise ParameterError(f"{name} = {fmt(v, unit)} must be below pi/2")
            object.__setattr__(self, name, v)

    def shape(self, d: np.ndarray) -> np.ndarray:
        """g(d) [N per unit of M], zero for d <= 0; shape of ``d``."""
        raise NotImplementedError

    def slope(self, d: np.ndarray) -> np.ndarray:
        """dg/dd, zero for d <= 0; shape of ``d``."""
        raise NotImplementedError

    def power(self) -> tuple[float, float] | None:
        """(c, n) when g(d) = c d^n (a power law), else None; compiled loops
        (:mod:`piezocantilever.kernels.indentation`) take these laws."""
        return None

    def force(self, d, modulus: float) -> np.ndarray:
        """f = M g(d) [N] for indentations ``d`` [m]."""
        return modulus * self.shape(np.asarray(d, float))

    def geometry(self) -> dict:
        """The tip geometry, SI (for reports)."""
        return {name: getattr(self, name) for name in self.info.geometry}


class PowerLaw(ContactLaw):
    """A law g(d) = c d^n, (c, n) from :meth:`power`."""

    def shape(self, d):
        c, n = self.power()
        return c * np.maximum(d, 0.0) ** n

    def slope(self, d):
        c, n = self.power()
        return n * c * np.maximum(d, 0.0) ** (n - 1)
