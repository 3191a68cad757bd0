"""make_estimator / estimate_force: names, options and shapes."""

import numpy as np
import pytest

from piezocantilever.estimation import ForceEstimator, estimate_force, make_estimator

DT = 1e-6


@pytest.mark.parametrize("name", ["paper", "inverse", "kalman", "lpm", "offline"])
def test_every_method_builds_and_names_itself(sensor, name):
    est = make_estimator(name, sensor, dt=DT)
    assert isinstance(est, ForceEstimator) and est.name == name and est.dt == DT
    assert est.notes
    res = estimate_force(name, sensor, t=np.arange(400) * DT, voltage=np.zeros(400))
    assert res.force.shape == (400,) and res.method == name
    assert (res.force_std is not None) == (name == "kalman")


@pytest.mark.parametrize("name", ["inverse", "kalman", "lpm"])
def test_linear_ones_expose_their_filter(sensor, name):
    dm = make_estimator(name, sensor, dt=DT).discrete_filter()
    assert dm.Bd.shape[1] == 2 and dm.dt == DT


def test_paper_has_no_linear_filter(sensor):
    assert make_estimator("paper", sensor, dt=DT).discrete_filter() is None


@pytest.mark.parametrize("kwargs,exc,match", [
    (dict(name="magic"), ValueError, r"estimator 'magic' is unknown"),
    (dict(name="kalman", dt=0.0), ValueError, r"dt = 0.0 s must be a positive"),
    (dict(name="kalman", dt=float("inf")), ValueError, r"dt = inf s"),
    (dict(name="kalman", base_input="velocity"), ValueError, r"base_input = 'velocity'"),
    (dict(name="kalman", n_modes=0), ValueError, r"n_modes = 0 must be"),
    (dict(name="kalman", bandwidth_hz=6e5), ValueError, r"bandwidth_hz = 600000.0 Hz"),
    (dict(name="kalman", force_model="brownian"), ValueError, r"force_model = 'brownian'"),
    (dict(name="inverse", lowpass_order=0), ValueError, r"lowpass_order = 0"),
    (dict(name="offline", bandwidth_hz=-1.0), ValueError, r"bandwidth_hz = -1.0 Hz"),
    (dict(name="lpm", bandwidth_hz=0), ValueError, r"bandwidth_hz = 0 Hz"),
    (dict(name="kalman", colour="red"), TypeError, r"colour"),
])
def test_bad_options(sensor, kwargs, exc, match):
    kw = dict(dt=DT)
    kw.update(kwargs)
    name = kw.pop("name")
    with pytest.raises(exc, match=match):
        make_estimator(name, sensor, **kw)


def test_estimate_force_checks_lengths(sensor):
    with pytest.raises(ValueError, match=r"same length; got 10, 9, 10"):
        estimate_force("kalman", sensor, t=np.arange(10) * DT, voltage=np.zeros(9),
                       base=np.zeros(10))
