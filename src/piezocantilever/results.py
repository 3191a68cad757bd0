"""The result protocol: every result object speaks it, so a user learns it once.

:class:`Result` gives every result (a simulation, an estimate, a closed-loop
run, a sweep, a noise budget, a calibration, an identification) four methods:

``to_dict()``
    JSON-ready facts: numbers in SI units under unit-suffixed keys
    (:mod:`piezocantilever.io.naming`), arrays as lists only when short.
``columns()``
    Named 1-D arrays of one length (the table a CSV output holds), with
    their SI units in ``column_units()``.
``to_frame()``
    ``columns()`` as a ``pandas.DataFrame`` (the optional ``frame`` extra),
    the units in ``frame.attrs["units"]``.
``plot(**options)``
    A matplotlib Figure, drawn by :mod:`piezocantilever.plotting`.

A subclass implements ``to_dict``, ``columns``, ``column_units`` and
``plot``; ``to_frame`` and ``to_json`` come with the base.
"""

from __future__ import annotations

__all__ = ["Result"]


class Result:
    """Base of the result objects (module docstring)."""

    def to_dict(self) -> dict:  # pragma: no cover - every subclass defines it
        """JSON-ready summary (SI units, unit-suffixed keys)."""
        raise NotImplementedError

    def columns(self) -> dict:  # pragma: no cover
        """Named columns, each a 1-D array of the same length."""
        raise NotImplementedError

    def column_units(self) -> dict:
        """SI unit of each column of :meth:`columns` ("" if dimensionless)."""
        return {}

    def to_frame(self):
        """:meth:`columns` as a ``pandas.DataFrame`` named as the CSV columns
        (``time_s``, ``force_n``); units in ``.attrs["units"]``."""
        from .io.tables import to_frame
        return to_frame(self.columns(), self.column_units())

    def to_json(self, *, indent: int | None = None) -> str:
        """:meth:`to_dict` as strict JSON text, with the version."""
        from .io.jsonio import document, dumps
        return dumps(document(self.to_dict()), indent=indent)

    def plot(self, **options):  # pragma: no cover
        """A matplotlib Figure of the result."""
        raise NotImplementedError
