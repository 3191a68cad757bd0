"""Identification of simulated samples: exact recovery from records built
from the laws themselves, closed-loop recovery within the issue's
tolerances, the CSV path, bad input."""

import math

import numpy as np
import pytest

from piezocantilever import presets
from piezocantilever.characterization import (FitOptions, IdentificationError,
                                              identify_arrays, identify_file)
from piezocantilever.control import Hertz, KelvinVoigt, Spring
from piezocantilever.errors import InputError
from piezocantilever.io import write_csv
from piezocantilever.studies.characterize import characterize

SENSOR = presets.prc400()
K_C = SENSOR.stiffness
DT = 1e-5


def _approach(x0, depth, n):
    """Tip positions from 1 um before contact to ``depth`` past it."""
    return np.linspace(x0 - 1e-6, x0 + depth, n)


def test_spring_exact():
    x0 = 2e-6
    x = _approach(x0, 100e-9, 20000)
    f = 5.0 * np.maximum(x - x0, 0)
    idn = identify_arrays(FitOptions(model="spring", baseline="none"), force=f,
                          advance=x + f / K_C, cantilever_stiffness=K_C)
    assert idn.values["stiffness"] == pytest.approx(5.0, rel=1e-5)
    assert idn.values["contact_point"] == pytest.approx(x0, abs=1e-12)


def test_kelvin_voigt_exact():
    t = np.arange(40000) * DT
    x0 = 2e-6
    w = 2 * math.pi * 500
    d = 50e-9 + 30e-9 * np.sin(w * t)
    f = 5.0 * d + 2e-4 * 30e-9 * w * np.cos(w * t)
    idn = identify_arrays(FitOptions(model="kelvin-voigt"), t=t, force=f,
                          advance=x0 + d + f / K_C, cantilever_stiffness=K_C)
    assert idn.values["stiffness"] == pytest.approx(5.0, rel=1e-4)
    assert idn.values["damping"] == pytest.approx(2e-4, rel=1e-3)


def test_hertz_exact():
    hz = Hertz(6e7, 20e-9)
    x0 = 2e-6
    x = _approach(x0, 60e-9, 30000)
    f = hz.force(x - x0)
    idn = identify_arrays(FitOptions(model="hertz", tip_radius=20e-9), force=f,
                          advance=x + f / K_C, cantilever_stiffness=K_C)
    # the optimiser's tolerance on noiseless data
    assert idn.values["reduced_modulus"] == pytest.approx(6e7, rel=1e-5)
    assert idn.values["contact_point"] == pytest.approx(x0, abs=1e-12)


def _stiffer_lever():
    """The PRC-400 preset 1.5 times as thick: 3.4 times as stiff."""
    return SENSOR.with_cantilever(thickness=1.5 * SENSOR.cantilever.thickness)


def _hertz_of_tangent_stiffness(kt, R=20e-9, f=250e-9):
    """The Hertz sample of tangent stiffness ``kt`` [N/m] at force ``f``:
    k_t = 1.5 c^(2/3) f^(1/3) with f = c d^1.5, c = (4/3) E* sqrt(R)."""
    c = (kt / (1.5 * f ** (1 / 3))) ** 1.5
    return Hertz(c / (4 / 3 * math.sqrt(R)), R)


@pytest.mark.parametrize("lever", ["prc400", "stiffer"])
@pytest.mark.parametrize("sample, protocol", [
    (Spring(5.0), "staircase:0:500e-9:10"),
    (Spring(50.0), "staircase:0:500e-9:10"),
    (KelvinVoigt(5.0, 2e-4), "sine:150e-9:1000:250e-9"),
    (KelvinVoigt(0.5, 2e-5), "sine:150e-9:1000:250e-9"),
    (_hertz_of_tangent_stiffness(5.0), "staircase:0:500e-9:10"),
    (_hertz_of_tangent_stiffness(50.0), "staircase:0:500e-9:10"),
])
def test_closed_loop_characterization_against_the_true_sample(lever, sample, protocol):
    # the sample's own parameters are the reference; samples up to 35 times as
    # stiff as the lever, whose indentation is a small difference of the base
    # advance and the tip deflection
    sensor = SENSOR if lever == "prc400" else _stiffer_lever()
    res = characterize(sensor, sample=sample, protocol=protocol, duration=0.05, seed=3)
    idn = res.identification
    assert idn.ok
    for name, err in idn.relative_errors().items():
        sd = idn.uncertainties[name] / idn.truth[name]
        # within 1 % (damping: 3 %, the dashpot being seen only through the
        # sine's rate), and within three of its stated standard errors (for
        # the Kelvin-Voigt fit these hold the force estimate's hold error,
        # which does not average out over seeds)
        # (2 % for the Hertz sample 35 times as stiff as the stiffer lever: its
        # record starts in contact, without a baseline, and its stated
        # standard error is near 1 %)
        stiff_hertz = isinstance(sample, Hertz) and lever == "stiffer" and sd > 0.005
        bound = 0.03 if name == "damping" else 0.02 if stiff_hertz else 0.01
        assert abs(err) < bound, (name, err, sd)
        assert abs(err) < 3.0 * sd, (name, err, sd)


def test_state_variable_filter_of_a_sine():
    # the filter's steady response to a sine is F(j w) and j w F(j w) times it,
    # F(s) = w_f^2 / (s^2 + sqrt(2) w_f s + w_f^2); the triangle hold is exact
    # for a piecewise-linear record and within (w dt)^2 / 12 of a sine
    from piezocantilever.characterization.dynamic import _svf
    wf, w = 2 * math.pi * 2e3, 2 * math.pi * 1e3
    t = np.arange(20000) * DT
    x = np.sin(w * t)
    Fx, sFx = _svf(x, DT, wf)
    H = wf ** 2 / ((1j * w) ** 2 + math.sqrt(2) * wf * 1j * w + wf ** 2)
    tail = t > 0.1  # past the start-up transient
    tol = 2 * (w * DT) ** 2 / 12
    assert np.max(np.abs(Fx[tail] - np.imag(H * np.exp(1j * w * t[tail])))) < tol
    assert np.max(np.abs(sFx[tail] - np.imag(1j * w * H * np.exp(1j * w * t[tail])))) < tol * w


def test_identify_from_csv(tmp_path):
    res = characterize(SENSOR, sample=Spring(5.0), duration=0.05)
    r = res.loop
    write_csv(tmp_path / "rec.csv", {"time": r.t, "voltage": r["voltage_measured"],
                                     "base_position": r["base_measured"]})
    # the options of the probing run (no contact-point weighting)
    opts = FitOptions(model="spring", baseline="offset", contact_weight=0.0)
    idn = identify_file(tmp_path / "rec.csv", SENSOR, opts, force_estimate="dynamic")
    # the CSV holds the record to 12 digits
    assert idn.values["stiffness"] == pytest.approx(res.identification.values["stiffness"],
                                                    rel=1e-6)
    write_csv(tmp_path / "bad.csv", {"time": r.t, "volts": r["voltage_measured"]})
    with pytest.raises(InputError, match="needs one of the columns voltage, force"):
        identify_file(tmp_path / "bad.csv", SENSOR, opts)


@pytest.mark.parametrize("kwargs, match", [
    (dict(model="maxwell"), "model"),
    (dict(model="hertz"), "tip radius"),
    (dict(model="cone"), "half angle"),
])
def test_options_reject(kwargs, match):
    with pytest.raises(IdentificationError, match=match):
        FitOptions(**kwargs)


@pytest.mark.parametrize("kwargs, match", [
    (dict(force=np.full(100, np.nan)), "finite"),
    (dict(force=np.zeros(5)), "one length"),
])
def test_identify_rejects(kwargs, match):
    base = dict(force=np.linspace(0, 1e-7, 100), advance=np.linspace(2e-6, 2.1e-6, 100),
                cantilever_stiffness=K_C)
    base.update(kwargs)
    with pytest.raises(IdentificationError, match=match):
        identify_arrays(FitOptions(model="spring"), **base)
