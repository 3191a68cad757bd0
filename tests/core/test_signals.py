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


@pytest.mark.parametrize("spec, unit, args", [
    ("sine:2 nm:3 kHz", "m", (2e-9, 3e3)),
    ("sine:150 nN:1 kHz:250 nN", "N", (150e-9, 1e3, 250e-9)),
    ("ramp:10 nm/s", "m", (1e-8,)),
    ("ramp:0:200 nN:50 ms", "N", (0.0, 200e-9, 0.05)),
    ("pulse:1e-7:20 us:0.1 ms", "N", (1e-7, 20e-6, 1e-4)),
    ("step:3 m/s^2", "m/s^2", (3.0,)),
])
def test_specs_take_units(spec, unit, args):
    assert parse_signal(spec, duration=1.0, unit=unit).args == pytest.approx(args)


@pytest.mark.parametrize("spec, unit", [("sine:2 nm:3 kHz", "N"), ("sine:2e-9:3 ms", "m"),
                                        ("ramp:1 nm:2 nm:3 nm", "m")])
def test_specs_refuse_the_wrong_dimension(spec, unit):
    with pytest.raises(ParameterError, match="dimension"):
        parse_signal(spec, duration=1.0, unit=unit, name="--base")


def test_every_command_reads_one_grammar(tmp_path):
    from piezocantilever.cli.main import main
    out = tmp_path / "r.csv"
    assert main(["simulate", "--preset", "prc400", "--modes", "2", "--base", "sine:2 nm:3 kHz",
                 "--force", "ramp:0:100 nN:0.5 ms", "--duration", "1 ms", "--rate", "1 MHz",
                 "--out", str(out)]) == 0
    import pandas as pd
    d = pd.read_csv(out)
    assert d["base_position_m"].abs().max() == pytest.approx(2e-9, rel=1e-3)
    assert d["force_n"].iloc[-1] == pytest.approx(100e-9)
