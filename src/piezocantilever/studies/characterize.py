"""MEMS sample characterisation: push on a simulated sample with a
force-controlled protocol and identify its mechanical law from the record
an experiment would have (the purpose the paper names, section IV;
docs/theory.md sections 8 and 13).

The loop (:func:`~piezocantilever.control.simulate_loop`) records the
measured bridge voltage and the stage's position sensor; the
identification is that of recorded curves
(:mod:`piezocantilever.characterization`): the force from the cantilever
model (offline exact inversion, docs/theory.md section 6 (a), at the
loop's rates), the tip deflection from the same sampled model, and the
contact law fitted with its contact point. Springs and Hertz samples are
probed by a staircase, Kelvin-Voigt samples by a sine (a staircase excites
the dashpot only during its few transients).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from ..characterization import FitOptions, Identification, identify_record
from ..control.sample import Hertz, KelvinVoigt, Sample, Spring
from ..errors import IdentificationError, ParameterError
from ..parameters import Sensor

__all__ = ["characterize", "CharacterizationResult", "MODELS", "run"]

MODELS = ("spring", "kelvin-voigt", "hertz")


def _truth(sample: Sample) -> tuple[str, dict, float | None]:
    if isinstance(sample, Spring):
        return "spring", {"stiffness": sample.stiffness}, None
    if isinstance(sample, KelvinVoigt):
        return "kelvin-voigt", {"stiffness": sample.stiffness, "damping": sample.damping}, None
    if isinstance(sample, Hertz):
        return "hertz", {"reduced_modulus": sample.modulus}, sample.radius
    raise ParameterError(f"cannot characterise a {type(sample).__name__} sample; use "
                         "spring, kelvin-voigt or hertz")


@dataclass(frozen=True)
class CharacterizationResult:
    """A probing run (:class:`~piezocantilever.control.LoopResult`) and the
    identification from its measured signals."""

    loop: object
    identification: Identification

    def to_dict(self) -> dict:
        out = self.identification.to_dict()
        out["loop"] = self.loop.to_dict()
        return out


def characterize(sensor: Sensor, *, sample: Sample, protocol: str = "staircase:0:500e-9:10",
                 duration: float = 0.1, tip_radius: float | None = None,
                 poisson: float | None = None, **loop_options) -> CharacterizationResult:
    """Probe a simulated ``sample`` with the force ``protocol`` under closed
    loop (:func:`~piezocantilever.control.simulate_loop`, options passed on)
    and identify it from the recorded voltage and base position
    (:func:`piezocantilever.characterization.identify_record`, dynamic
    force estimate; the record holds no bridge offset or drift, so the
    baseline is an offset alone)."""
    from ..control import simulate_loop
    model, truth, radius = _truth(sample)
    radius = tip_radius if tip_radius is not None else radius
    r = simulate_loop(sensor, sample=sample, trajectory=protocol, duration=duration,
                      **loop_options)
    if r.diverged:
        raise IdentificationError("the probing run diverged; nothing to identify")
    opts = FitOptions(model=model, tip_radius=radius, poisson=poisson, baseline="offset")
    ident = identify_record(sensor, opts, t=r.t, voltage=r["voltage_measured"],
                            advance=r["base_measured"], truth=truth, source="probing run",
                            force_estimate="dynamic", base_sign=1)
    if not ident.ok:
        raise IdentificationError(f"probing run: {ident.status}")
    return CharacterizationResult(loop=r, identification=ident)


# ---------------------------------------------------------------------------
def _study_samples(quick: bool):
    springs = [0.5, 5.0, 50.0]
    # Kelvin-Voigt: retardation time c/k = 40 us, visible at the loop's speed
    kv = [(k, 4e-5 * k) for k in springs]
    # Hertz with R = 20 nm: E* giving tangent stiffness of about 0.5, 5 and
    # 50 N/m at 250 nN (k_t = 1.5 c^(2/3) f^(1/3), c = (4/3) E* sqrt(R))
    R = 20e-9
    hz = []
    for kt in springs:
        c = (kt / (1.5 * 250e-9 ** (1 / 3))) ** 1.5
        hz.append(c / (4 / 3 * math.sqrt(R)))
    out = [Spring(k) for k in springs] + [KelvinVoigt(k, c) for k, c in kv] + \
        [Hertz(E, R) for E in hz]
    return out


PROTOCOL_STATIC = "staircase:0:500e-9:10"
PROTOCOL_DYNAMIC = "sine:150e-9:1000:250e-9"


def run(out_dir: Path, *, quick: bool, progress) -> dict:
    """The characterisation study: spring, Kelvin-Voigt and Hertz samples
    spanning 0.5-50 N/m under MRC-PE with the DPM (Kalman) estimate in the
    loop: springs and Hertz probed by a 10-step staircase to 500 nN,
    Kelvin-Voigt by a 1 kHz sine of 150 nN about 250 nN (a staircase
    excites the dashpot only during its few transients: measured damping
    errors of -20 to -97 % against 1-2 % with the sine up to 5 N/m); table,
    figures. For the 50 N/m Kelvin-Voigt sample the 3 nm indentation
    amplitude is 3 % of the tip deflection, so any error in the modelled
    deflection weighs 30 times more; with the force and the deflection from
    one triangle-hold model (module docstring) it is recovered to 0.01 % in k
    and 0.5 % in c (0.9 % and 0.5 % in the quick run), against +2.3 % and
    +0.4 % with a held-force model."""
    from .. import presets
    from ..io import write_csv
    from ..plotting import save_figure
    from ..plotting.characterization import plot_identification
    out = Path(out_dir)
    sensor = presets.prc400()
    duration = 0.05 if quick else 0.1
    rows = []
    table = {k: [] for k in ("sample_index", "stiffness_or_modulus_true",
                             "stiffness_or_modulus_identified", "relative_error",
                             "relative_uncertainty", "damping_true", "damping_identified",
                             "damping_relative_error")}
    for i, sample in enumerate(_study_samples(quick)):
        # damping needs motion: Kelvin-Voigt samples are probed with a 1 kHz
        # sine about 250 nN, the others with a 10-step staircase to 500 nN
        protocol = PROTOCOL_DYNAMIC if isinstance(sample, KelvinVoigt) else PROTOCOL_STATIC
        res = characterize(sensor, sample=sample, duration=duration, protocol=protocol,
                           seed=i)
        idn = res.identification
        key = "reduced_modulus" if idn.model == "hertz" else "stiffness"
        err = idn.relative_errors()
        d = idn.to_dict()
        d["sample"] = sample.to_dict()
        rows.append(d)
        progress(f"[characterize] {idn.title()} (true {idn.truth})")
        table["sample_index"].append(i)
        table["stiffness_or_modulus_true"].append(idn.truth[key])
        table["stiffness_or_modulus_identified"].append(idn.values[key])
        table["relative_error"].append(err[key])
        table["relative_uncertainty"].append(idn.uncertainties[key] / idn.values[key])
        table["damping_true"].append(idn.truth.get("damping", float("nan")))
        table["damping_identified"].append(idn.values.get("damping", float("nan")))
        table["damping_relative_error"].append(err.get("damping", float("nan")))
        if i in (1, 4, 7) or not quick:
            save_figure(plot_identification(idn), out / f"force_indentation_{i}.png")
    write_csv(out / "identification.csv", table,
              comments=["sample_index: 0-2 spring 0.5/5/50 N/m, 3-5 Kelvin-Voigt (c/k = "
                        "40 us), 6-8 Hertz R = 20 nm; stiffness N/m, modulus Pa, damping "
                        "N s/m"])
    worst = {m: max(abs(r["relative_errors"][p]) for r in rows if r["model"] == m)
             for m, p in (("spring", "stiffness"), ("kelvin-voigt", "stiffness"),
                          ("hertz", "reduced_modulus"))}
    worst["kelvin-voigt damping"] = max(abs(r["relative_errors"]["damping"]) for r in rows
                                        if r["model"] == "kelvin-voigt")
    return {"samples": rows, "worst_relative_error": worst, "duration_s": duration,
            "protocols": {"spring, hertz": PROTOCOL_STATIC, "kelvin-voigt": PROTOCOL_DYNAMIC}}
