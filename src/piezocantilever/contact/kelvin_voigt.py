"""The Kelvin-Voigt solid: f = k_s d + c_s d' in contact (docs/theory.md
sections 8.3 and 13).

It needs the indentation rate as well as the indentation, so it is no law
f = M g(d): the loop solves it in closed form
(:func:`piezocantilever.kernels.loop.solve_contact`), and characterization
identifies it from dynamic protocols
(:func:`piezocantilever.characterization.dynamic.identify_kelvin_voigt`).
"""

from __future__ import annotations

import numpy as np

from .base import LawInfo

__all__ = ["INFO", "force"]

INFO = LawInfo(key="kelvin-voigt", parameter="stiffness", unit="N/m", code=1,
               description="Kelvin-Voigt solid, f = max(k_s d + c_s d', 0) while d > 0")


def force(d, rate, stiffness: float, damping: float) -> np.ndarray:
    """f = max(k_s d + c_s d', 0) for d > 0, else 0 [N]: the clip lets the tip
    leave a surface that retracts faster than the dashpot follows (no adhesion)."""
    d = np.asarray(d, float)
    f = stiffness * d + damping * np.asarray(rate, float)
    return np.where(d > 0, np.maximum(f, 0.0), 0.0)
