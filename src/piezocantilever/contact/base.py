"""What every contact law is: a shape g(d) scaled by one modulus-like
parameter M, and the record that names it (docs/theory.md sections 8.3 and 13).

A law gives the force on the tip f = M g(d) for an indentation d > 0 and
no force for d <= 0, with M a stiffness k_s [N/m] or the reduced modulus
E* [Pa] and g fixed by the tip's geometry. Being linear in M, every law
fits by variable projection (:mod:`piezocantilever.characterization`).

Pressed through a lever of compliance alpha [m/N] whose free indentation
would be d*, the contact force solves the implicit equation
f = M g(d* - alpha f) (the simulated loop's sub-step end,
docs/theory.md section 8.3): :meth:`ContactLaw.series_force` solves it for
arrays by Newton's method, which converges from d = d* for these convex,
rising shapes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError, shown

__all__ = ["LawInfo", "ContactLaw", "positive_geometry"]


@dataclass(frozen=True)
class LawInfo:
    """The metadata of one contact law.

    Attributes
    ----------
    key : str
        Its name in options and files (``hertz``).
    parameter : str
        The key of M in results (``reduced_modulus``).
    unit : str
        The SI unit of M.
    geometry : tuple of str
        The tip's parameters (``("tip_radius",)``), SI.
    geometry_units : tuple of str
    code : int or None
        Its code in the compiled loop (:func:`piezocantilever.kernels.loop.solve_contact`);
        None: not compiled.
    description : str
    """

    key: str
    parameter: str
    unit: str
    geometry: tuple = ()
    geometry_units: tuple = ()
    code: int | None = None
    description: str = ""


def positive_geometry(law: str, name: str, value, unit: str, upper: float | None = None,
                      error=None) -> float:
    """``value`` as a float, or an error naming the law's geometry and the rule."""
    err = error or ParameterError
    if value is None:
        raise err(f"the {law} law needs its {name.replace('_', ' ')} [{unit}]")
    if isinstance(value, bool):
        raise err(f"{name} = {shown(value)} {unit} must be a number")
    v = float(value)
    if not math.isfinite(v) or v <= 0 or (upper is not None and v >= upper):
        lim = f" and below {upper:g}" if upper is not None else ""
        raise err(f"{name} = {shown(value)} {unit} must be positive{lim}")
    return v


class ContactLaw:
    """A law f = M g(d) (module docstring); subclasses are frozen dataclasses
    holding the tip geometry and a class attribute ``info``."""

    info: LawInfo

    @property
    def name(self) -> str:
        return self.info.key

    @property
    def parameter(self) -> str:
        return self.info.parameter

    @property
    def unit(self) -> str:
        return self.info.unit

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

    def series_force(self, modulus: float, d_star, alpha: float) -> np.ndarray:
        """f >= 0 with f = M g(d* - alpha f) for each free indentation d* [m]
        and lever compliance alpha [m/N] (module docstring), shape of ``d_star``."""
        hp = np.maximum(np.asarray(d_star, float), 0.0)
        if alpha <= 0:
            return self.force(hp, modulus)
        d = hp.copy()
        k = 1.0 / alpha
        tol = 1e-14 * float(np.max(hp)) if hp.size else 0.0
        for _ in range(100):
            step = (modulus * self.shape(d) + k * (d - hp)) / (modulus * self.slope(d) + k)
            d = np.clip(d - step, 0.0, hp)
            if not float(np.max(np.abs(step), initial=0.0)) > tol:
                break
        return k * (hp - d)
