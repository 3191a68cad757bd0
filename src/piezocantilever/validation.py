"""The checks every constructor and option uses, in one place: each returns
the value converted (``float`` or ``int``) or raises an error naming the
field, the value and the rule, e.g. ``"cantilever.thickness = -3.5 um must be
positive and finite"``, a :class:`~piezocantilever.errors.ParameterError`
unless ``error=`` gives a more specific class. Values are shown through
:func:`fmt`, with an engineering prefix and never as a numpy repr.
"""

from __future__ import annotations

import math
import numbers
from typing import Any

from .errors import ParameterError, shown

__all__ = ["fmt", "number", "positive", "nonnegative", "integer", "choice", "below_nyquist",
           "band"]

_PREFIXES = [(1e9, "G"), (1e6, "M"), (1e3, "k"), (1.0, ""), (1e-3, "m"), (1e-6, "u"),
             (1e-9, "n"), (1e-12, "p"), (1e-15, "f")]
# units that take no engineering prefix in messages (nor does any 1/UNIT: "m1/K"
# would read as a unit of its own)
_PLAIN = {"", "-", "kg", "kg/m^3", "1/Pa", "1/m^3", "rad/s", "N/m", "V/N", "m/s^2", "K"}


def fmt(value: Any, unit: str = "") -> str:
    """``value`` for a message: ``fmt(3.5e-6, "m") == "3.5 um"``; no numpy reprs."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        return shown(value)
    v = float(value)
    # no prefix beyond G and f: 1e+300 ohm reads so, not as 1e+291 Gohm
    if v == 0 or not math.isfinite(v) or unit in _PLAIN or unit.startswith("1/") \
            or not 1e-15 <= abs(v) < 1e12:
        return f"{v:.6g} {unit}".strip()
    for scale, prefix in _PREFIXES:
        if abs(v) >= scale:
            return f"{v / scale:.6g} {prefix}{unit}"
    return f"{v:.6g} {unit}"


def _real(value: Any, where: str, unit: str, error) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise error(f"{where} = {fmt(value)} must be a number" + (f" [{unit}]" if unit else ""))
    try:
        return float(value)
    except OverflowError:
        raise error(f"{where} = {fmt(value)} is too large for a float") from None


def _rule(value, where, unit, error, holds, rule: str) -> float:
    v = _real(value, where, unit, error)
    if not (math.isfinite(v) and holds(v)):
        raise error(f"{where} = {fmt(v, unit)} {rule}")
    return v


def number(value: Any, *, where: str, unit: str = "", error=ParameterError) -> float:
    """A finite real number."""
    return _rule(value, where, unit, error, lambda v: True, "must be finite")


def positive(value: Any, *, where: str, unit: str = "", error=ParameterError) -> float:
    """A finite number > 0."""
    return _rule(value, where, unit, error, lambda v: v > 0, "must be positive and finite")


def nonnegative(value: Any, *, where: str, unit: str = "", error=ParameterError) -> float:
    """A finite number >= 0."""
    return _rule(value, where, unit, error, lambda v: v >= 0, "must be >= 0 and finite")


def integer(value: Any, *, where: str, lo: int | None = None, hi: int | None = None,
            error=ParameterError) -> int:
    """A whole number (not a bool), optionally within [lo, hi]."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        if isinstance(value, numbers.Real) and math.isfinite(float(value)) \
                and float(value) == int(value):
            value = int(value)
        else:
            raise error(f"{where} = {fmt(value)} must be a whole number")
    v = int(value)
    if lo is not None and v < lo:
        raise error(f"{where} = {v} must be >= {lo}")
    if hi is not None and v > hi:
        raise error(f"{where} = {v} must be <= {hi}")
    return v


def choice(value: Any, options, *, where: str, error=ParameterError):
    """One of ``options``: "{where} = 'x' must be 'a', 'b' or 'c'"."""
    if value not in options:
        *head, last = (repr(o) for o in options)
        raise error(f"{where} = {shown(value)} must be "
                    + (f"{', '.join(head)} or {last}" if head else last))
    return value


def below_nyquist(freq: Any, dt: float, *, where: str, error=ParameterError) -> float:
    """A frequency [Hz] in (0, 1 / (2 dt))."""
    f = _real(freq, where, "Hz", error)
    fn = 0.5 / dt
    if not (math.isfinite(f) and 0 < f < fn):
        raise error(f"{where} = {fmt(f, 'Hz')} must lie in (0, {fmt(fn, 'Hz')}), below the "
                    "Nyquist frequency")
    return f


def band(value: Any, *, where: str = "band", error=ParameterError) -> tuple[float, float]:
    """A frequency band (f_lo, f_hi) [Hz] with 0 < f_lo < f_hi, both finite."""
    try:
        lo, hi = value
    except (TypeError, ValueError):
        raise error(f"{where} = {fmt(value)} must be two frequencies (f_lo, f_hi) in Hz") \
            from None
    lo = positive(lo, where=f"{where} lower edge", unit="Hz", error=error)
    hi = positive(hi, where=f"{where} upper edge", unit="Hz", error=error)
    if not lo < hi:
        raise error(f"{where} = ({fmt(lo, 'Hz')}, {fmt(hi, 'Hz')}) must have f_lo < f_hi")
    return lo, hi
