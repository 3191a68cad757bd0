"""Mechanical models of the probed sample (docs/theory.md section 8.3): each
maps the indentation d = a - w_L - z_s(t) [m] and its rate to a force
f >= 0 [N] on the tip (none for d <= 0: nothing adheres), and
:meth:`Sample.solve` gives the end force of a plant sub-step, where
d = d* - alpha f and d' = d'* - beta f. The laws live in
:mod:`piezocantilever.contact`; a sample is a law with its modulus, known to
the compiled loop by its code.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
import scipy.optimize

from .. import contact
from ..errors import ParameterError
from ..signals import Signal, parse_signal
from ..validation import number, positive

__all__ = ["Sample", "Spring", "KelvinVoigt", "Hertz", "CallableSample", "Surface",
           "parse_sample", "SAMPLE_KINDS"]

SAMPLE_KINDS = ("spring", "kelvin-voigt", "hertz")

# the laws' codes in the compiled loop, and the code of a user's law (run in Python)
SPRING, KELVIN_VOIGT, HERTZ = contact.SPRING, contact.KELVIN_VOIGT, contact.HERTZ
CALLABLE = 3


class Sample:
    """Interface of a sample model (subclasses are frozen dataclasses).

    A built-in law (``code`` below :data:`CALLABLE`) gives the compiled loop
    its two numbers (:meth:`parameters`); ``_keys`` holds (field, key of
    :meth:`to_dict`, SI unit: checked positive unless None). The defaults
    below are those of a linear law of ``stiffness`` k_s.
    """

    code: int = CALLABLE
    name: str = "sample"
    _keys: tuple = ()

    def __post_init__(self) -> None:
        for f, _, unit in self._keys:
            if unit is not None:
                positive(getattr(self, f), where=f"sample {f}", unit=unit)

    def force(self, indentation, rate=0.0):
        """Contact force f >= 0 [N] at indentation d [m] and its rate d' [m/s]."""
        raise NotImplementedError

    def parameters(self) -> np.ndarray:
        """Numbers the compiled loop needs, shape (2,)."""
        return np.zeros(2)

    def nominal_stiffness(self, force: float) -> float:
        """df/dd [N/m] at the given force (the controller's assumed sample)."""
        return self.stiffness

    def indentation_for(self, force: float) -> float:
        """Static indentation [m] that carries ``force`` [N]."""
        return max(force, 0.0) / self.stiffness

    def solve(self, d_star: float, rate_star: float, alpha: float, beta: float) -> float:
        """f with f = F(d* - alpha f, d'* - beta f), f >= 0 (module docstring).

        A built-in law runs the loop's own solve
        (:func:`piezocantilever.kernels.loop.solve_contact`); any other
        brackets the root of the monotone residual.
        """
        if self.code != CALLABLE:
            from ..kernels.loop import solve_contact
            p0, p1 = self.parameters()
            return solve_contact(self.code, float(p0), float(p1), d_star, rate_star, alpha,
                                 beta)

        def g(f):
            return f - float(self.force(d_star - alpha * f, rate_star - beta * f))
        if g(0.0) >= 0.0:
            return 0.0
        hi = max(d_star / alpha, 1e-15)
        while g(hi) < 0.0:
            hi *= 2.0
        return scipy.optimize.brentq(g, 0.0, hi, xtol=1e-18, rtol=1e-13)

    def to_dict(self) -> dict:
        return {"kind": self.name, **{key: getattr(self, f) for f, key, _ in self._keys}}


@dataclass(frozen=True)
class Spring(Sample):
    """Linear spring in unilateral contact: f = k_s max(d, 0)."""

    stiffness: float  # k_s [N/m]

    code = SPRING
    name = "spring"
    _keys = (("stiffness", "stiffness_n_per_m", "N/m"),)

    def force(self, indentation, rate=0.0):
        return contact.Spring().force(indentation, self.stiffness)

    def parameters(self) -> np.ndarray:
        return np.array([self.stiffness, 0.0])


@dataclass(frozen=True)
class KelvinVoigt(Sample):
    """Kelvin-Voigt solid: f = max(k_s d + c_s d', 0) while d > 0, else 0.

    The clip at zero lets the tip leave a surface that retracts faster than
    the dashpot can follow (no adhesion).
    """

    stiffness: float  # k_s [N/m]
    damping: float  # c_s [N s/m]

    code = KELVIN_VOIGT
    name = "kelvin-voigt"
    _keys = (("stiffness", "stiffness_n_per_m", "N/m"),
             ("damping", "damping_n_s_per_m", "N s/m"))

    def force(self, indentation, rate=0.0):
        return contact.kelvin_voigt_force(indentation, rate, self.stiffness, self.damping)

    def parameters(self) -> np.ndarray:
        return np.array([self.stiffness, self.damping])


@dataclass(frozen=True)
class Hertz(Sample):
    """Hertz sphere-on-flat contact: f = (4/3) E* sqrt(R) max(d, 0)^(3/2)
    (:class:`piezocantilever.contact.Hertz`), E* the effective modulus and R
    the tip radius."""

    modulus: float  # E* [Pa]
    tip_radius: float  # R [m]

    code = HERTZ
    name = "hertz"
    _keys = (("modulus", "modulus_pa", "Pa"), ("tip_radius", "tip_radius_m", "m"))

    @property
    def coefficient(self) -> float:
        """(4/3) E* sqrt(R) [N/m^1.5]."""
        return contact.Hertz(tip_radius=self.tip_radius).coefficient(self.modulus)

    def force(self, indentation, rate=0.0):
        return contact.Hertz(tip_radius=self.tip_radius).force(indentation, self.modulus)

    def parameters(self) -> np.ndarray:
        return np.array([self.coefficient, 0.0])

    def nominal_stiffness(self, force: float) -> float:
        # df/dd = 1.5 c d^0.5 = 1.5 f / d
        f = max(force, 1e-12)
        return 1.5 * f / self.indentation_for(f)

    def indentation_for(self, force: float) -> float:
        return (max(force, 0.0) / self.coefficient) ** (2.0 / 3.0)


@dataclass(frozen=True)
class CallableSample(Sample):
    """A user's force law ``function(d, d_rate) -> f`` [m, m/s -> N].

    The function must return f >= 0, be zero for d <= 0 and not decrease
    with d (a passive contact); the loop then runs in plain Python.
    ``stiffness`` is the stiffness the controller assumes [N/m].
    """

    function: Callable[[float, float], float]
    stiffness: float  # assumed stiffness for the controller [N/m]
    label: str = "callable"

    code = CALLABLE
    name = "callable"
    _keys = (("label", "label", None),)

    def __post_init__(self) -> None:
        if not callable(self.function):
            raise ParameterError(f"sample function {self.function!r} is not callable")
        positive(self.stiffness, where="sample stiffness", unit="N/m")

    def force(self, indentation, rate=0.0):
        f = float(self.function(float(indentation), float(rate)))
        if not math.isfinite(f) or f < 0:
            raise ParameterError(
                f"sample function returned f = {f!r} N at d = {float(indentation)!r} m; "
                "it must be finite and >= 0")
        return f


@dataclass(frozen=True)
class Surface:
    """Where the sample surface is, along the advance axis.

    ``z_s(t) = position + drift(t)`` [m]; ``drift`` is any
    :class:`~piezocantilever.signals.Signal` in metres (``ramp:RATE`` for a
    thermal drift at RATE m/s, ``step:-2e-7:0.05`` for a sudden retraction).
    The controller is told ``position`` only; the drift is unknown to it.
    """

    position: float = 2.0e-6  # z_s(0) [m]
    drift: Signal | None = None

    def __post_init__(self) -> None:
        number(self.position, where="surface position", unit="m")
        if self.drift is not None and not isinstance(self.drift, Signal):
            raise ParameterError(f"surface drift = {self.drift!r} must be a Signal or None")

    def at(self, t) -> tuple[np.ndarray, np.ndarray]:
        """(z_s, z_s') at times t [s], each of shape (n,) [m, m/s]."""
        t = np.asarray(t, dtype=float)
        if self.drift is None:
            return np.full_like(t, self.position), np.zeros_like(t)
        return self.position + self.drift(t), self.drift(t, 1)


def parse_sample(spec: str, *, name: str = "--sample") -> Sample:
    """``spring:K``, ``kelvin-voigt:K:C`` or ``hertz:E_STAR:RADIUS`` (SI)."""
    kind, *parts = [p.strip() for p in str(spec).split(":")]
    cls = dict(zip(SAMPLE_KINDS, (Spring, KelvinVoigt, Hertz))).get(kind)
    if cls is None:
        raise ParameterError(f"{name} = {spec!r}: unknown sample kind {kind!r}; expected "
                             f"one of {', '.join(SAMPLE_KINDS)}")
    if len(parts) != len(cls._keys):
        raise ParameterError(f"{name} = {spec!r}: {kind} takes {len(cls._keys)} numbers, "
                             f"got {len(parts)}")
    try:
        args = [float(p) for p in parts]
    except ValueError:
        raise ParameterError(f"{name} = {spec!r}: arguments must be numbers in SI units") \
            from None
    return cls(*args)


def parse_drift(spec: str | None, *, duration: float) -> Signal | None:
    """A drift signal from its spec (``None`` or ``"zero"`` for none)."""
    if spec is None or spec == "zero":
        return None
    return parse_signal(spec, duration=duration, name="--drift", unit="m")
