"""Edges and delay of the estimators (docs/theory.md section 21.3): summary
numbers come only from samples a transient from an unknown state no longer
marks, and a record shorter than its edges gives none."""

import json
import math

import numpy as np
import pytest
import scipy.signal
from hypothesis import given, settings
from hypothesis import strategies as st

from piezocantilever.cli.main import main
from piezocantilever.estimation import estimate_force, make_estimator
from piezocantilever.estimation.edges import (EDGE_TOLERANCE, butterworth_delay,
                                              decay_samples)
from piezocantilever.models.plant import sensor_plant

DT = 1e-6
F0 = 50e-9
METHODS = ("kalman", "inverse", "observer", "lpm", "offline")


def _ringing_step(sensor, n):
    """V of the estimator's own model (DPM-4) under a 50 nN step at t = 0: the
    record ends with the beam still ringing (Q = 160), so the offline inverse's
    assumed end state is wrong."""
    dm = sensor_plant(sensor, n_modes=4, base_input="position", dt=DT).discrete
    F = np.full(n, F0)
    _, y, _ = scipy.signal.dlsim((dm.Ad, dm.Bd, dm.C[[0]], dm.D[[0]], DT),
                                 np.column_stack([F, np.zeros(n)]))
    return np.arange(n) * DT, y[:, 0]


def test_decay_samples_is_the_first_k_below_the_tolerance():
    for rho in (0.3, 0.9, 0.995):
        k = decay_samples(rho)
        assert rho ** k <= EDGE_TOLERANCE < rho ** (k - 1)


@pytest.mark.parametrize("order", [1, 2, 4, 8])
def test_butterworth_delay_matches_scipy_group_delay(order):
    fc = 1e3
    b, a = scipy.signal.butter(order, 2 * math.pi * fc, analog=True)
    w = np.array([2 * math.pi * 1.0, 2 * math.pi * 2.0])  # well below the cut-off
    _, h = scipy.signal.freqs(b, a, worN=w)
    phase = np.unwrap(np.angle(h))
    delay = -(phase[1] - phase[0]) / (w[1] - w[0])
    assert butterworth_delay(order, fc) == pytest.approx(delay, rel=1e-5)


def test_offline_final_force_leaves_out_the_end_transient(sensor):
    t, v = _ringing_step(sensor, 3000)
    r = estimate_force("offline", sensor, t=t, voltage=v, warn_nyquist=False)
    assert abs(r.force[-1] / F0 - 1) > 0.05  # the edge sample is off
    s = r.summary()
    assert s["final_force_n"] == pytest.approx(F0, rel=EDGE_TOLERANCE)
    assert s["final_time_s"] < t[-1] and s["warnings"]
    e = r.edges
    assert e.end_samples > 0 and e.delay_s == 0.0
    # every sample between the edges is determined to the tolerance
    k = r.valid()
    assert np.max(np.abs(r.force[k] / F0 - 1)) < EDGE_TOLERANCE


@pytest.mark.parametrize("method, options", [
    ("kalman", {}), ("kalman", {"force_model": "integrated-random-walk"}), ("inverse", {}),
    ("observer", {})])
def test_stated_delay_is_the_lag_behind_a_force_ramp(sensor, method, options):
    # time domain: a 100 nN/ms ramp through the estimator's own model (DPM-4, ZOH); the
    # estimate settles to F(t - tau), against the frequency-domain group delay stated
    n = 20000
    rate = 1e-4
    dm = sensor_plant(sensor, n_modes=4, base_input="position", dt=DT).discrete
    F = rate * np.arange(n) * DT
    _, y, _ = scipy.signal.dlsim((dm.Ad, dm.Bd, dm.C[[0]], dm.D[[0]], DT),
                                 np.column_stack([F, np.zeros(n)]))
    est = make_estimator(method, sensor, dt=DT, warn_nyquist=False, **options)
    r = est.estimate(np.arange(n) * DT, y[:, 0])
    lag = float(np.mean(F[-2000:] - r.force[-2000:])) / rate
    assert lag == pytest.approx(est.edges().delay_s, abs=2e-3 * DT + 1e-4 * abs(lag))


@pytest.mark.parametrize("method", METHODS)
def test_every_estimator_states_its_edges(sensor, method):
    est = make_estimator(method, sensor, dt=DT, warn_nyquist=False)
    e = est.edges()
    assert e.start_samples > 0 and e.end_samples >= 0 and e.how
    assert e.delay_s is not None and e.delay_s >= 0
    assert (e.end_samples > 0) is (method == "offline")  # only the non-causal one


@settings(max_examples=10, deadline=None)
@given(n=st.integers(2, 300), level=st.floats(-1e-6, 1e-6))
def test_a_record_shorter_than_its_edges_gives_no_summary_number(sensor, n, level):
    est = make_estimator("offline", sensor, dt=DT, warn_nyquist=False)
    r = est.estimate(np.arange(n) * DT, np.full(n, level))
    s = r.summary()
    assert n <= est.edges().start_samples
    assert s["final_force_n"] is None and s["mean_force_n"] is None
    assert "no final or mean force" in s["warnings"][0]


def test_estimate_force_command_reports_the_last_valid_sample(sensor, tmp_path, capsys):
    t, v = _ringing_step(sensor, 3000)
    data = tmp_path / "rec.csv"
    rows = "\n".join(f"{float(a)!r},{float(b)!r}" for a, b in zip(t, v))
    data.write_text("time_s,voltage_v\n" + rows)
    assert main(["estimate-force", "--preset", "prc400", "--data", str(data), "--method",
                 "offline", "--base-column", "none", "--json"]) == 0
    cap = capsys.readouterr()
    d = json.loads(cap.out)
    assert d["final_force_n"] == pytest.approx(F0, rel=EDGE_TOLERANCE)
    assert d["final_time_s"] < t[-1] and d["edges"]["end_samples"] > 0
    assert any("end transient" in w for w in d["warnings"])
    assert "warning: offline: the last" in cap.err
