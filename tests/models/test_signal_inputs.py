"""Inputs built from signals (``models.simulate.signal_inputs``, what a
streamed ``simulate`` run calls chunk by chunk): the force derivatives are
the signal's own closed forms."""

import numpy as np
import pytest

from piezocantilever import presets
from piezocantilever.models import dpm
from piezocantilever.models.simulate import signal_inputs
from piezocantilever.models.statespace import LinearModel
from piezocantilever.parameters import ParameterError
from piezocantilever.signals import parse_signal


def test_paper_inputs_take_the_force_derivatives():
    paper = dpm(presets.prc400(), 2, form="static-correction").derivative_inputs
    f = parse_signal("sine:1e-7:1e4", duration=1e-3)
    a = parse_signal("sine:5:2e4", duration=1e-3)
    t = np.linspace(0, 1e-4, 7)
    u = signal_inputs(paper, force=f, base_acceleration=a)(t)
    w = 2 * np.pi * 1e4
    np.testing.assert_allclose(u[1], 1e-7 * np.sin(w * t), atol=1e-22)
    np.testing.assert_allclose(u[2], 1e-7 * w * np.cos(w * t), rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(u[3], -1e-7 * w ** 2 * np.sin(w * t), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(u[0], 5 * np.sin(2 * np.pi * 2e4 * t), atol=1e-13)


def test_signal_for_unknown_input_is_refused():
    m = dpm(presets.prc400(), 1).realization
    odd = LinearModel(A=m.A, B=m.B[:, :1], C=m.C, D=m.D[:, :1], input_names=("voltage_in",),
                      output_names=m.output_names, state_names=m.state_names)
    with pytest.raises(ParameterError, match="model input 'voltage_in' has no signal"):
        signal_inputs(odd)
