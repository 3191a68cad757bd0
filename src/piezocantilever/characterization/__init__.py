"""Sample characterization from force curves (docs/theory.md section 13).

A force curve (the tip force against the stage advance, approach and
retract) is read from a file (:mod:`~piezocantilever.characterization.records`, through the project's table
reader: the voltage route through the cantilever model, or the force
route), split into segments at the stage's fitted turnaround
(:mod:`~piezocantilever.characterization.segments`), its drift taken out with the parts out of contact of
approach and retract (:mod:`~piezocantilever.characterization.baseline`), and its contact law
(:mod:`piezocantilever.contact`: spring, Hertz, Sneddon's sphere, cone, pyramid;
Kelvin-Voigt from dynamic protocols in :mod:`~piezocantilever.characterization.dynamic`) fitted with the
force offset and the contact point (:mod:`~piezocantilever.characterization.fit`, with
:mod:`~piezocantilever.characterization.search`, :mod:`~piezocantilever.characterization.problem`
and :mod:`~piezocantilever.characterization.quality`: when the data determine a
modulus, docs/theory.md section 13.6). Folders, glob patterns and multi-curve files go
through :mod:`~piezocantilever.characterization.batch` (curve ids in
:mod:`~piezocantilever.characterization.sources`, the rows and the streamed results file
in :mod:`~piezocantilever.characterization.results_file`, AFM formats in
:mod:`~piezocantilever.characterization.afm`); a simulated sample is probed by
:mod:`~piezocantilever.characterization.probe`.

>>> from piezocantilever.characterization import FitOptions, identify_file  # doctest: +SKIP
>>> r = identify_file("curve.csv", sensor, FitOptions(model="hertz", tip_radius=10e-6))  # doctest: +SKIP
"""

from .batch import BatchResult, identify_many
from .sources import Sources, curve_id, find_sources, list_sources, refuse_out_inside
from .errors import IdentificationError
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
