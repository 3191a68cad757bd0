"""The estimator classes, make_estimator / estimate_force over them: names, options,
shapes, and one-line refusals of bad options."""

import inspect

import numpy as np
import pytest

from piezocantilever.kernels import filters
from piezocantilever.errors import EstimationError, PiezocantileverError
from piezocantilever.estimation import (METHODS, Estimator, ForceEstimator, InverseEstimator,
                                        KalmanEstimator, LPMEstimator, ObserverEstimator,
                                        OfflineInverter, estimate_force, estimator_class,
                                        make_estimator)

DT = 1e-6
CLASSES = {"observer": ObserverEstimator, "inverse": InverseEstimator,
           "kalman": KalmanEstimator, "lpm": LPMEstimator, "offline": OfflineInverter}
# options other than the defaults, so that the comparison sees them used
OPTIONS = {"observer": dict(bandwidth_hz=30e3, observer_hz=80e3, base_input="acceleration"),
           "inverse": dict(bandwidth_hz=30e3, lowpass_order=3, n_modes=3),
           "kalman": dict(bandwidth_hz=30e3, force_model="integrated-random-walk"),
           "lpm": dict(bandwidth_hz=15e3, base_input="acceleration"),
           "offline": dict(bandwidth_hz=80e3, lowpass_order=6, force_hold="foh")}


def test_the_registry_names_the_classes():
    assert set(METHODS) == set(CLASSES)
    for name, cls in CLASSES.items():
        assert estimator_class(name) is cls and cls.name == name


@pytest.mark.parametrize("name", sorted(CLASSES))
def test_factory_is_the_class(sensor, name):
    # make_estimator only looks the class up: the same design, the same estimate
    a = make_estimator(name, sensor, dt=DT, **OPTIONS[name])
    b = CLASSES[name](sensor, dt=DT, **OPTIONS[name])
    assert type(a) is type(b) and a.notes == b.notes
    rng = np.random.default_rng(3)
    t = np.arange(500) * DT
    v, s = rng.normal(0, 1e-5, 500), rng.normal(0, 1e-9, 500)
    np.testing.assert_array_equal(a.estimate(t, v, s).force, b.estimate(t, v, s).force)


@pytest.mark.parametrize("name", sorted(CLASSES))
def test_every_parameter_is_documented(name):
    # each option of the constructor appears in its numpydoc Parameters section
    cls = CLASSES[name]
    doc = inspect.getdoc(cls)
    params = doc.split("Parameters\n----------\n", 1)[1].split("\n\n", 1)[0]
    listed = {line.split(" :")[0].strip() for line in params.splitlines()
              if line and not line.startswith(" ")}
    listed = {p.strip() for entry in listed for p in entry.split(",")}
    assert set(inspect.signature(cls).parameters) <= listed


@pytest.mark.parametrize("name", sorted(CLASSES))
def test_every_method_builds_and_names_itself(sensor, name):
    est = make_estimator(name, sensor, dt=DT)
    assert isinstance(est, Estimator) and est.name == name and est.dt == DT
    assert isinstance(est, ForceEstimator) == (name != "offline")
    assert est.notes
    res = estimate_force(name, sensor, t=np.arange(400) * DT, voltage=np.zeros(400))
    assert res.force.shape == (400,) and res.method == name
    assert (res.force_std is not None) == (name == "kalman")


def test_offline_has_no_streaming_form(sensor):
    # honestly whole-record: no update, update_many or reset to call and fail
    inv = OfflineInverter(sensor, dt=DT)
    for attr in ("update", "update_many", "reset"):
        assert not hasattr(inv, attr)
    assert inv.invert(np.zeros(50), np.zeros(50)).shape == (50,)


@pytest.mark.parametrize("name", ["inverse", "kalman", "lpm"])
def test_linear_ones_expose_their_filter(sensor, name):
    est = make_estimator(name, sensor, dt=DT)
    dm = est.filter
    assert dm is est.discrete_filter()
    assert dm.Bd.shape[1] == 2 and dm.dt == DT and dm.C.shape[0] == len(est.output_names)
    rec = est.recursion
    assert rec.form in (filters.MODAL, filters.DENSE)
    if rec.form == filters.MODAL:  # the held state z = T^-1 x: the same filter's poles
        T = est.state_transform
        Az = np.linalg.inv(T) @ dm.Ad @ T
        np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(Az)),
                                   np.sort_complex(np.linalg.eigvals(dm.Ad)), atol=1e-9)
    else:
        np.testing.assert_array_equal(filters.unpack(rec.M, dm.Ad.shape[0])[0], dm.Ad)


def test_observer_has_no_linear_filter(sensor):
    est = ObserverEstimator(sensor, dt=DT)
    assert est.discrete_filter() is None
    assert est.inverse_filter.Bd.shape[1] == 2


@pytest.mark.parametrize("kwargs,match", [
    (dict(name="magic"), r"^estimator 'magic' is unknown; choose one of"),
    (dict(name="kalman", dt=0.0), r"^sample time dt = 0.0 s must be a positive"),
    (dict(name="kalman", dt=float("inf")), r"dt = inf s"),
    (dict(name="kalman", base_input="velocity"), r"^base_input = 'velocity'"),
    (dict(name="kalman", n_modes=0), r"^n_modes = 0 must be an integer >= 1"),
    (dict(name="inverse", n_modes=201), r"^n_modes = 201 is more than 200"),
    (dict(name="kalman", bandwidth_hz=6e5),
     r"^bandwidth_hz = 600 kHz must lie in \(0, 500 kHz\), below the Nyquist frequency$"),
    (dict(name="inverse", bandwidth_hz="fast"), r"^bandwidth_hz = 'fast' must be a number"),
    (dict(name="observer", observer_hz=-1.0), r"^observer_hz = -1 Hz must lie in"),
    (dict(name="kalman", force_model="brownian"), r"^force_model = 'brownian'"),
    (dict(name="kalman", voltage_noise_density=-1.0), r"^voltage_noise_density = -1"),
    (dict(name="kalman", process_noise="lots"), r"^process_noise = 'lots' must be a number"),
    (dict(name="inverse", lowpass_order=0), r"^lowpass_order = 0 must be an integer in 1..8"),
    (dict(name="offline", lowpass_order=13), r"^lowpass_order = 13 must be an integer in 1..12"),
    (dict(name="offline", bandwidth_hz=-1.0), r"^bandwidth_hz = -1 Hz must lie in"),
    (dict(name="lpm", bandwidth_hz=0), r"^bandwidth_hz = 0 Hz must lie in"),
    (dict(name="observer", base_bounds=(1.0,)), r"^base_bounds = \(1.0,\) must be two"),
    (dict(name="kalman", colour="red"),
     r"^estimator 'kalman' has no option 'colour'; its options are dt, n_modes"),
])
def test_bad_options(sensor, kwargs, match):
    kw = dict(dt=DT)
    kw.update(kwargs)
    name = kw.pop("name")
    with pytest.raises(EstimationError, match=match) as err:
        make_estimator(name, sensor, **kw)
    assert isinstance(err.value, PiezocantileverError) and "\n" not in str(err.value)


def test_bandwidth_defaults_follow_one_rule(sensor):
    # the default is the class's preferred band, capped at fs/5 (estimation.checks.band_limit)
    for cls in (KalmanEstimator, InverseEstimator, LPMEstimator):
        assert cls(sensor, dt=DT).info["bandwidth_hz"] == cls.default_bandwidth_hz
        assert cls(sensor, dt=1e-4, warn_nyquist=False).info["bandwidth_hz"] == \
            pytest.approx(0.2 / 1e-4)
    assert OfflineInverter(sensor, dt=DT).info["bandwidth_hz"] == 100e3
    assert OfflineInverter(sensor, dt=DT, bandwidth_hz=None).info["bandwidth_hz"] is None


def test_estimate_force_checks_lengths(sensor):
    with pytest.raises(EstimationError, match=r"same length; got 10, 9, 10"):
        estimate_force("kalman", sensor, t=np.arange(10) * DT, voltage=np.zeros(9),
                       base=np.zeros(10))


def test_update_many_writes_into_out(sensor):
    est = KalmanEstimator(sensor, dt=DT)
    v = np.random.default_rng(4).normal(0, 1e-5, 300)
    out = np.empty(300)
    assert est.update_many(v, 0 * v, out=out) is out
    est.reset()
    np.testing.assert_array_equal(out, est.update_many(v, 0 * v))
    with pytest.raises(EstimationError, match=r"^out must be a writable C-contiguous float64"):
        est.update_many(v, 0 * v, out=np.empty(300, np.float32))
