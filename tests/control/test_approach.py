"""The loop's start off the surface and the approach at constant speed
(docs/theory.md section 8.4), against the kinematics it is built from."""

import numpy as np
import pytest

from piezocantilever import presets
from piezocantilever.control import (Approach, ForceReference, Spring, Surface,
                                     simulate_loop)
from piezocantilever.errors import ParameterError
from piezocantilever.signals import parse_signal

SENSOR = presets.prc400()


def _run(gap=300e-9, speed=30e-6, ks=5.0, duration=0.03, seed=0):
    ka = ks  # the controller knows its sample
    then = parse_signal("step:100e-9", duration=duration)
    ap = Approach(gap=gap, speed=speed, assumed_stiffness=ka, stiffness=SENSOR.stiffness,
                  then=then)
    r = simulate_loop(SENSOR, sample=Spring(ks), trajectory=ap, duration=duration, seed=seed,
                      surface=Surface(position=2e-6),
                      reference=ForceReference(ka, integral_rate=0.0))
    return ap, r


def test_the_loop_starts_at_rest_off_the_surface_and_closes_the_gap_at_its_speed():
    gap, speed = 300e-9, 30e-6
    ap, r = _run(gap, speed)
    a, f, t = r["base_position"], r["true_force"], r.t
    # at rest a gap short of the surface: no transient at the start
    assert a[0] == pytest.approx(2e-6 - gap, abs=1e-15)
    assert r["tip_deflection"][0] == 0.0
    tc = ap.contact_time
    assert tc == pytest.approx(gap / speed)
    # the tip is free before contact (the stage lags the ramp by v / lambda,
    # well under a nanometre) and pressing after it
    assert np.all(f[t < 0.98 * tc] == 0.0)
    assert np.all(f[t > ap.duration + 5e-3] > 0.0)
    # constant speed: a straight line through the free part, after the start
    free = (t > 0.1 * tc) & (t < 0.9 * tc)
    slope = np.polyfit(t[free], a[free], 1)[0]
    assert slope == pytest.approx(speed, rel=0.01)
    # then the protocol: the force settles at its demand
    assert r["true_force"][-200:].mean() == pytest.approx(100e-9, rel=0.02)


def test_the_approach_presses_at_the_rate_of_a_spring_behind_the_lever():
    then = parse_signal("staircase:0:500e-9:10", duration=0.04)
    ka, k, v = 5.0, SENSOR.stiffness, 20e-6
    ap = Approach(gap=100e-9, speed=v, assumed_stiffness=ka, stiffness=k, then=then)
    # the demand: k_a (v t - gap) free, v k_a k / (k_a + k) per second in contact,
    # up to the staircase's first level (50 nN), then the staircase
    assert ap(np.array([0.0]))[0] == pytest.approx(-ka * 100e-9)
    assert ap.press_rate == pytest.approx(v / (1 / ka + 1 / k))
    assert ap.duration == pytest.approx(100e-9 / v + 50e-9 / ap.press_rate)
    t = np.linspace(0.0, ap.duration * 0.999, 50)
    assert np.all(np.diff(ap(t)) > 0)
    assert ap(np.array([ap.duration]))[0] == pytest.approx(then(np.zeros(1))[0])
    # given without its rate (the feed-forward of a tip in contact would run ahead)
    assert np.all(ap(t, 1) == 0.0) and np.all(ap(t, 2) == 0.0)


def test_a_demand_from_zero_still_starts_touching():
    r = simulate_loop(SENSOR, sample=Spring(5.0), trajectory="step:1e-7", duration=0.005,
                      surface=Surface(position=2e-6))
    assert r["base_position"][0] == pytest.approx(2e-6, abs=1e-15)


@pytest.mark.parametrize("kwargs, match", [
    ({"gap": 0.0}, "approach gap = 0.0 m must be positive"),
    ({"speed": -1e-6}, "approach speed = -1e-06 m/s must be positive"),
    ({"assumed_stiffness": float("nan")}, "approach assumed_stiffness"),
    ({"then": parse_signal("step:-1e-9")}, "must start at a force >= 0"),
])
def test_bad_approach_is_refused(kwargs, match):
    args = {"gap": 1e-7, "speed": 1e-5, "assumed_stiffness": 5.0, "stiffness": 1.4,
            "then": parse_signal("step:1e-7")}
    args.update(kwargs)
    with pytest.raises(ParameterError, match=match):
        Approach(**args)


def test_characterize_approaches_from_off_the_surface_on_the_command_line(tmp_path, capsys):
    import json

    from piezocantilever.cli.main import main
    rc = main(["characterize", "--preset", "prc400", "--sample", "spring:5", "--approach",
               "400 nm", "--duration", "0.05", "--out", str(tmp_path / "o"), "--json"])
    out = capsys.readouterr().out
    assert rc == 0
    doc = json.loads(out)
    # a record with a baseline: no flag, the spring within 1 % and 3 standard errors
    assert doc["quality"]["flags"] == [] and doc["quality"]["n_baseline"] >= 100
    err = doc["relative_errors"]["stiffness"]
    assert abs(err) < 0.01 and abs(err) < 3 * doc["uncertainties"]["stiffness"] / 5.0
    assert doc["config"]["characterize"]["approach_m"] == pytest.approx(400e-9)
    assert doc["config"]["characterize"]["integral_rate_rad_s"] == 0.0


def test_the_figure_of_an_approached_record_zooms_on_the_contact():
    from piezocantilever.characterization.probe import characterize
    r = characterize(SENSOR, sample=Spring(5.0), duration=0.03, approach=400e-9)
    lo, hi = r.identification.fit_range_m
    assert lo < -300e-9  # the fit holds the 400 nm of baseline
    fig = r.plot()
    left, right = fig.axes[0].get_xlim()
    # the force-indentation panel spans the contact, with 0.6 of it before
    # (the axis in nm): the baseline does not squeeze the contact aside
    assert right == pytest.approx(1.1 * hi * 1e9, rel=0.05)
    assert left == pytest.approx(-0.6 * hi * 1e9, rel=0.05)
