"""Sample characterization from force curves (docs/theory.md section 13).

A curve is read (:mod:`.reading`, :mod:`.afm`) and prepared (:mod:`.records`:
the voltage or the force route), split into segments (:mod:`.segments`), its
baseline removed (:mod:`.baseline`) and its contact law
(:mod:`piezocantilever.contact`; Kelvin-Voigt in :mod:`.dynamic`) fitted with
the force offset and the contact point (:mod:`.fit`, :mod:`.search`,
:mod:`.problem`, :mod:`.quality`). Many curves go through :mod:`.batch`
(:mod:`.sources`, :mod:`.results_file`); a simulated sample is probed by
:mod:`.probe`.

>>> from piezocantilever.characterization import FitOptions, identify_file  # doctest: +SKIP
>>> r = identify_file("curve.csv", sensor, FitOptions(model="hertz", tip_radius=10e-6))  # doctest: +SKIP
"""

from .batch import BatchResult, identify_many
from .sources import Sources, curve_id, find_sources, list_sources, refuse_out_inside
from ..errors import IdentificationError
from .. import contact
from ..contact import (LAW_NAMES, MODEL_NAMES, Cone, ContactLaw, Hertz, Pyramid,
                       SneddonSphere, Spring)
from .fit import identify_curve
from .options import BASELINE_FITS, BASELINES, CONTACT_METHODS, FitOptions, parse_fit_range
from .result import Identification
from .reading import RawCurve, read_curves
from .records import Curve, load_curves, prepare_curve
from .api import identify_arrays, identify_file, identify_record
from .probe import CharacterizationResult, characterize

__all__ = ["BASELINES", "BASELINE_FITS", "BatchResult", "CONTACT_METHODS", "Cone",
           "CharacterizationResult", "characterize",
           "ContactLaw", "Curve", "FitOptions", "Hertz", "Identification",
           "IdentificationError", "LAW_NAMES", "MODEL_NAMES", "Pyramid", "RawCurve",
           "SneddonSphere", "Spring", "identify_arrays", "identify_curve", "identify_file",
           "identify_many", "identify_record", "list_sources", "load_curves", "make_law",
           "parse_fit_range", "prepare_curve", "read_curves", "Sources", "curve_id",
           "find_sources", "refuse_out_inside"]


def make_law(model: str, *, tip_radius: float | None = None, half_angle: float | None = None):
    """The contact law named ``model`` (:func:`piezocantilever.contact.make_law`),
    refusing a missing or bad geometry with :class:`IdentificationError`."""
    return contact.make_law(model, error=IdentificationError, tip_radius=tip_radius,
                            half_angle=half_angle)
