"""The linear spring: f = k_s d (docs/theory.md sections 8.3 and 13)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .base import ContactLaw, LawInfo

__all__ = ["Spring", "INFO"]

INFO = LawInfo(key="spring", parameter="stiffness", unit="N/m", code=0,
               description="linear spring in unilateral contact, f = k_s d")


@dataclass(frozen=True)
class Spring(ContactLaw):
    """f = k_s max(d, 0): M is the stiffness k_s [N/m], g(d) = d."""

    info = INFO

    def power(self):
        return 1.0, 1.0

    def shape(self, d):
        return np.maximum(d, 0.0)

    def slope(self, d):
        return (np.asarray(d) > 0).astype(float)

    def series_force(self, modulus, d_star, alpha):
        """Closed form: f = k_s d* / (1 + k_s alpha) for d* > 0."""
        return modulus * np.maximum(np.asarray(d_star, float), 0.0) / (1.0 + modulus * alpha)
