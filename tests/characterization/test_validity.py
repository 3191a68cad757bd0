"""When a modulus is determined by the data (docs/theory.md section 13.6):
the cases of issue 22 (shallow indentation, no information, a dwell
protocol, a baseline falling toward the sample) and property-based inputs
that carry no information, which must give a refusal or a flag, never a
confident number. References are the closed forms of
tests/characterization/synthetic.py."""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from piezocantilever import presets
from piezocantilever.characterization import Curve, FitOptions, identify_curve
from piezocantilever.characterization.quality import MAX_RELATIVE_SD, RISE_LEVELS
from piezocantilever.characterization.segments import split_segments

from synthetic import curve, dwell_curve

K = presets.prc400().stiffness
HERTZ = FitOptions(model="hertz", tip_radius=10e-6, poisson=0.5)


def _shallow(n_in, *, seed=0, n=1500, noise=2e-10):
    """E* = 10 kPa, R = 10 um, the preset lever, 0.2 nN noise, contact in the
    last ``n_in`` samples of the approach."""
    a, f, x0, f_true = curve(E_star=1e4, R=10e-6, k=K, n_app=n, n_ret=n, travel=3e-6,
                             contact_at=1 - n_in / n, noise=noise, drift=0.0, offset=0.0,
                             seed=seed)
    return Curve(source="shallow", force=f, advance=a, t=np.arange(a.size) / 1e3,
                 stiffness=K), f_true


def _confident(r) -> bool:
    """A number reported with no flag at all."""
    return r.ok and not r.quality["flags"]


@pytest.mark.parametrize("n_in", [100, 200])
@pytest.mark.parametrize("weight", [None, 0.0, 1e-6])
def test_shallow_indentation_is_not_biased_by_the_weighting(n_in, weight):
    # issue 22.1: about 150 nm and 300 nm of indentation; the weighting (the
    # default, none, nanite's 1 um) must not move E* beyond its uncertainty
    for seed in range(3):
        c, _ = _shallow(n_in, seed=seed)
        r = identify_curve(c, FitOptions(model="hertz", tip_radius=10e-6, poisson=0.5,
                                         contact_weight=weight))
        assert r.ok, r.status
        E, sd = r.values["reduced_modulus"], r.uncertainties["reduced_modulus"]
        assert abs(E - 1e4) < 3.5 * sd, (seed, E, sd)
        assert r.info["contact_weight_m"] == (weight if weight is not None
                                              else pytest.approx(0.1 * r.fit_range_m[1],
                                                                 rel=0.05))
        if weight == 1e-6:
            # a weighting as deep as the whole contact is said so
            assert "weighting_spans_contact" in r.quality["flags"]


def test_a_contact_of_two_noise_levels_is_not_determined():
    # issue 22.2: 30 samples in contact, about 2-3 noise levels of force
    c, f_true = _shallow(30)
    assert f_true.max() < 3.5 * 2e-10
    r = identify_curve(c, HERTZ)
    assert not r.ok
    assert r.status.startswith("failed: modulus not determined") or "no contact" in r.status
    assert r.values["reduced_modulus"] is None


def test_a_noise_free_straight_line_is_no_contact():
    # issue 22.2: a straight line, removed as drift, is no contact
    t = np.arange(3000) / 1e3
    a = np.r_[np.linspace(0, 3e-6, 1500), np.linspace(3e-6, 0, 1500)]
    f = 1e-9 + 2e-9 * t
    r = identify_curve(Curve("line", f, a, K, t=t), HERTZ)
    assert not r.ok, r.values
    assert "no contact" in r.status or "not determined" in r.status


def test_no_contact_with_a_baseline_falling_toward_the_sample_is_said_so():
    # issue 22.2b: not a flipped voltage, but no contact
    from piezocantilever.characterization import identify_record
    from piezocantilever.beam.static import slope_difference_per_force
    from piezocantilever.readout.piezoresistor import voltage_per_slope
    sensor = presets.prc400()
    S = voltage_per_slope(sensor) * slope_difference_per_force(sensor)
    n = 2000
    t = np.arange(n) / 2e3
    a = np.r_[np.linspace(0, 3e-6, n // 2), np.linspace(3e-6, 0, n // 2)]
    f = -2e-3 * a + np.random.default_rng(0).normal(0, 5e-11, n)  # falls toward the sample
    r = identify_record(sensor, HERTZ, t=t, voltage=f * S, advance=a)
    assert not r.ok
    assert "no contact" in r.status
    assert "sign" not in r.status


@pytest.mark.parametrize("labelled", [False, True])
def test_a_dwell_protocol_is_segmented_and_fitted(labelled):
    # issue 22.2b: extend, a 0.5 s constant-force pause while the stage creeps
    # 200 nm and six 15 nm sine modulations run, retract (a synthetic record
    # of that protocol)
    t, a, f, labels, x0, i_end = dwell_curve(travel=1.5e-6, speed=2e-6, contact_at=0.3,
                                             E_star=5e3, noise=5e-11, drift=4e-10)
    segs = split_segments(a, labels if labelled else None)
    n_ramp = i_end + 1
    if labelled:
        assert segs.approach == (0, n_ramp)
    else:
        # the stage's motion: the approach ends within the dwell's first
        # modulation swing, the retract starts where the stage leaves
        assert n_ramp - 5 <= segs.approach[1] <= n_ramp + 60, segs
        assert abs(segs.retract[0] - (a.size - n_ramp)) <= 10, segs
    assert segs.has_dwell
    c = Curve("dwell", f, a, 0.02, t=t, segment=labels if labelled else None)
    r = identify_curve(c, FitOptions(model="hertz", tip_radius=5e-6))
    assert r.ok, r.status
    E, sd = r.values["reduced_modulus"], r.uncertainties["reduced_modulus"]
    assert abs(E - 5e3) < 3 * sd and abs(E - 5e3) < 0.02 * 5e3, (E, sd)
    assert any("dwell" in n for n in r.notes)
    # the drift is not carried across the dwell: the baseline shown over the
    # retract is the approach's last value
    base = r.curve["baseline"]
    assert np.all(base[segs.retract[0]:] == base[segs.approach[1] - 1])


# -- inputs with no information ------------------------------------------------
def _judge(r):
    """No confident number: a refusal, or a flagged result whose uncertainty
    is within the stated bound."""
    if not r.ok:
        assert r.values.get("reduced_modulus") is None
        assert r.quality["flags"]
        return
    E, sd = r.values["reduced_modulus"], r.uncertainties["reduced_modulus"]
    assert E > 0 and sd / E <= MAX_RELATIVE_SD
    assert r.quality["rise_noise_levels"] >= RISE_LEVELS


SETTINGS = settings(max_examples=25, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])


@SETTINGS
@given(seed=st.integers(0, 2 ** 31), n=st.integers(20, 3000),
       scale=st.floats(1e-13, 1e-6))
def test_pure_noise_is_refused(seed, n, scale):
    rng = np.random.default_rng(seed)
    a = np.r_[np.linspace(0, 3e-6, n - n // 2), np.linspace(3e-6, 0, n // 2)]
    f = rng.normal(0.0, scale, n)
    r = identify_curve(Curve("noise", f, a, K, t=np.arange(n) / 1e3), HERTZ)
    assert not r.ok, (r.values, r.quality)
    _judge(r)


@SETTINGS
@given(n=st.integers(20, 3000), slope=st.floats(-1e-2, 1e-2), offset=st.floats(-1e-8, 1e-8),
       drift=st.floats(-1e-8, 1e-8), noise=st.sampled_from([0.0, 1e-12, 1e-10]),
       seed=st.integers(0, 100))
def test_straight_lines_are_refused(n, slope, offset, drift, noise, seed):
    t = np.arange(n) / 1e3
    a = np.r_[np.linspace(0, 3e-6, n - n // 2), np.linspace(3e-6, 0, n // 2)]
    f = offset + slope * a + drift * t + np.random.default_rng(seed).normal(0, noise, n) \
        if noise else offset + slope * a + drift * t
    try:
        r = identify_curve(Curve("line", f, a, K, t=t), HERTZ)
    except ValueError as exc:  # a one-line refusal (not expected, but allowed)
        assert "\n" not in str(exc)
        return
    assert not r.ok, (r.values, r.quality)
    _judge(r)


@SETTINGS
@given(n_in=st.integers(1, 12), seed=st.integers(0, 1000),
       n=st.integers(200, 3000))
def test_contact_in_the_last_few_samples_is_refused(n_in, seed, n):
    # a few samples in contact: refused, or (when coarse samples reach deep
    # enough to fix the modulus) flagged as too few
    c, _ = _shallow(n_in, seed=seed, n=n)
    r = identify_curve(c, HERTZ)
    assert not _confident(r), (r.values, r.quality)
    assert not r.ok or "too_few_contact_points" in r.quality["flags"]
    _judge(r)


@SETTINGS
@given(n=st.integers(20, 60), seed=st.integers(0, 1000), E=st.floats(1e2, 1e6))
def test_very_short_records_give_no_confident_number_without_information(n, seed, E):
    # a short record: either refused, or a number within its stated bound
    a, f, _, _ = curve(E_star=E, R=10e-6, k=K, n_app=n // 2, n_ret=n - n // 2, travel=3e-6,
                       contact_at=0.9, noise=2e-10, drift=0.0, offset=0.0, seed=seed)
    r = identify_curve(Curve("short", f, a, K, t=np.arange(n) / 1e3), HERTZ)
    _judge(r)
    if r.ok:
        E_fit, sd = r.values["reduced_modulus"], r.uncertainties["reduced_modulus"]
        assert abs(E_fit - E) < 5 * sd or r.quality["flags"], (E_fit, sd, E)


def test_messages_show_no_numpy_reprs():
    # issue 22.6: values in messages read as plain numbers and words
    from piezocantilever.characterization.reading import RawCurve
    from piezocantilever.characterization.records import prepare_curve
    from piezocantilever.errors import PiezocantileverError
    t = np.r_[np.arange(30) * 0.05, [1.45]]
    cols = {"time": t, "force": np.zeros(31), "base_position": np.linspace(0, 1e-6, 31),
            "segment": np.array([np.str_("banana")] * 31, dtype=object)}
    with pytest.raises(PiezocantileverError) as exc:
        prepare_curve(RawCurve("x.csv", cols, {"spring_constant": 1.0}))
    assert "np." not in str(exc.value) and "'banana'" in str(exc.value)
    cols.pop("segment")
    cols["time"] = np.r_[np.arange(30) * 0.05, [1.0]]
    with pytest.raises(PiezocantileverError) as exc:
        prepare_curve(RawCurve("x.csv", cols, {"spring_constant": 1.0}))
    assert "np.float64" not in str(exc.value), exc.value
    assert not math.isnan(0.0)
