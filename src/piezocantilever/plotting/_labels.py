"""Units, axis labels, value formats and captions of the figures (the rules of
:mod:`piezocantilever.plotting._base`): SI prefixes chosen from the data,
``"quantity $symbol$ [unit]"`` labels, the signals' names and symbols, and
the caption that states the model behind the curves."""

from __future__ import annotations

import math
import re

import numpy as np



_PREFIXES = {-15: "f", -12: "p", -9: "n", -6: "\u00b5", -3: "m", 0: "", 3: "k", 6: "M",
             9: "G"}
# units a prefix may be put on, as written in the package (SI, ASCII)
_PREFIXABLE = {"m", "s", "N", "V", "Hz", "W", "Pa", "A", "J", "g", "ohm", "rad/s"}
_PRETTY = {"m/s^2": "m/s\u00b2", "kg/m^3": "kg/m\u00b3", "V^2/Hz": "V\u00b2/Hz",
           "ohm": "\u03a9", "ohm/sq": "\u03a9/sq", "N s/m": "N s/m", "deg": "\u00b0",
           "1/Pa": "Pa\u207b\u00b9", "m^2": "m\u00b2", "N m^2": "N m\u00b2",
           "V s^2/m": "V s\u00b2/m", "s^2": "s\u00b2"}
_ROOT_HZ = "/sqrt(Hz)"
# compound units prefixed on their leading newton (mN/m, uN s/m)
_LEADING = {"N/m", "N s/m"}


def _pretty(unit: str) -> str:
    if unit.endswith(_ROOT_HZ):
        return _pretty(unit[: -len(_ROOT_HZ)]) + "/\u221aHz"
    return _PRETTY.get(unit, unit)


def si_scale(values, unit: str, *, log: bool = False) -> tuple[float, str]:
    """Display factor and prefixed unit for ``values`` in the SI ``unit``.

    The prefix (f .. G, in steps of 10^3) puts the
    largest finite magnitude between 1 and 1000; with ``log`` (a log axis)
    the geometric middle of the positive range (1 kHz to 1 MHz reads in
    kHz). Mass in kg is shown in gram multiples; a unit that takes no prefix
    (``"V/N"``, ``"m/s^2"``, ``""``) comes back with factor 1 in its printed
    form (``"m/s²"``); a density per root hertz is prefixed on its numerator
    (``"nV/√Hz"``). Returns ``(factor, shown)``: multiply the SI values by
    ``factor`` and print ``shown``.

    Examples
    --------
    >>> si_scale([0.0, 2.5e-9], "m")
    (1000000000.0, 'nm')
    >>> si_scale([1183.1], "V/N")
    (1.0, 'V/N')
    """
    base, suffix, extra = unit, "", 0
    if unit.endswith(_ROOT_HZ):
        base, suffix = unit[: -len(_ROOT_HZ)], "/\u221aHz"
    if base == "kg":
        base, extra = "g", 3
    if base in _LEADING:
        base, suffix = "N", base[1:] + suffix
    if base not in _PREFIXABLE:
        return 1.0, _pretty(unit)
    v = np.abs(np.asarray(values, dtype=float).ravel())
    v = v[np.isfinite(v) & (v > 0)]
    peak = 1.0 if not v.size else (math.sqrt(float(v.min()) * float(v.max())) if log
                                   else float(v.max())) * 10.0 ** extra
    exponent = min(max(int(math.floor(math.log10(peak) / 3.0)) * 3, min(_PREFIXES)),
                   max(_PREFIXES))
    return 10.0 ** (extra - exponent), _PREFIXES[exponent] + _pretty(base) + suffix


def time_scale(t) -> tuple[float, str]:
    """Display factor and unit of time for a record ``t`` [s]: one unit for
    the figure, from the record length (2 ms of record in ms).

    Examples
    --------
    >>> time_scale([0.0, 2e-3])
    (1000.0, 'ms')
    """
    t = np.asarray(t, dtype=float).ravel()
    span = float(np.nanmax(t) - np.nanmin(t)) if t.size > 1 else 0.0
    return si_scale([span if span > 0 else 1.0], "s")


def axis_label(quantity: str, symbol: str | None = None, unit: str = "-") -> str:
    """``"tip force $f$ [nN]"``: the quantity in words, its symbol in math
    text (without dollars) and the displayed unit in brackets, ``[-]`` for a
    dimensionless one.

    Examples
    --------
    >>> axis_label("tip force", "f", "nN")
    'tip force $f$ [nN]'
    """
    sym = f" ${symbol}$" if symbol else ""
    return f"{quantity}{sym} [{unit or '-'}]"


#: Signals of the result objects: name -> (quantity, symbol, SI unit).
SIGNALS = {
    "time": ("time", "t", "s"),
    "voltage": ("bridge output", "V_o", "V"),
    "voltage_measured": ("measured bridge output", r"\tilde V_o", "V"),
    "tip_deflection": ("tip deflection", "w_L", "m"),
    "force": ("tip force", "f", "N"),
    "force_rate": ("tip force rate", r"\dot f", "N/s"),
    "force_acceleration": ("second derivative of the tip force", r"\ddot f", "N/s^2"),
    "base_acceleration": ("base acceleration", r"\ddot S", "m/s^2"),
    "base_position": ("base position", "S", "m"),
    "desired_force": ("desired force", "f_d", "N"),
    "true_force": ("true force", "f", "N"),
    "estimated_force": ("estimated force", r"\hat f", "N"),
    "force_std": ("standard deviation of the estimate", r"\sigma_{\hat f}", "N"),
    "stage_command": ("stage command", "u", "V"),
    "indentation": ("indentation", "d", "m"),
    "hysteresis": ("hysteresis state", r"\chi", "m"),
}


#: Sample parameters: name -> (quantity in words, symbol, SI unit).
PARAMETERS = {
    "stiffness": ("sample stiffness", "k_s", "N/m"),
    "damping": ("sample damping", "c_s", "N s/m"),
    "reduced_modulus": ("reduced modulus", "E^*", "Pa"),
    "modulus": ("reduced modulus", "E^*", "Pa"),
    "youngs_modulus": ("Young's modulus", "E", "Pa"),
    "contact_point": ("contact point", r"\delta_0", "m"),
    "tip_radius": ("tip radius", "R", "m"),
}

#: Contact laws: model name -> its name in words.
LAWS = {"spring": "spring", "kelvin-voigt": "Kelvin-Voigt", "hertz": "Hertz paraboloid",
        "sneddon-sphere": "Sneddon sphere", "cone": "cone", "pyramid": "four-sided pyramid"}


def values_text(values: dict, units: dict, uncertainties: dict | None = None) -> str:
    """``"$E^*$ = 2.040 ± 0.007 MPa, $\\delta_0$ = ..."``: the :data:`PARAMETERS`
    among ``values`` (others, such as the baseline terms, left out) with their
    unit (``units``, else the table's) and 1 sigma."""
    return ", ".join(f"${PARAMETERS[k][1]}$ = " + format_value(
        v, units.get(k, PARAMETERS[k][2]), uncertainty=(uncertainties or {}).get(k))
        for k, v in values.items() if k in PARAMETERS and v is not None)


def signal_label(name: str, shown_unit: str) -> str:
    """Axis label of a named signal (:data:`SIGNALS`), or of a field point
    ``"w@X"`` (deflection at x = X m), with its displayed unit."""
    if name.startswith("w@"):
        x = float(name[2:])
        f, u = si_scale([x], "m")
        return axis_label(f"deflection at $x$ = {x * f:.4g} {u}", "w", shown_unit)
    quantity, symbol, _ = SIGNALS.get(name, (name.replace("_", " "), None, ""))
    return axis_label(quantity, symbol, shown_unit)


def format_value(value: float, unit: str, *, uncertainty: float | None = None,
                 digits: int = 4) -> str:
    """``"5.0030 ± 0.0016 N/m"``: a value (and its 1-sigma) with a prefixed unit.

    The prefix is chosen from ``value`` as in :func:`si_scale`. Without an
    uncertainty the value has ``digits`` significant digits; with one, the
    uncertainty has two and the value is given to the same decimal place.

    Examples
    --------
    >>> format_value(1.996e-4, "N s/m")
    '199.6 µN s/m'
    >>> format_value(2.5e6, "Pa", uncertainty=1.2e4)
    '2.500 ± 0.012 MPa'
    """
    f, shown = si_scale([value], unit)
    v = value * f
    if uncertainty is None or not math.isfinite(uncertainty) or uncertainty <= 0:
        text = f"{v:.{digits}g}"
    else:
        u = uncertainty * f
        decimals = max(0, 1 - int(math.floor(math.log10(u))))
        text = f"{v:.{decimals}f} \u00b1 {u:.{decimals}f}"
    return f"{text} {shown}".rstrip()


_DPM = re.compile(r"^DPM-(\d+)")


def describe_model(name: str, *, form: str | None = None,
                   loss_factor: float | None = None) -> str:
    """What a model name of the package stands for, for a caption.

    ``name`` is ``"DPM-4"`` (classical form unless ``form`` says otherwise),
    ``"DPM-4-sc"``, ``"DPM-4 static-correction"`` or ``"DPM-4 (static
    corr.)"`` (static-correction form), ``"LPM"`` or ``"exact"``, whose
    hysteretic ``loss_factor`` eta (docs/theory.md section 9.2) is stated.

    Examples
    --------
    >>> describe_model("DPM-4-sc")
    'DPM-4, static-correction form'
    >>> describe_model("exact", loss_factor=1 / 160)
    'exact PDE, hysteretic damping, loss factor η = 0.00625'
    """
    head = name.split()[0] if name.split() else name
    m = _DPM.match(name)
    if m:
        if form is None:
            static = "static" in name.lower() or head.endswith("-sc")
            form = "static-correction" if static else "classical"
        return f"DPM-{m.group(1)}, {form} form"
    if head.upper() == "LPM":
        return "LPM (lumped, one degree of freedom)"
    if head.lower() in ("exact", "exact pde"):
        if loss_factor is None:
            return "exact PDE"
        if loss_factor == 0:
            return "exact PDE, undamped"
        return f"exact PDE, hysteretic damping, loss factor \u03b7 = {loss_factor:.3g}"
    return name


def _wrap(line: str, width: int) -> list[str]:
    """Wrap a caption line, breaking after commas and semicolons where it
    can, never inside $...$ math; a clause longer than ``width`` is broken
    at its spaces."""
    import textwrap
    keep = "\x00"  # stands for a space inside $...$ math
    pieces = line.split("$")
    line = "$".join(p.replace(" ", keep) if i % 2 else p for i, p in enumerate(pieces))
    clauses = re.split(r"(?<=[,;]) ", line)
    out, current = [], ""
    for clause in clauses:
        trial = f"{current} {clause}" if current else clause
        if len(trial) <= width:
            current = trial
            continue
        if current:
            out.append(current)
        parts = [clause] if len(clause) <= width else textwrap.wrap(
            clause, width, break_on_hyphens=False, break_long_words=False)
        out.extend(parts[:-1])
        current = parts[-1] if parts else ""
    if current or not out:
        out.append(current)
    return [x.replace(keep, " ") for x in out]


def set_caption(fig, title: str, *, model: str | None = None, fontsize: float = 10.0) -> None:
    """A caption-like title over the whole figure.

    ``title`` says what is shown; ``model`` (second line on) the model
    behind the curves. Lines are wrapped to the figure's width (after a
    comma or semicolon where possible), so the caption never runs past its
    edges.
    """
    # an average glyph is about half the font size wide
    width = max(int(fig.get_figwidth() * 72.0 / (0.52 * fontsize)), 30)
    lines = [wrapped for part in [title] + ([model] if model else [])
             for line in part.split("\n") for wrapped in _wrap(line, width)]
    fig.suptitle("\n".join(lines), fontsize=fontsize)
