"""Test signals and trajectories with analytic derivatives.

A signal is written ``kind:arg:arg...`` on the command line, the same in
every command (``simulate --force``/``--base``, ``loop --trajectory``/
``--drift``, ``characterize --protocol``). Each argument is an SI number or a
quantity with units (``"sine:2 nm:3 kHz"``): amplitudes, levels and offsets
in the signal's own unit (N for a force, m for a position), a RATE in that
unit per second, times in s and frequencies in Hz:

==============================  ==========================================
``step:AMP[:T0]``               AMP for t >= T0 (default 0)
``ramp:RATE``                   RATE t
``ramp:START:END:DURATION``     from START to END over DURATION, then held
``sine:AMP:FREQ[:OFFSET]``      OFFSET + AMP sin(2 pi FREQ t)
``chirp:AMP:F0:F1``             linear chirp F0 -> F1 over the run's duration
``staircase:START:END:STEPS``   STEPS equal steps from START to END
``triangle:LOW:HIGH:PERIOD``    triangle wave between LOW and HIGH
``pulse:AMP:WIDTH[:T0]``        contact-like half-sine pulse of WIDTH
``zero``                        0
==============================  ==========================================

Derivatives are analytic where the signal is smooth; at a jump or corner
the derivative is taken as the one-sided smooth value (no impulses), which
is stated where it matters (base motion into the beam).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import ParameterError, UnitError
from .units import parse_quantity

__all__ = ["Signal", "parse_signal", "SIGNAL_KINDS", "SPEC_HELP"]

SIGNAL_KINDS = ("step", "ramp", "sine", "chirp", "staircase", "triangle", "pulse", "zero")

#: The grammar in one line, for every command's help (the module table).
SPEC_HELP = ("step:AMP[:T0], ramp:RATE, ramp:START:END:DURATION, sine:AMP:FREQ[:OFFSET], "
             "chirp:AMP:F0:F1, staircase:START:END:STEPS, triangle:LOW:HIGH:PERIOD, "
             "pulse:AMP:WIDTH[:T0] or zero; SI numbers or quantities with units, e.g. "
             "'sine:2 nm:3 kHz'")


@dataclass(frozen=True)
class Signal:
    """A parsed signal: ``kind``, its numeric ``args`` and the run ``duration`` [s]."""

    kind: str
    args: tuple[float, ...]
    duration: float | None = None
    spec: str = ""

    def __call__(self, t, derivative: int = 0) -> np.ndarray:
        """Value (derivative 0) or time derivative 1 or 2 at times ``t`` [s]."""
        return getattr(self, f"_{self.kind}")(np.asarray(t, dtype=float), derivative)

    def _zero(self, t, d):
        return np.zeros_like(t)

    def _step(self, t, d):
        amp, t0 = (*self.args, 0.0)[:2]
        return np.where(t >= t0, amp, 0.0) if d == 0 else np.zeros_like(t)

    def _ramp(self, t, d):
        if len(self.args) == 1:
            rate = self.args[0]
            return [rate * t, np.full_like(t, rate), np.zeros_like(t)][d]
        start, end, dur = self.args
        tt = np.clip(t, 0.0, dur)
        inside = (t >= 0) & (t < dur)
        rate = (end - start) / dur
        return [start + rate * tt, np.where(inside, rate, 0.0), np.zeros_like(t)][d]

    def _sine(self, t, d):
        amp, freq, off = (*self.args, 0.0)[:3]
        w = 2 * math.pi * freq
        return [off + amp * np.sin(w * t), amp * w * np.cos(w * t),
                -amp * w * w * np.sin(w * t)][d]

    def _chirp(self, t, d):
        amp, f0, f1 = self.args
        k = (f1 - f0) / self.duration
        ph = 2 * math.pi * (f0 * t + 0.5 * k * t * t)
        if d == 0:
            return amp * np.sin(ph)
        dph = 2 * math.pi * (f0 + k * t)
        if d == 1:
            return amp * dph * np.cos(ph)
        return amp * (2 * math.pi * k * np.cos(ph) - dph ** 2 * np.sin(ph))

    def _staircase(self, t, d):
        start, end, steps = self.args
        n = int(steps)
        level = np.clip(np.floor(t / (self.duration / n)), 0, n - 1)
        vals = start + (end - start) * (level + 1) / n
        return np.where(t >= 0, vals, 0.0) if d == 0 else np.zeros_like(t)

    def _triangle(self, t, d):
        low, high, period = self.args
        ph = np.mod(t / period, 1.0)
        up = ph < 0.5
        rate = 2 * (high - low) / period
        if d == 0:
            return np.where(up, low + rate * ph * period, high - rate * (ph - 0.5) * period)
        if d == 1:
            return np.where(up, rate, -rate)
        return np.zeros_like(t)

    def _pulse(self, t, d):
        amp, width, t0 = (*self.args, 0.0)[:3]
        w = math.pi / width
        inside = (t >= t0) & (t <= t0 + width)
        x = w * (t - t0)
        return np.where(inside, [amp * np.sin(x), amp * w * np.cos(x),
                                 -amp * w * w * np.sin(x)][d], 0.0)


# each kind: (how many arguments it needs, its arguments: (what it is, its unit: "u"
# the signal's, "u/s", "s", "Hz", "count"; True where it must be > 0))
_KINDS = {
    "step": (1, (("amplitude", "u"), ("start time", "s"))),
    "ramp": (1, (("rate", "u/s"),)),
    "ramp3": (3, (("start", "u"), ("end", "u"), ("duration", "s", True))),
    "sine": (2, (("amplitude", "u"), ("frequency", "Hz", True), ("offset", "u"))),
    "chirp": (3, (("amplitude", "u"), ("start frequency", "Hz", True),
                  ("end frequency", "Hz", True))),
    "staircase": (3, (("start", "u"), ("end", "u"), ("steps", "count"))),
    "triangle": (3, (("low", "u"), ("high", "u"), ("period", "s", True))),
    "pulse": (2, (("amplitude", "u"), ("width", "s", True), ("start time", "s"))),
    "zero": (0, ()),
}


def _roles(kind: str, n: int, *, name: str, spec: str) -> tuple:
    """The roles of the ``n`` arguments of ``kind``, or the error for a wrong count."""
    if kind not in SIGNAL_KINDS:
        raise ParameterError(f"{name} = {spec!r}: unknown signal kind {kind!r}; "
                             f"expected one of {', '.join(SIGNAL_KINDS)}")
    lo, roles = _KINDS["ramp3" if kind == "ramp" and n == 3 else kind]
    hi = 3 if kind == "ramp" else len(roles)
    if not lo <= n <= hi or (kind == "ramp" and n == 2):
        raise ParameterError(f"{name} = {spec!r}: {kind} takes "
                             + (f"{lo}" if lo == hi else f"{lo} to {hi}") + f" numbers, got {n}")
    return roles


def _argument(text: str, role, unit: str | None, *, name: str, spec: str) -> float:
    """One argument in SI: a number, or a quantity of the role's unit."""
    what, kind = role[:2]
    if kind == "count" or (unit is None and kind in ("u", "u/s")):
        try:
            return float(text)
        except ValueError:
            raise ParameterError(f"{name} = {spec!r}: the {what} {text!r}: arguments must be "
                                 "numbers" + ("" if kind == "count" else
                                              " in SI units (the signal's unit is not known "
                                              "here)")) from None
    si = {"u": unit, "u/s": f"{unit}/s" if unit else "1/s"}.get(kind, kind)
    try:
        return parse_quantity(text, si, where=f"{name} {what}", bare="si")
    except UnitError as exc:
        raise ParameterError(f"{name} = {spec!r}: {exc}") from None


def parse_signal(spec: str, *, duration: float | None = None, name: str = "signal",
                 unit: str | None = None) -> Signal:
    """Parse ``kind:arg:...`` (see the module table) into a :class:`Signal`.

    Parameters
    ----------
    spec : str
        The specification, e.g. ``"step:100e-9"``.
    duration : float, optional
        Length of the run [s]; needed by ``chirp`` and ``staircase``.
    name : str
        What the signal is (``"--force"``), for error messages.
    unit : str, optional
        The signal's SI unit (``"N"``, ``"m"``), so its amplitudes may carry
        units; None: they are SI numbers.

    Examples
    --------
    >>> parse_signal("sine:2 nm:3 kHz", unit="m").args
    (2e-09, 3000.0)
    """
    parts = [p.strip() for p in str(spec).split(":")]
    kind = parts[0]
    roles = _roles(kind, len(parts) - 1, name=name, spec=spec)
    args = tuple(_argument(text, role, unit, name=name, spec=spec)
                 for text, role in zip(parts[1:], roles))
    if not all(math.isfinite(a) for a in args):
        raise ParameterError(f"{name} = {spec!r}: arguments must be finite")
    if kind in ("chirp", "staircase") and (duration is None or duration <= 0):
        raise ParameterError(f"{name} = {spec!r}: {kind} needs a positive run duration")
    for a, role in zip(args, roles):
        if len(role) > 2 and a <= 0:
            raise ParameterError(f"{name} = {spec!r}: the {role[0]} must be > 0, got {a!r}")
    if kind == "staircase" and (args[2] < 1 or args[2] != int(args[2])):
        raise ParameterError(f"{name} = {spec!r}: the number of steps must be a whole "
                             f"number >= 1, got {args[2]!r}")
    return Signal(kind=kind, args=args, duration=duration, spec=str(spec))
