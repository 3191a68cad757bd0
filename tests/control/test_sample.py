"""Sample laws and the implicit contact solution."""

import math

import numpy as np
import pytest

from piezocantilever.control import (CallableSample, Hertz, KelvinVoigt, Spring, Surface,
                                     parse_sample)
from piezocantilever.errors import ParameterError
from piezocantilever.signals import parse_signal

ALPHA, BETA = 0.3, 1.5e4  # [m/N], [m/(N s)]: typical sub-step compliances


def test_spring_solution_closed_form():
    k, d = 5.0, 40e-9
    # f = k (d - alpha f)  =>  f = k d / (1 + k alpha)
    assert Spring(k).solve(d, 0.0, ALPHA, BETA) == pytest.approx(k * d / (1 + k * ALPHA))


@pytest.mark.parametrize("sample", [Spring(5.0), KelvinVoigt(5.0, 2e-4),
                                    Hertz(6e7, 20e-9)])
@pytest.mark.parametrize("d_star, rate", [(40e-9, 0.0), (5e-9, 2e-4), (80e-9, -1e-4)])
def test_solution_satisfies_the_law(sample, d_star, rate):
    f = sample.solve(d_star, rate, ALPHA, BETA)
    assert f >= 0
    d, dd = d_star - ALPHA * f, rate - BETA * f
    assert f == pytest.approx(float(sample.force(d, dd)), rel=1e-10, abs=1e-22)


@pytest.mark.parametrize("sample", [Spring(5.0), KelvinVoigt(5.0, 2e-4), Hertz(6e7, 20e-9)])
def test_no_force_out_of_contact(sample):
    assert sample.solve(-1e-9, 0.0, ALPHA, BETA) == 0.0
    assert float(sample.force(-1e-9, 0.0)) == 0.0


def test_kelvin_voigt_lifts_off_a_fast_retraction():
    # indentation positive but receding faster than k d / c: no adhesion, f = 0
    kv = KelvinVoigt(5.0, 2e-4)
    assert kv.solve(1e-9, -1.0, ALPHA, BETA) == 0.0


def test_callable_sample_matches_builtin_hertz():
    hz = Hertz(6e7, 20e-9)
    user = CallableSample(function=lambda d, r: hz.coefficient * max(d, 0.0) ** 1.5,
                          stiffness=5.0)
    assert user.solve(30e-9, 0.0, ALPHA, BETA) == pytest.approx(
        hz.solve(30e-9, 0.0, ALPHA, BETA), rel=1e-9)


def test_hertz_tangent_stiffness():
    hz = Hertz(6e7, 20e-9)
    f = 250e-9
    d = hz.indentation_for(f)
    num = (hz.force(d * (1 + 1e-6)) - hz.force(d * (1 - 1e-6))) / (2e-6 * d)
    assert hz.nominal_stiffness(f) == pytest.approx(float(num), rel=1e-6)
    assert hz.coefficient == pytest.approx(4 / 3 * 6e7 * math.sqrt(20e-9))


def test_surface_drift():
    s = Surface(position=1e-6, drift=parse_signal("ramp:1e-8"))
    z, zd = s.at(np.array([0.0, 2.0]))
    np.testing.assert_allclose(z, [1e-6, 1.02e-6])
    np.testing.assert_allclose(zd, [1e-8, 1e-8])


def test_parse_sample():
    assert parse_sample("spring:5") == Spring(5.0)
    assert parse_sample("kelvin-voigt:5:2e-4") == KelvinVoigt(5.0, 2e-4)
    assert parse_sample("hertz:1e9:2e-8") == Hertz(1e9, 2e-8)


@pytest.mark.parametrize("spec, match", [
    ("glue:5", "unknown sample kind"), ("spring", "takes 1 numbers"),
    ("spring:x", "numbers"), ("spring:-5", "positive"), ("kelvin-voigt:5", "takes 2"),
    ("hertz:1e9:0", "positive"),
])
def test_parse_sample_rejects(spec, match):
    with pytest.raises(ParameterError, match=match):
        parse_sample(spec)


def test_callable_sample_rejects_negative_force():
    s = CallableSample(function=lambda d, r: -1.0, stiffness=1.0)
    with pytest.raises(ParameterError, match=">= 0"):
        s.force(1e-9, 0.0)
