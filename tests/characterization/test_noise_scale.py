"""The noise level of the dynamic force estimate (docs/theory.md section
13.5): its band limit correlates the noise, so that the first-difference
level understates its standard deviation by the ratio the estimator's own
impulse response gives. Checked on white noise drawn at random."""

import numpy as np
import pytest

from piezocantilever import presets
from piezocantilever.characterization.baseline import noise_level
from piezocantilever.characterization.records import _dynamic, _noise_scale

SENSOR = presets.prc400()


@pytest.mark.parametrize("dt", [1e-5, 2e-5])
def test_the_scale_turns_the_white_level_into_the_standard_deviation(dt):
    n = 40000
    t = np.arange(n) * dt
    rng = np.random.default_rng(7)
    # the bridge's Johnson noise at the sample rate, and a still stage
    v = rng.normal(0.0, 8e-7, n)
    a = np.full(n, 2e-6)
    f, _, _ = _dynamic(SENSOR, t, v, a, dt, 4)
    scale = _noise_scale(SENSOR, dt, 4)
    assert scale > 1.5  # the correlation is not small
    # the sample standard deviation of 40000 correlated draws: a few per cent
    assert np.std(f) == pytest.approx(noise_level(f) * scale, rel=0.04)


def test_a_probing_record_keeps_a_white_scale_on_the_quasi_static_route():
    from piezocantilever.characterization.reading import RawCurve
    from piezocantilever.characterization.records import prepare_curve
    n = 4000
    t = np.arange(n) * 1e-5
    a = 2e-6 + 1e-9 * np.arange(n)
    raw = RawCurve(source="white", columns={"time": t, "voltage": np.zeros(n),
                                            "base_position": a})
    curve = prepare_curve(raw, SENSOR, force_estimate="quasi-static", base_sign=1)
    assert curve.noise_scale == 1.0
