"""Tracking quality of a closed-loop run: figures against closed forms, the
warnings beyond the documented limits (docs/theory.md section 21), contact
losses with their times, and the loop command's report of them."""

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from piezocantilever import presets
from piezocantilever.cli.main import main
from piezocantilever.control import Hertz, Spring, simulate_loop
from piezocantilever.control.tracking import (MAX_PEAK_RELATIVE, MAX_RMS_RELATIVE,
                                              MIN_WINDOW_STEPS, SETTLE_WINDOW_S,
                                              assess_tracking, contact_losses)

DT = 1e-5
NO_EVENTS = {"voltage_limit_steps": 0, "travel_limit_substeps": 0, "diverged_step": -1}
ISSUE_CASE = dict(sample=Hertz(1e6, 5e-6), trajectory="ramp:0:20e-9:0.02", duration=0.05)


def _t(n):
    return np.arange(n) * DT


def test_figures_of_a_sine_error_match_the_closed_form():
    # f = f_d (1 + a sin): RMS error a / sqrt(2) of the RMS demand, peak a, over
    # whole periods of the sine
    t = _t(20000)
    fd = np.full_like(t, 100e-9)
    for a, poor in ((0.02, False), (0.1, True)):
        f = fd * (1 + a * np.sin(2 * np.pi * 1e3 * t))
        tr = assess_tracking(t, true_force=f, desired_force=fd, events=NO_EVENTS)
        assert tr.window_start_s == pytest.approx(SETTLE_WINDOW_S)
        assert tr.rms_error_relative == pytest.approx(a / np.sqrt(2), rel=1e-3)
        assert tr.max_error_relative == pytest.approx(a, rel=1e-3)
        assert tr.rms_error_n == pytest.approx(100e-9 * a / np.sqrt(2), rel=1e-3)
        assert (not tr.ok) is poor
        assert any("RMS error" in w for w in tr.warnings) is poor


def test_peak_limit_alone_flags_a_short_spike():
    t = _t(5000)
    fd = np.full_like(t, 100e-9)
    f = fd.copy()
    f[3000] += 0.5 * 100e-9  # one sample 50 % off: RMS tiny, peak beyond the limit
    tr = assess_tracking(t, true_force=f, desired_force=fd, events=NO_EVENTS)
    assert tr.rms_error_relative < MAX_RMS_RELATIVE
    assert tr.max_error_relative == pytest.approx(0.5) and 0.5 > MAX_PEAK_RELATIVE
    assert len(tr.warnings) == 1 and "peak error 50 %" in tr.warnings[0]


def test_contact_losses_carry_their_times():
    t = _t(10)
    fd = np.full(10, 1e-9)
    f = np.array([1, 1, 0, 0, 1, 1, 0, 1, 1, 0], float) * 1e-9
    losses = contact_losses(t, f, fd)
    assert [(c.start_s, c.end_s) for c in losses] == [(2e-5, 4e-5), (6e-5, 7e-5), (9e-5, None)]
    # no force asked: not a loss
    assert contact_losses(t, f, np.zeros(10)) == ()


def test_short_window_is_not_determined():
    t = _t(MIN_WINDOW_STEPS - 1)
    fd = np.full_like(t, 1e-9)
    tr = assess_tracking(t, true_force=fd, desired_force=fd, events=NO_EVENTS, start=0.0)
    assert tr.rms_error_relative is None and not tr.ok
    assert "not determined" in tr.warnings[0]


def test_zero_demand_has_no_relative_error():
    t = _t(2000)
    tr = assess_tracking(t, true_force=np.full_like(t, 1e-12), desired_force=np.zeros_like(t),
                         events=NO_EVENTS)
    assert tr.rms_error_relative is None and not tr.ok


@settings(max_examples=30, deadline=None)
@given(level=st.floats(1e-10, 1e-6), seed=st.integers(0, 2 ** 31 - 1),
       n=st.integers(MIN_WINDOW_STEPS, 3000))
def test_a_force_that_ignores_the_demand_is_always_flagged(level, seed, n):
    # pure noise of the demand's size, or a force stuck at zero, carries no
    # tracking: it must be flagged, never reported as fine
    t = _t(n)
    fd = np.full(n, level)
    rng = np.random.default_rng(seed)
    for f in (level * rng.standard_normal(n), np.zeros(n)):
        tr = assess_tracking(t, true_force=f, desired_force=fd, events=NO_EVENTS, start=0.0)
        assert not tr.ok and tr.rms_error_relative > MAX_RMS_RELATIVE


def test_saturation_and_divergence_are_warnings():
    t = _t(2000)
    fd = np.full_like(t, 1e-9)
    ev = {"voltage_limit_steps": 3, "travel_limit_substeps": 2, "diverged_step": 1500}
    tr = assess_tracking(t, true_force=fd, desired_force=fd, events=ev)
    text = " ".join(tr.warnings)
    assert "clipped" in text and "travel stop" in text and "diverged at step 1500" in text


def test_issue_case_is_flagged_and_a_good_run_is_not():
    sensor = presets.prc400()
    bad = simulate_loop(sensor, **ISSUE_CASE)
    tr = bad.tracking()
    assert tr.rms_error_relative > MAX_RMS_RELATIVE and not tr.ok
    assert bad.warnings == tr.warnings
    assert len(tr.contact_losses) > 0
    d = bad.to_dict()
    assert d["warnings"] and d["tracking"]["contact_loss_count"] == len(tr.contact_losses)
    assert d["metrics_start_s"] == pytest.approx(SETTLE_WINDOW_S)
    good = simulate_loop(sensor, sample=Spring(5.0), trajectory="ramp:0:200e-9:0.05",
                         duration=0.1)
    assert good.warnings == () and good.tracking().rms_error_relative < MAX_RMS_RELATIVE


def test_step_window_counts_from_the_step():
    r = simulate_loop(presets.prc400(), sample=Spring(5.0), trajectory="step:1e-7:0.005",
                      duration=0.03)
    assert r.tracking().window_start_s == pytest.approx(0.005 + SETTLE_WINDOW_S)


def test_loop_command_warns_on_poor_tracking(capsys):
    rc = main(["loop", "--preset", "prc400", "--sample", "hertz:1e6:5e-6", "--trajectory",
               "ramp:0:20e-9:0.02", "--duration", "50 ms", "--json"])
    assert rc == 0
    cap = capsys.readouterr()
    body = json.loads(cap.out)
    assert any(w.startswith("poor tracking") for w in body["warnings"])
    assert "warning: poor tracking" in cap.err
    losses = body["tracking"]["contact_losses"]
    assert losses and all(c["start_s"] < 0.05 for c in losses)
    assert body["tracking"]["max_rms_error_relative"] == MAX_RMS_RELATIVE


def test_loop_strict_refuses_a_warned_run_and_writes_nothing(tmp_path, capsys):
    # the same poor tracking under --strict: status 2, one line, no file;
    # a run within the limits passes --strict unchanged
    out = tmp_path / "loop.csv"
    rc = main(["loop", "--preset", "prc400", "--sample", "hertz:1e6:5e-6", "--trajectory",
               "ramp:0:20e-9:0.02", "--duration", "50 ms", "--strict", "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and not out.exists()
    assert len(err) == 1 and "--strict: poor tracking" in err[0]
    rc = main(["loop", "--preset", "prc400", "--sample", "spring:5", "--trajectory",
               "ramp:0:200e-9:0.05", "--duration", "0.1 s", "--strict", "--out", str(out)])
    assert rc == 0 and out.exists()
