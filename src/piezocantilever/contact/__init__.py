"""Contact laws: the one home of every law a tip pressed into a sample
follows, used by the simulated loop (:mod:`piezocantilever.control.sample`,
:func:`piezocantilever.kernels.loop.solve_contact`) and by characterization
(:mod:`piezocantilever.characterization`); docs/theory.md sections 8.3 and 13.

Each law is a frozen dataclass of the tip geometry with
``shape``/``slope``/``force`` and a :class:`LawInfo` record (key, parameter,
unit, geometry, compiled-loop code), in :mod:`.laws`, with the rate-dependent
Kelvin-Voigt solid (a function only).

>>> from piezocantilever.contact import make_law
>>> law = make_law("hertz", tip_radius=5e-6)
>>> round(float(law.force(1e-6, 2e3)) * 1e9, 3)  # nN
5.963
"""

from __future__ import annotations

from ..errors import ParameterError, shown
from .base import ContactLaw, LawInfo
from .laws import (KELVIN_VOIGT_INFO, Cone, Hertz, Pyramid, SneddonSphere, Spring,
                   kelvin_voigt_force)

__all__ = ["ContactLaw", "LawInfo", "Spring", "Hertz", "SneddonSphere", "Cone", "Pyramid",
           "kelvin_voigt_force", "KELVIN_VOIGT_INFO", "LAWS", "LAW_NAMES", "MODEL_NAMES",
           "make_law", "SPRING", "KELVIN_VOIGT", "HERTZ"]

LAWS = {cls.info.key: cls for cls in (Spring, Hertz, SneddonSphere, Cone, Pyramid)}
LAW_NAMES = tuple(LAWS)
# every model a curve can be identified with (Kelvin-Voigt from dynamic protocols)
MODEL_NAMES = ("spring", "kelvin-voigt") + LAW_NAMES[1:]
# codes of the compiled loop (kernels.loop.solve_contact)
SPRING, KELVIN_VOIGT, HERTZ = Spring.info.code, KELVIN_VOIGT_INFO.code, Hertz.info.code


def make_law(key: str, *, error=None, **geometry) -> ContactLaw:
    """The law named ``key`` with its tip geometry (``tip_radius`` [m] or
    ``half_angle`` [rad]); geometry a law does not use is ignored when None.

    Raises
    ------
    ParameterError (or ``error``)
        Unknown law, or a geometry it needs missing or not positive.
    """
    err = error or ParameterError
    cls = LAWS.get(key)
    if cls is None:
        raise err(f"model = {shown(key)} must be one of {list(MODEL_NAMES)}")
    for name, unit in zip(cls.info.geometry, cls.info.geometry_units):
        if geometry.get(name) is None:
            raise err(f"the {key} model needs the {name.replace('_', ' ')} "
                      f"(--{name.replace('_', '-')} in {unit})")
    try:
        return cls(**{name: geometry[name] for name in cls.info.geometry})
    except ParameterError as exc:
        raise err(str(exc)) from None
