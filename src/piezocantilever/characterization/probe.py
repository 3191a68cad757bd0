"""Probing a simulated sample: push on it with a force-controlled protocol
and identify its law from the record an experiment would have (the purpose
the paper names, section IV; docs/theory.md sections 8 and 13.14).

The loop (:func:`piezocantilever.control.simulate_loop`) records the
measured bridge voltage and the stage's position sensor, identified as a
recorded curve (:func:`~piezocantilever.characterization.identify_record`,
the dynamic force estimate and the lever in series).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..control.sample import Hertz, KelvinVoigt, Sample, Spring
from ..errors import IdentificationError, ParameterError
from ..results import Result
from .api import identify_record
from .options import FitOptions
from .result import Identification

__all__ = ["characterize", "CharacterizationResult", "sample_truth"]


def sample_truth(sample: Sample) -> tuple[str, dict, float | None]:
    """(model key, true parameters, tip radius [m] or None) of a simulated sample.

    Raises
    ------
    ParameterError
        A sample no contact law describes (a user's callable).
    """
    if isinstance(sample, Spring):
        return "spring", {"stiffness": sample.stiffness}, None
    if isinstance(sample, KelvinVoigt):
        return "kelvin-voigt", {"stiffness": sample.stiffness, "damping": sample.damping}, None
    if isinstance(sample, Hertz):
        return "hertz", {"reduced_modulus": sample.modulus}, sample.tip_radius
    raise ParameterError(f"cannot characterise a {type(sample).__name__} sample; use "
                         "spring, kelvin-voigt or hertz")


@dataclass(frozen=True)
class CharacterizationResult(Result):
    """A probing run (:class:`piezocantilever.control.LoopResult`) and the
    identification from its measured signals
    (:class:`~piezocantilever.characterization.Identification`).

    ``columns()`` are the identification's fitted points (the loop's signals
    are ``loop.columns()``).
    """

    loop: object
    identification: Identification

    def to_dict(self) -> dict:
        out = self.identification.to_dict()
        out["loop"] = self.loop.to_dict()
        return out

    def columns(self) -> dict:
        return self.identification.columns()

    def column_units(self) -> dict:
        return self.identification.column_units()

    def plot(self, **options):
        return self.identification.plot(**options)


def characterize(sensor, *, sample: Sample, protocol="staircase:0:500e-9:10",
                 duration: float = 0.1, approach: float | None = None,
                 approach_speed: float = 100e-6, tip_radius: float | None = None,
                 poisson: float | None = None, **loop_options) -> CharacterizationResult:
    """Probe a simulated ``sample`` with the force ``protocol`` (a signal spec or
    a trajectory object :func:`piezocantilever.control.simulate_loop` takes)
    under closed loop (``loop_options`` passed on) and identify it from the
    recorded voltage and base position (docs/theory.md section 13.14: the
    dynamic force estimate, an offset baseline, no contact-point weighting).

    ``approach`` [m], when given, starts the probe that far off the surface
    and closes the gap at ``approach_speed`` [m/s]
    (:class:`~piezocantilever.control.Approach`) before the protocol, so that
    the record holds an out-of-contact baseline, with the default
    ``reference`` of section 13.14; without it the run starts touching the
    surface. ``tip_radius`` [m] overrides the sample's for the fit;
    ``poisson`` reports E beside E*.

    Raises
    ------
    IdentificationError
        The run diverged, or its record could not be identified.
    """
    from ..control import simulate_loop
    model, truth, radius = sample_truth(sample)
    radius = tip_radius if tip_radius is not None else radius
    if approach is not None:
        protocol, loop_options = _with_approach(sensor, sample, protocol, duration,
                                                approach, approach_speed, loop_options)
    r = simulate_loop(sensor, sample=sample, trajectory=protocol, duration=duration,
                      **loop_options)
    if r.diverged:
        raise IdentificationError("the probing run diverged; nothing to identify")
    opts = FitOptions(model=model, tip_radius=radius, poisson=poisson, baseline="offset",
                      contact_weight=0.0)
    # a demand that never falls: one approach (docs/theory.md section 13.14)
    fd = r["desired_force"]
    segment = np.full(fd.size, "approach", dtype=object) \
        if approach is not None and np.all(np.diff(fd) >= 0) else None
    ident = identify_record(sensor, opts, t=r.t, voltage=r["voltage_measured"],
                            advance=r["base_measured"], segment=segment, truth=truth,
                            source="probing run", force_estimate="dynamic", base_sign=1)
    if not ident.ok:
        raise IdentificationError(f"probing run: {ident.status}")
    return CharacterizationResult(loop=r, identification=ident)


def _with_approach(sensor, sample: Sample, protocol, duration: float, gap: float,
                   speed: float, loop_options: dict):
    """(the approach then the protocol, the loop options with the reference)."""
    from ..control import Approach, ForceReference, load_trajectory
    if not (isinstance(gap, (int, float)) and math.isfinite(gap) and gap > 0):
        raise ParameterError(f"approach = {gap!r} m must be a positive gap")
    options = dict(loop_options)
    reference = options.setdefault("reference", ForceReference(
        assumed_stiffness=sample.nominal_stiffness(100e-9), integral_rate=0.0))
    first = Approach(gap=gap, speed=speed, assumed_stiffness=reference.assumed_stiffness,
                     stiffness=sensor.stiffness, then=lambda t, d=0: np.zeros_like(t))
    if isinstance(protocol, str):
        f0 = float(load_trajectory(protocol, duration=duration)(np.zeros(1))[0])
        rest = duration - first.contact_time - max(f0, 0.0) / first.press_rate
        if not rest > 0:
            raise ParameterError(f"approach = {gap!r} m: the approach and the press to the "
                                 f"protocol's first force take the whole run")
        protocol = load_trajectory(protocol, duration=rest)
    return Approach(gap=gap, speed=speed, assumed_stiffness=reference.assumed_stiffness,
                    stiffness=sensor.stiffness, then=protocol), options
