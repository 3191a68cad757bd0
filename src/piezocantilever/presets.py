"""Built-in cantilever presets.

Every TOML file in ``config/presets/`` is a preset of that name. The
``prc400`` preset is representative of the PRC-400 self-sensing
cantilever the paper uses; it is not datasheet data (none is public).
"""

from __future__ import annotations

from .config import PRESETS as NAMES, load_preset
from .parameters import Sensor

__all__ = ["NAMES", "prc400", "get"]

NOTE = ("prc400: representative values for a PRC-400-class cantilever, "
        "not datasheet values (none is public)")


def get(name: str) -> Sensor:
    """The preset called ``name`` as a :class:`Sensor`."""
    return load_preset(name)


def prc400() -> Sensor:
    """The PRC-400-like sensor of docs/theory.md section 4 (representative values)."""
    return get("prc400")
