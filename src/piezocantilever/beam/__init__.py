"""The Euler-Bernoulli beam: eigenvalues, mode shapes, static shapes and the
exact (infinite-mode) frequency response."""

from .modes import ModeSet, eigenvalues, frequency_equation, mode_set

__all__ = ["ModeSet", "eigenvalues", "frequency_equation", "mode_set"]
