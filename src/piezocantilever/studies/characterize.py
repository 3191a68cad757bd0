"""The MEMS sample characterisation study (the purpose the paper names,
section IV): springs, Kelvin-Voigt solids and Hertz samples probed in closed
loop and identified from the recorded curves by
:func:`piezocantilever.characterization.probe.characterize`. The samples,
the protocols and their reasons: docs/theory.md section 13.15.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..characterization.probe import CharacterizationResult, characterize
from ..control.sample import Hertz, KelvinVoigt, Sample, Spring
from . import write_outputs

__all__ = ["characterize", "CharacterizationResult", "MODELS", "run"]

MODELS = ("spring", "kelvin-voigt", "hertz")


def _study_samples():
    # the samples and the reasons for their values: docs/theory.md section 13.15
    springs = [0.5, 5.0, 20.0]
    kv = [(k, 4e-5 * k) for k in (0.5, 5.0, 50.0)]  # retardation time c/k = 40 us
    # Hertz: E* giving a tangent stiffness k_t = 1.5 c^(2/3) f^(1/3) at 250 nN
    R = HERTZ_TIP_RADIUS
    hz = [(kt / (1.5 * 250e-9 ** (1 / 3))) ** 1.5 / (4 / 3 * math.sqrt(R)) for kt in springs]
    return [Spring(k) for k in springs] + [KelvinVoigt(k, c) for k, c in kv] + \
        [Hertz(E, R) for E in hz]


PROTOCOL_STATIC = "staircase:0:500e-9:10"
APPROACH = 400e-9  # the gap the static protocol's approach closes [m]
HERTZ_TIP_RADIUS = 20e-6  # [m]
PROTOCOL_DYNAMIC = "sine:150e-9:1000:250e-9"

# the quantities of the table, with their SI units
_QUANTITIES = (("stiffness", "N/m"), ("reduced_modulus", "Pa"), ("damping", "N s/m"))


def _label(sample: Sample) -> str:
    """The sample in words and numbers, e.g. ``hertz E*=2.04e+06Pa R=2e-08m``."""
    if isinstance(sample, Spring):
        return f"spring k={sample.stiffness:.4g}N/m"
    if isinstance(sample, KelvinVoigt):
        return f"kelvin-voigt k={sample.stiffness:.4g}N/m c={sample.damping:.4g}Ns/m"
    return f"hertz E*={sample.modulus:.4g}Pa R={sample.tip_radius:.4g}m"


def _table(rows: list) -> dict:
    """identification.csv: one row per sample, named in words; true and
    identified values, standard errors and relative errors, units in the
    column names (NaN where a sample has no such parameter)."""
    from ..io import key
    cols = {"sample": np.array([r["label"] for r in rows], dtype=object),
            "model": np.array([r["model"] for r in rows], dtype=object),
            "figure": np.array([r["figure"] or "none" for r in rows], dtype=object)}

    def num(part, name):
        return np.array([math.nan if r[part].get(name) is None else float(r[part][name])
                         for r in rows])
    for name, unit in _QUANTITIES:
        for part, field in (("true", "truth"), ("identified", "values"),
                            ("sd", "uncertainties")):
            cols[key(f"{name}_{part}", unit)] = num(field, name)
        cols[f"{name}_relative_error"] = num("relative_errors", name)
    return cols


def run(out_dir: Path, *, quick: bool, progress) -> dict:
    """The characterisation study: spring and Hertz samples of 0.5-20 N/m and
    Kelvin-Voigt samples of 0.5-50 N/m under MRC-PE with the DPM (Kalman)
    estimate in the loop: springs and Hertz probed by a 10-step staircase
    to 500 nN after an approach from 400 nm off the surface at 100 um/s,
    Kelvin-Voigt by a 1 kHz sine of 150 nN about 250 nN; table
    (identification.csv) and figures. The errors and standard errors it
    measures are printed through ``progress`` and returned."""
    from .. import presets
    sensor, duration = presets.prc400(), 0.05 if quick else 0.1
    rows = []
    for i, sample in enumerate(_study_samples()):
        dynamic = isinstance(sample, KelvinVoigt)
        res = characterize(sensor, sample=sample, duration=duration,
                           protocol=PROTOCOL_DYNAMIC if dynamic else PROTOCOL_STATIC,
                           approach=None if dynamic else APPROACH, seed=i)
        idn = res.identification
        d = dict(idn.to_dict(), sample=sample.to_dict(), label=_label(sample), figure=None)
        if i in (1, 4, 7) or not quick:
            d["figure"] = f"force_indentation_{idn.model.replace('-', '_')}_{i}.png"
            write_outputs(out_dir, figures={d["figure"]: res.plot()})
        rows.append(d)
        errs = ", ".join(f"{k} {100 * e:+.3f} % (standard error "
                         f"{100 * idn.uncertainties[k] / idn.truth[k]:.3f} %)"
                         for k, e in idn.relative_errors().items())
        progress(f"[characterize] {d['label']}: {errs}; quality {idn.quality['score']:.2f}, "
                 f"flags {', '.join(idn.quality['flags']) or 'none'}")
        for name, value in idn.truth.items():
            progress(f"[characterize]   true {name} = {value:.6g} {idn.units[name]}, "
                     f"identified {idn.values[name]:.6g} {idn.units[name]}")
    write_outputs(out_dir, {"identification.csv": _table(rows)})
    worst = {name: max(abs(r["relative_errors"][p]) for r in rows if r["model"] == m)
             for name, m, p in (("spring", "spring", "stiffness"),
                                ("kelvin-voigt", "kelvin-voigt", "stiffness"),
                                ("hertz", "hertz", "reduced_modulus"),
                                ("kelvin-voigt damping", "kelvin-voigt", "damping"))}
    return {"samples": rows, "worst_relative_error": worst, "duration_s": duration,
            "lowest_quality_score": min(r["quality"]["score"] for r in rows),
            "approach_m": APPROACH,
            "protocols": {"spring, hertz": f"approach then {PROTOCOL_STATIC}",
                          "kelvin-voigt": PROTOCOL_DYNAMIC}}
