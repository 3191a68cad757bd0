"""Closed-loop force control with a piezoresistive cantilever (paper section
IV, Fig. 4; docs/theory.md section 8): the blocks (:mod:`.stage`,
:mod:`.sample`, :mod:`.controllers`), desired forces (:mod:`.trajectory`),
options (:mod:`.config`), the loop (:mod:`.loop`, its plant in
:mod:`piezocantilever.models.plant`), its result (:mod:`.result`) and how well
a run tracked its demand (:mod:`.tracking`, docs/theory.md section 21).
"""

from ..errors import LoopError
from .config import Acquisition, Faults, Numerics
from .controllers import (CONTROLLERS, MRCPE, PI, ForceReference, ObserverGains,
                          design_mrcpe, make_controller, tune_pi)
from .loop import LoopProblem, LoopRun, report_loop, simulate_loop, solve_loop
from .result import LoopResult
from .sample import (CallableSample, Hertz, KelvinVoigt, Sample, Spring, Surface,
                     parse_sample)
from .stage import BoucWen, PositionSensor, Stage, p753_like
from .tracking import ContactLoss, Tracking, assess_tracking
from .trajectory import Approach, TabulatedTrajectory, load_trajectory, read_trajectory

__all__ = ["CONTROLLERS", "MRCPE", "PI", "ForceReference", "ObserverGains", "design_mrcpe",
           "make_controller", "tune_pi", "Acquisition", "Faults", "Numerics", "LoopError",
           "LoopResult", "Approach",
           "TabulatedTrajectory", "load_trajectory", "read_trajectory", "simulate_loop",
           "LoopProblem", "LoopRun", "solve_loop", "report_loop", "ContactLoss", "Tracking",
           "assess_tracking",
           "CallableSample", "Hertz", "KelvinVoigt", "Sample", "Spring", "Surface",
           "parse_sample", "BoucWen", "PositionSensor", "Stage", "p753_like"]
