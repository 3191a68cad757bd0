"""Quantities with units: one bounded parser for every config value, flag and
column header.

pint evaluates arithmetic in the strings it is given, so a unit string is a
small program (``"9**9**9 um"`` never finishes). Here a quantity is read by
a grammar of its own, and pint only ever sees single unit names::

    quantity := number [unit]
    number   := [+-] digits [. digits] [e [+-] digits]      (plain decimal)
    unit     := term ((* | / | space) term)*
    term     := factor [(** | ^) exponent]                  (|exponent| <= 12)
    factor   := name | 1 | ( unit ) | sqrt( unit )

Lengths are bounded (:data:`MAX_LENGTH` characters, :data:`MAX_TOKENS`
tokens, nesting depth :data:`MAX_DEPTH`), and a value or conversion that
overflows is refused. Every refusal is a :class:`~piezocantilever.errors.UnitError`
naming the field, the (shortened) value and the rule.

Examples
--------
>>> parse_quantity("400 um", "m", where="cantilever.length")
0.0004
>>> parse_quantity("20kHz", "Hz", where="f1")
20000.0
>>> unit_factor("nN", "N", where="force")
1e-09
"""

from __future__ import annotations

import math
import re
from decimal import Decimal
from functools import lru_cache
from typing import Any

import numpy as np

from .errors import UnitError, shown

__all__ = ["parse_quantity", "parse_unit", "unit_factor", "registry", "MAX_LENGTH",
           "MAX_TOKENS", "MAX_DEPTH", "MAX_EXPONENT"]

MAX_LENGTH = 200  # characters of a quantity string
MAX_TOKENS = 48  # tokens of a unit expression
MAX_DEPTH = 4  # nesting of parentheses
MAX_EXPONENT = 12.0  # largest |power| of one unit
_SHOWN = 48  # characters of a refused value quoted back in a message

_NUMBER = re.compile(r"[+-]?(?:\d{1,40}(?:\.\d{0,40})?|\.\d{1,40})(?:[eE][+-]?\d{1,4})?")
_TOKEN = re.compile(r"\s*(?:(?P<pow>\*\*|\^)|(?P<op>[*/·])|(?P<open>\()|(?P<close>\))"
                    r"|(?P<exp>[+-]?\d{1,3}(?:\.\d{1,4})?)"
                    r"|(?P<name>[A-Za-zµμΩ°%][A-Za-z0-9_µμΩ°]*))")
_OFFSET_UNITS = frozenset({"degC", "degF", "celsius", "fahrenheit", "°C", "°F", "degree_Celsius",
                           "degree_Fahrenheit"})


@lru_cache(maxsize=1)
def registry():
    """The project's one pint UnitRegistry (created on first use)."""
    import pint
    return pint.UnitRegistry()


def _shown(value: Any) -> str:
    text = str(value) if isinstance(value, str) else shown(value, limit=10 ** 6)
    if len(text) > _SHOWN:
        text = text[:_SHOWN] + f"... ({len(text)} characters)"
    return repr(text) if isinstance(value, str) else text


@lru_cache(maxsize=512)
def _lookup(name: str):
    import pint
    try:
        return registry().Unit(name)
    except (pint.errors.UndefinedUnitError, pint.errors.DefinitionSyntaxError,
            AttributeError, ValueError, TypeError, KeyError):
        return None


def _tokens(text: str, where: str) -> list[tuple[str, str]]:
    out, pos, text = [], 0, text.rstrip()
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if m is None or m.end() == pos:
            raise UnitError(f"{where}: unexpected {text[pos:pos + 8]!r} in the unit "
                            f"{_shown(text)}; a unit reads like 'um', 'N/m', 'V/Hz^0.5'")
        kind = m.lastgroup
        out.append((kind, m.group(kind)))
        pos = m.end()
        if len(out) > MAX_TOKENS:
            raise UnitError(f"{where}: the unit {_shown(text)} is longer than {MAX_TOKENS} "
                            "tokens")
    return out


class _Parser:
    """Recursive descent over the unit grammar of the module docstring."""

    def __init__(self, tokens, where: str, text: str) -> None:
        self.t, self.i, self.where, self.text = tokens, 0, where, text

    def peek(self):
        return self.t[self.i] if self.i < len(self.t) else (None, None)

    def take(self):
        self.i += 1
        return self.t[self.i - 1] if self.i <= len(self.t) else (None, None)

    def fail(self, why: str):
        raise UnitError(f"{self.where}: the unit {_shown(self.text)} {why}")

    def expr(self, depth: int):
        if depth > MAX_DEPTH:
            self.fail(f"nests parentheses deeper than {MAX_DEPTH}")
        unit = self.term(depth)
        while True:
            kind, val = self.peek()
            if kind == "op":
                self.take()
                rhs = self.term(depth)
                unit = unit / rhs if val == "/" else unit * rhs
            elif kind in ("name", "open") or (kind == "exp" and val == "1"):
                unit = unit * self.term(depth)  # juxtaposition: "N m"
            else:
                return unit

    def term(self, depth: int):
        unit = self.factor(depth)
        if self.peek()[0] == "pow":
            self.take()
            kind, val = self.take()
            if kind == "open":  # m**(1/2) is arithmetic: refused
                self.fail("has a parenthesised exponent; write a decimal such as ^0.5")
            if kind != "exp":
                self.fail("has a power without a number")
            p = float(val)
            if abs(p) > MAX_EXPONENT:
                self.fail(f"has the power {val}, beyond +-{MAX_EXPONENT:g}")
            unit = unit ** p
        return unit

    def factor(self, depth: int):
        kind, val = self.take()
        sqrt = kind == "name" and val == "sqrt" and self.peek()[0] == "open"
        if sqrt or kind == "open":
            if sqrt:
                self.take()
            inner = self.expr(depth + 1)
            if self.take()[0] != "close":
                self.fail("misses a closing parenthesis")
            return inner ** 0.5 if sqrt else inner
        if kind == "name":
            unit = _lookup(val)  # one unit name through pint (cached)
            if unit is None:
                raise UnitError(f"{self.where}: unknown unit {val!r}")
            return unit
        if kind == "exp" and val == "1":
            return registry().dimensionless
        self.fail("is not a product of unit names, powers and quotients")


def parse_unit(text: str, *, where: str = "unit"):
    """A pint Unit from a unit expression (module grammar)."""
    if not isinstance(text, str):
        raise UnitError(f"{where}: unit {_shown(text)} must be a string")
    if len(text) > MAX_LENGTH:
        raise UnitError(f"{where}: the unit {_shown(text)} is longer than {MAX_LENGTH} "
                        "characters")
    if not text.strip():
        return registry().dimensionless
    return _unit_cached(text.strip(), where)


@lru_cache(maxsize=1024)
def _unit_cached(text: str, where: str):
    p = _Parser(_tokens(text, where), where, text)
    unit = p.expr(0)
    if p.i != len(p.t):
        p.fail("has unbalanced parentheses or trailing symbols")
    return unit


def _to(magnitude: str | float, unit, target_text: str, *, where: str, shown: str) -> float:
    """``magnitude`` (a decimal string or a float) in ``unit``, converted to ``target_text``.

    The conversion factor comes from pint; it multiplies the decimal number
    exactly (``decimal``) and is rounded once, so "400 um" gives 0.0004 m and
    not 0.00039999999999999996.
    """
    import pint
    target = parse_unit(target_text, where=f"{where} (target)")
    q = registry().Quantity(1.0, unit)
    if q.dimensionality != registry().Quantity(1.0, target).dimensionality:
        expect = target_text or "a dimensionless number"
        raise UnitError(f"{where} = {shown} has the dimension {q.dimensionality}, expected "
                        f"{expect}")
    try:
        with np.errstate(over="ignore", invalid="ignore"):
            factor = float(q.to(target).magnitude)
    except (OverflowError, pint.errors.PintError, ZeroDivisionError):
        raise UnitError(f"{where} = {shown} cannot be converted to {target_text}") from None
    if not (math.isfinite(factor) and factor != 0.0):
        raise UnitError(f"{where} = {shown}: the unit's factor to {target_text or 'SI'} "
                        "overflows")
    out = float(Decimal(str(magnitude)) * Decimal(repr(factor)))
    if not math.isfinite(out) or (out == 0.0 and float(magnitude) != 0.0):
        raise UnitError(f"{where} = {shown} overflows or underflows when converted to "
                        f"{target_text or 'SI'}")
    return out


def parse_quantity(value: Any, unit: str, *, where: str, bare: str = "refuse") -> float:
    """An SI float from a number (taken in ``unit``) or a string with units.

    Parameters
    ----------
    value : float, int or str
        ``400e-6`` (already in ``unit``) or ``"400 um"``.
    unit : str
        The SI unit of the result (``"m"``, ``"V/Hz^0.5"``, ``""``
        dimensionless); the value must have its dimension.
    where : str
        The field or flag, for messages.
    bare : {"refuse", "si"}
        A string holding only a number, when ``unit`` is not dimensionless:
        refused (config files) or taken in ``unit`` (command-line flags).

    Returns
    -------
    float
        Finite, in ``unit``.
    """
    if isinstance(value, bool):
        raise UnitError(f"{where} = {value!r} must be a number or a quantity with units")
    if isinstance(value, (int, float)) or type(value).__module__ == "numpy":
        try:
            out = float(value)
        except (TypeError, ValueError, OverflowError):
            why = "is too large for a float" if isinstance(value, int) else \
                "must be a real number"
            raise UnitError(f"{where} = {_shown(value)} {why}") from None
        return _finite(out, where, value)
    if not isinstance(value, str):
        raise UnitError(f"{where} = {_shown(value)} must be a number or a string with units")
    text = value.strip()
    if len(text) > MAX_LENGTH:
        raise UnitError(f"{where} = {_shown(value)} is longer than {MAX_LENGTH} characters")
    m = _NUMBER.match(text)
    if m is None:
        raise UnitError(f"{where} = {_shown(value)} is not a number with a unit "
                        "(write e.g. '400 um' or '1.5e-3 N/m')")
    magnitude = float(m.group(0))  # the pattern is a float
    if not math.isfinite(magnitude):
        raise UnitError(f"{where} = {_shown(value)}: the number overflows a float")
    rest = text[m.end():].strip()
    if not rest:
        if unit.strip() and bare != "si":
            raise UnitError(f"{where} = {_shown(value)} has no unit; expected {unit} "
                            f"(write e.g. '{text} {unit}')")
        return magnitude
    if rest in _OFFSET_UNITS:
        import pint
        try:
            q = registry().Quantity(magnitude, rest).to(parse_unit(unit))
        except (pint.errors.PintError, TypeError):
            raise UnitError(f"{where} = {_shown(value)} cannot be converted to {unit}") \
                from None
        return _finite(float(q.magnitude), where, value)
    u = parse_unit(rest, where=f"{where} = {_shown(value)}")
    return _to(m.group(0), u, unit, where=where, shown=_shown(value))


def unit_factor(text: str, unit: str, *, where: str) -> float:
    """The factor that turns values given in ``text`` (``"nN"``) into ``unit`` (``"N"``)."""
    text = (text or "").strip()
    if text in _OFFSET_UNITS:
        raise UnitError(f"{where}: {text!r} is an offset temperature scale; give the column "
                        "in K")
    u = parse_unit(text, where=where)
    return _to("1", u, unit, where=where, shown=_shown(text))


def _finite(out: float, where: str, value: Any) -> float:
    if not math.isfinite(out):
        raise UnitError(f"{where} = {_shown(value)} must be finite")
    return out
