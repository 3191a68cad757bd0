"""Stage: exact Bouc-Wen jumps against numerical integration, saturation
value, loop width, second-order step response, validation."""

import math

import numpy as np
import pytest
import scipy.integrate

from piezocantilever.control import BoucWen, PositionSensor, Stage
from piezocantilever.control.stage import bouc_wen_jump
from piezocantilever.errors import ParameterError

AG, B, G = 0.24e-7, 0.012, 0.008


def _integrate(h0, du):
    """dh/du = alpha g - beta sgn(du) h - gamma |h| along a monotone sweep."""
    s = 1.0 if du > 0 else -1.0

    def rhs(u, h):
        return [AG - B * s * h[0] - G * abs(h[0])]
    sol = scipy.integrate.solve_ivp(rhs, (0.0, du), [h0], rtol=1e-12, atol=1e-20,
                                    max_step=abs(du) / 200)
    return sol.y[0, -1]


@pytest.mark.parametrize("h0", [0.0, 5e-7, -5e-7, 1.9e-6, -1.9e-6])
@pytest.mark.parametrize("du", [3.0, -3.0, 80.0, -80.0, 0.2])
def test_bouc_wen_jump_matches_integration(h0, du):
    assert bouc_wen_jump(h0, du, AG, B, G) == pytest.approx(_integrate(h0, du), rel=1e-8,
                                                             abs=1e-17)


def test_bouc_wen_saturates_at_closed_form():
    # a long monotone sweep: h -> alpha g_s / (beta + gamma)
    assert bouc_wen_jump(0.0, 5000.0, AG, B, G) == pytest.approx(AG / (B + G), rel=1e-12)
    assert bouc_wen_jump(0.0, -5000.0, AG, B, G) == pytest.approx(-AG / (B + G), rel=1e-12)


def test_piecewise_jumps_equal_one_jump():
    h1 = bouc_wen_jump(2e-7, 40.0, AG, B, G)
    h = 2e-7
    for _ in range(400):
        h = bouc_wen_jump(h, 0.1, AG, B, G)
    assert h == pytest.approx(h1, rel=1e-12)


def test_hysteresis_loop_width_is_10_to_15_percent_of_travel():
    st = Stage()
    u = np.concatenate([np.linspace(0, 120, 1201), np.linspace(120, 0, 1201)])
    a = st.quasi_static(u)
    up, down = a[:1201], a[1201:][::-1]
    width = np.max(np.abs(up - down))
    assert 0.10 <= width / (st.travel[1] - st.travel[0]) <= 0.15


def test_no_hysteresis_is_linear():
    st = Stage(hysteresis=None)
    u = np.linspace(0, 100, 50)
    np.testing.assert_allclose(st.quasi_static(u), st.gain * u, rtol=0, atol=1e-18)


def test_input_gain():
    st = Stage()
    assert st.input_gain == pytest.approx((2 * math.pi * 3e3) ** 2 * 0.1e-6)


@pytest.mark.parametrize("kwargs, match", [
    ({"resonance_hz": -1.0}, "resonance_hz"),
    ({"damping_ratio": 0.0}, "damping_ratio"),
    ({"gain": float("nan")}, "gain"),
    ({"travel": (12e-6, 0.0)}, "travel"),
    ({"voltage_limits": (0.0, float("inf"))}, "voltage_limits"),
    ({"hysteresis": 3}, "hysteresis"),
])
def test_stage_rejects_bad_values(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        Stage(**kwargs)


@pytest.mark.parametrize("kwargs, match", [
    ({"alpha": 0.0}, "alpha"), ({"beta": -1.0}, "beta"), ({"gamma": 0.02}, "gamma"),
])
def test_bouc_wen_rejects_bad_values(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        BoucWen(**kwargs)


def test_position_sensor_rejects_negative_noise():
    with pytest.raises(ParameterError, match="noise_rms"):
        PositionSensor(noise_rms=-1e-9)
