"""Signal specifications: parsing rules and analytic derivatives."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from piezocantilever import ParameterError
from piezocantilever.signals import parse_signal


@pytest.mark.parametrize("spec", ["sine:2e-9:3e3:1e-9", "chirp:1e-9:1e3:5e4",
                                  "pulse:1e-7:2e-4:1e-4", "ramp:3e-6", "triangle:0:1:2e-3"])
def test_derivatives_match_finite_differences(spec):
    sig = parse_signal(spec, duration=1e-3)
    t = np.linspace(1.3e-4, 9.1e-4, 50)
    h = 1e-9
    for d in (1, 2):
        fd = (sig(t + h, d - 1) - sig(t - h, d - 1)) / (2 * h)
        scale = np.max(np.abs(sig(t, d))) + 1e-30
        assert np.max(np.abs(fd - sig(t, d))) / scale < 1e-4


def test_levels():
    t = np.array([0.0, 0.24e-3, 0.26e-3, 0.99e-3])
    np.testing.assert_allclose(parse_signal("staircase:0:4:4", duration=1e-3)(t), [1, 1, 2, 4])
    np.testing.assert_allclose(parse_signal("step:5:0.25e-3")(t), [0, 0, 5, 5])
    np.testing.assert_allclose(parse_signal("ramp:0:2:0.5e-3")(t), [0, 0.96, 1.04, 2])


@pytest.mark.parametrize("spec, match", [
    ("boing:1", "unknown signal kind"),
    ("sine:1", "takes 2 to 3 numbers"),
    ("sine:1:-5", "frequency must be > 0"),
    ("step:abc", "must be numbers"),
    ("step:inf", "finite"),
    ("staircase:0:1:2.5", "whole number"),
    ("ramp:0:1", "takes 1 to 3 numbers"),
])
def test_bad_specs(spec, match):
    with pytest.raises(ParameterError, match=match):
        parse_signal(spec, duration=1.0, name="--force")


def test_chirp_needs_duration():
    with pytest.raises(ParameterError, match="duration"):
        parse_signal("chirp:1:1:2")


@given(st.text(max_size=30))
@settings(max_examples=100, deadline=None)
def test_parser_only_raises_parameter_error(text):
    try:
        parse_signal(text, duration=1.0)
    except ParameterError:
        pass
