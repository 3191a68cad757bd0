"""Identification: exact recovery from synthetic records built from the
laws themselves, closed-loop recovery within the issue's tolerances, the
CSV path, bad input."""

import math

import numpy as np
import pytest

from piezocantilever import presets
from piezocantilever.control import Hertz, KelvinVoigt, Spring
from piezocantilever.io import write_csv
from piezocantilever.studies.characterize import (IdentificationError, characterize,
                                                  identify, identify_from_csv)

SENSOR = presets.prc400()
K_C = SENSOR.stiffness
DT = 1e-5


def _record(force, x):
    """Stage advance that gives indentation coordinate x for force f."""
    return x + force / K_C


def test_spring_exact():
    t = np.arange(20000) * DT
    x0 = 2e-6
    x = x0 + 100e-9 * (t / t[-1])
    f = 5.0 * (x - x0)
    idn = identify("spring", dt=DT, force=f, advance=_record(f, x), cantilever_stiffness=K_C)
    assert idn.values["stiffness"] == pytest.approx(5.0, rel=1e-10)
    assert idn.values["contact_point"] == pytest.approx(x0, rel=1e-10)
    assert np.max(np.abs(idn.residuals)) < 1e-18


def test_kelvin_voigt_exact():
    t = np.arange(40000) * DT
    x0 = 2e-6
    w = 2 * math.pi * 500
    d = 50e-9 + 30e-9 * np.sin(w * t)
    f = 5.0 * d + 2e-4 * 30e-9 * w * np.cos(w * t)
    idn = identify("kelvin-voigt", dt=DT, force=f, advance=_record(f, x0 + d),
                   cantilever_stiffness=K_C)
    assert idn.values["stiffness"] == pytest.approx(5.0, rel=1e-4)
    assert idn.values["damping"] == pytest.approx(2e-4, rel=1e-3)


def test_hertz_exact():
    hz = Hertz(6e7, 20e-9)
    x0 = 2e-6
    d = np.linspace(0, 60e-9, 30000)
    f = hz.force(d)
    idn = identify("hertz", dt=DT, force=f, advance=_record(f, x0 + d),
                   cantilever_stiffness=K_C, tip_radius=20e-9)
    assert idn.values["modulus"] == pytest.approx(6e7, rel=1e-6)
    assert idn.values["contact_point"] == pytest.approx(x0, abs=1e-12)


def test_spring_noisy_uncertainty_is_honest():
    # white noise on the force: the 1-sigma band must cover the truth at
    # about the stated rate; check |error| < 4 sigma on several seeds
    t = np.arange(20000) * DT
    x = 2e-6 + 100e-9 * (t / t[-1])
    hits = 0
    for seed in range(8):
        f = 5.0 * (x - 2e-6) + np.random.default_rng(seed).normal(0, 2e-9, t.size)
        idn = identify("spring", dt=DT, force=f, advance=_record(f, x) * 0 + x + f / K_C,
                       cantilever_stiffness=K_C)
        hits += abs(idn.values["stiffness"] - 5.0) < 4 * idn.uncertainties["stiffness"]
    assert hits == 8


@pytest.mark.parametrize("sample, protocol, tol", [
    (Spring(5.0), "staircase:0:500e-9:10", {"stiffness": 0.02}),
    (Spring(50.0), "staircase:0:500e-9:10", {"stiffness": 0.02}),
    (KelvinVoigt(5.0, 2e-4), "sine:150e-9:1000:250e-9", {"stiffness": 0.02, "damping": 0.10}),
    (Hertz(6.45e7, 20e-9), "staircase:0:500e-9:10", {"modulus": 0.05}),
])
def test_closed_loop_characterization(sample, protocol, tol):
    res = characterize(SENSOR, sample=sample, protocol=protocol, duration=0.05)
    err = res.identification.relative_errors()
    for name, t in tol.items():
        assert abs(err[name]) < t, (name, err)


def test_identify_from_csv(tmp_path):
    res = characterize(SENSOR, sample=Spring(5.0), duration=0.05)
    r = res.loop
    write_csv(tmp_path / "rec.csv", {"time": r.t, "voltage": r["voltage_measured"],
                                     "base_position": r["base_measured"]})
    idn = identify_from_csv(tmp_path / "rec.csv", SENSOR, "spring")
    assert idn.values["stiffness"] == pytest.approx(res.identification.values["stiffness"],
                                                    rel=1e-9)
    write_csv(tmp_path / "bad.csv", {"time": r.t, "volts": r["voltage_measured"]})
    with pytest.raises(IdentificationError, match="missing columns"):
        identify_from_csv(tmp_path / "bad.csv", SENSOR, "spring")


@pytest.mark.parametrize("kwargs, match", [
    (dict(model="maxwell"), "model"),
    (dict(model="hertz"), "tip radius"),
    (dict(force=np.full(100, np.nan)), "finite"),
    (dict(force=np.zeros(5)), "one length"),
])
def test_identify_rejects(kwargs, match):
    base = dict(model="spring", dt=DT, force=np.linspace(0, 1e-7, 100),
                advance=np.linspace(2e-6, 2.1e-6, 100), cantilever_stiffness=K_C)
    base.update(kwargs)
    with pytest.raises(IdentificationError, match=match):
        identify(**base)
