"""Real-time export of the force estimators and the force controller
(docs/theory.md section 14).

A designed causal estimator (``kalman``, ``inverse``, ``lpm``, ``observer``),
or the whole closed-loop controller (MRC-PE or PI with its observers, the
desired-motion block and the estimator), becomes code a real-time target
runs as it is:

>>> from piezocantilever import presets
>>> from piezocantilever.export import design_estimator, generate
>>> d = design_estimator(presets.prc400(), estimator="kalman", rate_hz=100e3)
>>> src = generate(d, name="pc_force")
>>> "pc_force_step" in src.header
True

:func:`design_estimator` / :func:`design_controller` read the realisation
the Python code runs (:mod:`.realization`); :func:`export` writes the C99
pair, a JSON or MATLAB description, the test vectors and ``check.c``
(:mod:`.writer`); :func:`verify` compiles, replays and times the port
(:mod:`.verify`); :class:`ExportedController` runs the exported C step in
the Python closed loop (software in the loop, :mod:`.sil`).
"""

from .c_code import CSource, generate
from .designs import design_controller, design_estimator
from .manifest import check_name
from .precision import single_precision_criterion
from .realization import CAUSAL_ESTIMATORS, Design, ExportError
from .sil import ExportedController, run_sil
from .verify import VerifyReport, verify
from .writer import TARGETS, ExportResult, export

__all__ = ["CAUSAL_ESTIMATORS", "CSource", "Design", "ExportError", "ExportResult",
           "ExportedController", "TARGETS", "VerifyReport", "check_name", "design_controller",
           "design_estimator", "export", "generate", "run_sil", "single_precision_criterion",
           "verify"]
