"""Probing a simulated sample: push on it with a force-controlled protocol
and identify its law from the record an experiment would have (the purpose
the paper names, section IV; docs/theory.md sections 8 and 13).

The loop (:func:`piezocantilever.control.simulate_loop`) records the
measured bridge voltage and the stage's position sensor; the identification
is that of recorded curves (:func:`~piezocantilever.characterization.identify_record`):
the force from the cantilever model (offline exact inversion,
docs/theory.md section 6.6, at the loop's rates), the tip deflection from
the same sampled model, and the contact law fitted with its contact point,
finished with the lever in series (docs/theory.md section 13.1).
"""

from __future__ import annotations

from dataclasses import dataclass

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
                 duration: float = 0.1, tip_radius: float | None = None,
                 poisson: float | None = None, **loop_options) -> CharacterizationResult:
    """Probe a simulated ``sample`` with the force ``protocol`` (a signal spec or
    a trajectory object :func:`piezocantilever.control.simulate_loop` takes)
    under closed loop (options passed on) and identify it from the recorded
    voltage and base position (dynamic force estimate; the record holds no
    bridge offset or drift, so the baseline is an offset alone). The
    residuals near the contact point are not faded out: the simulated sample
    follows its law up to the contact point, with none of the surface layers
    and roughness the weighting of real curves guards against.

    Raises
    ------
    IdentificationError
        The run diverged, or its record could not be identified.
    """
    from ..control import simulate_loop
    model, truth, radius = sample_truth(sample)
    radius = tip_radius if tip_radius is not None else radius
    r = simulate_loop(sensor, sample=sample, trajectory=protocol, duration=duration,
                      **loop_options)
    if r.diverged:
        raise IdentificationError("the probing run diverged; nothing to identify")
    opts = FitOptions(model=model, tip_radius=radius, poisson=poisson, baseline="offset",
                      contact_weight=0.0)
    ident = identify_record(sensor, opts, t=r.t, voltage=r["voltage_measured"],
                            advance=r["base_measured"], truth=truth, source="probing run",
                            force_estimate="dynamic", base_sign=1)
    if not ident.ok:
        raise IdentificationError(f"probing run: {ident.status}")
    return CharacterizationResult(loop=r, identification=ident)
