"""How files name their quantities: one convention for CSV columns and JSON keys.

Every number the project writes is in SI units. A column or key that holds a
dimensional quantity carries its SI unit as a lower-case suffix, so a file
needs no comment lines to be read: ``time_s``, ``voltage_v``, ``force_n``,
``stiffness_n_per_m``, ``base_acceleration_m_per_s2``,
``psd_v2_per_hz``, ``force_density_n_per_rthz``. Dimensionless quantities
have no suffix. Maps whose keys are parameter names (the ``values`` and
``uncertainties`` of an identification or a calibration) keep the bare names
and give the units in a sibling ``units`` map.

The suffix is made from the unit by :func:`unit_suffix`: products joined by
``_``, a quotient by ``_per_``, powers as digits, ``Hz^0.5`` as ``rthz``.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

__all__ = ["unit_suffix", "key", "snake_keys", "label_key", "sidecar_path"]

_SPECIAL = {"Hz^0.5": "rthz", "sqrt(Hz)": "rthz", "Hz^-0.5": "per_rthz"}


def _factors(part: str) -> list[str]:
    out = []
    for tok in re.split(r"[\s*·]+", part.strip()):
        m = re.fullmatch(r"([A-Za-zΩ]+)(?:\^(-?\d+(?:\.\d+)?))?", tok)
        if tok in _SPECIAL or tok in ("", "1"):
            out += [_SPECIAL[tok]] if tok in _SPECIAL else []
        elif m is None:
            raise ValueError(f"unit factor {tok!r} has no file-name suffix")
        else:
            power = m.group(2) if m.group(2) not in (None, "1") else ""
            out.append(m.group(1).lower() + power.replace(".", "p").replace("-", "m"))
    return out


def unit_suffix(unit: str | None) -> str:
    """The suffix of a unit: ``"m/s^2"`` -> ``"m_per_s2"``, ``""`` -> ``""``. Units are written
    as in the schemas: names, ``^`` powers, one ``/`` at most, products by space or ``*``;
    ``V/(m/s^2)`` is written ``V s^2/m``."""
    if not unit or unit == "-":
        return ""
    num, _, den = unit.partition("/")
    parts = _factors(num)
    if den:
        parts = parts + ["per"] + _factors(den.strip("() "))
    return "_".join(parts)


def key(name: str, unit: str | None) -> str:
    """``name`` with the suffix of ``unit``: ``key("force", "N") == "force_n"``."""
    suffix = unit_suffix(unit)
    return f"{name}_{suffix}" if suffix else name


def snake_keys(obj):
    """A copy of ``obj`` whose dict keys follow the JSON convention of this
    module: lower-case snake_case (``"DPM-1"`` -> ``dpm_1``, ``"step kalman"``
    -> ``step_kalman``), lists and tuples walked through.

    Result maps whose keys are labels (``"DPM-1"``, ``"kelvin-voigt"``) pass
    through here on their way to a JSON file.

    Examples
    --------
    >>> snake_keys({"DPM-1": 1.0, "runs": [{"step kalman": 2}]})
    {'dpm_1': 1.0, 'runs': [{'step_kalman': 2}]}
    """
    if isinstance(obj, dict):
        return {label_key(k): snake_keys(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [snake_keys(v) for v in obj]
    return obj


def label_key(label) -> str:
    """A label as a key or a column-name part: ``"DPM-1"`` -> ``"dpm_1"``.

    Examples
    --------
    >>> label_key("Kelvin-Voigt")
    'kelvin_voigt'
    """
    return _KEY.sub("_", str(label).strip().lower()).strip("_") or "value"


_KEY = re.compile(r"[^a-z0-9]+")


def sidecar_path(path: str | os.PathLike, suffix: str = ".json") -> Path:
    """The sidecar of a data file, its name plus ``suffix``: ``o.npy`` -> ``o.npy.json``."""
    p = Path(path)
    return p.with_name(p.name + suffix)
