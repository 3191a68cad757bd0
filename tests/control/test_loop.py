"""The closed loop: physics of its steady states, determinism, faults, bad input."""

import types

import numpy as np
import pytest

from piezocantilever import presets
from piezocantilever.control import (Acquisition, CallableSample, Faults, ForceReference,
                                     Hertz, KelvinVoigt, LoopError, Numerics, Spring, Stage,
                                     Surface, simulate_loop)
from piezocantilever.errors import InputError, ParameterError
from piezocantilever.signals import parse_signal

SENSOR = presets.prc400()
QUIET = Acquisition(noise=False)


def _tail_mean(r, name, frac=0.1):
    return float(np.mean(r[name][r.t >= (1 - frac) * r.t[-1]]))


def test_static_equilibrium_of_the_loop():
    # noiseless, no hysteresis: at rest the true force equals the set point,
    # the tip deflection is f / (3 EI / L^3), the indentation f / k_s, and
    # V_o / f the exact static sensitivity C_pz D2 (docs/theory.md sections 3, 4)
    from piezocantilever.beam.static import slope_difference_per_force
    from piezocantilever.readout import voltage_per_slope
    f_set = 200e-9
    r = simulate_loop(SENSOR, sample=Spring(5.0), trajectory=f"step:{f_set}",
                      duration=0.06, stage=Stage(hysteresis=None), acquisition=QUIET)
    f = _tail_mean(r, "true_force")
    assert f == pytest.approx(f_set, rel=2e-3)
    assert _tail_mean(r, "tip_deflection") == pytest.approx(f / SENSOR.stiffness, rel=1e-3)
    assert _tail_mean(r, "indentation") == pytest.approx(f / 5.0, rel=2e-3)
    sens = voltage_per_slope(SENSOR) * slope_difference_per_force(SENSOR)
    assert _tail_mean(r, "voltage") / f == pytest.approx(sens, rel=1e-3)
    assert not r.saturated and not r.diverged


def test_lpm_feedback_carries_the_lpm_static_error():
    # the LPM over-predicts V/f by 2L / (2L - l_pr) = 1.2 for a resistor on
    # [0, L/3] (docs/theory.md section 5); a loop that drives the LPM estimate to
    # f_d therefore pushes the true force 20 % above it
    L = SENSOR.cantilever.length
    lpr = SENSOR.piezoresistor.end
    expected = 2 * L / (2 * L - lpr)
    r = simulate_loop(SENSOR, sample=Spring(5.0), trajectory="step:100e-9", duration=0.3,
                      estimator="lpm", stage=Stage(hysteresis=None), acquisition=QUIET)
    assert _tail_mean(r, "true_force") / 100e-9 == pytest.approx(expected, rel=5e-3)


def test_mrcpe_beats_pi_with_hysteresis_on_a_sine():
    kw = dict(sample=Spring(5.0), trajectory="sine:100e-9:10:150e-9", duration=0.12)
    m = simulate_loop(SENSOR, controller="mrcpe", **kw).metrics(start=0.02)
    p = simulate_loop(SENSOR, controller="pi", **kw).metrics(start=0.02)
    assert m["rms_error_relative"] < 0.02
    assert p["rms_error_n"] > 3 * m["rms_error_n"]


def test_user_callable_sample_runs_in_python_and_matches_the_builtin():
    hz = Hertz(6e7, 20e-9)
    user = CallableSample(function=lambda d, v: hz.coefficient * max(d, 0.0) ** 1.5,
                          stiffness=hz.nominal_stiffness(100e-9))
    kw = dict(trajectory="step:100e-9", duration=0.003, seed=1)
    a = simulate_loop(SENSOR, sample=user, **kw)
    b = simulate_loop(SENSOR, sample=hz, **kw)
    assert a.info["engine"] == "python"
    np.testing.assert_allclose(a["true_force"], b["true_force"], rtol=0, atol=1e-13)


def test_seeded_and_deterministic():
    kw = dict(sample=Spring(5.0), trajectory="step:100e-9", duration=0.005)
    a = simulate_loop(SENSOR, seed=7, **kw)
    b = simulate_loop(SENSOR, seed=7, **kw)
    c = simulate_loop(SENSOR, seed=8, **kw)
    np.testing.assert_array_equal(a["true_force"], b["true_force"])
    assert np.max(np.abs(a["true_force"] - c["true_force"])) > 0


def test_step_settles_within_20_ms():
    r = simulate_loop(SENSOR, sample=Spring(5.0), trajectory="step:100e-9:0.005",
                      duration=0.05)
    st = r.metrics()["settling_time_s"]
    assert st is not None and st < 0.020


def _all_finite(r):
    return all(np.all(np.isfinite(v)) for v in r.signals.values())


# ---- faults ------------------------------------------------------------------
def test_loss_of_contact_and_snap_back():
    # the surface retracts 300 nm at 10 ms: contact is lost, the loop closes
    # the gap and snaps back onto the surface, then holds the force again
    surf = Surface(drift=parse_signal("step:-300e-9:0.01"))
    r = simulate_loop(SENSOR, sample=Spring(5.0), trajectory="step:100e-9", duration=0.1,
                      surface=surf)
    assert r.events["contact_loss_events"] >= 1
    assert r.events["no_contact_steps"] > 0
    assert _all_finite(r) and not r.diverged
    assert _tail_mean(r, "true_force") == pytest.approx(100e-9, rel=0.03)


def test_stage_saturation_with_anti_windup():
    # 30 uN needs 27 um of advance: the amplifier and the travel clip. When
    # the demand drops back to 100 nN the loop must recover at once (no
    # wound-up integral)
    traj = "pulse:30e-6:0.02:0.005"
    r = simulate_loop(SENSOR, sample=Spring(5.0), trajectory=traj, duration=0.06)
    assert r.saturated
    assert r.events["integral_frozen_steps"] > 0
    assert _all_finite(r)
    lo, hi = Stage().travel
    assert np.all(r["base_position"] <= hi + 1e-15) and np.all(r["base_position"] >= lo - 1e-15)
    lo_v, hi_v = Stage().voltage_limits
    assert np.all(r["stage_command"] <= hi_v) and np.all(r["stage_command"] >= lo_v)
    # 10 ms after the pulse the force is back near zero
    after = r.t >= 0.035
    assert np.max(np.abs(r["true_force"][after])) < 20e-9


def test_voltage_dropouts_are_held_counted_and_flagged():
    faults = Faults(dropouts=((0.010, 0.0102), (0.020, 0.021)))
    r = simulate_loop(SENSOR, sample=Spring(5.0), trajectory="step:100e-9", duration=0.03,
                      faults=faults)
    assert r.events["voltage_dropouts"] == 20 + 100
    assert r["dropout"].sum() == 120
    assert _all_finite(r)
    assert _tail_mean(r, "true_force") == pytest.approx(100e-9, rel=0.03)


def test_voltage_dropout_runs_the_kalman_prediction_step():
    # In the loop, a missing voltage runs the Kalman filter's prediction step. The
    # loop's estimate must then be what the same streaming estimator gives for the
    # measured record with NaN in the window (its update() predicts on NaN).
    from piezocantilever.estimation import make_estimator
    est = make_estimator("kalman", SENSOR, dt=1e-5, base_input="position",
                         bandwidth_hz=2e3, warn_nyquist=False)
    faults = Faults(dropouts=((0.010, 0.0103),))
    kw = dict(sample=Spring(5.0), trajectory="step:100e-9", duration=0.015, faults=faults,
              estimator=est)
    a = simulate_loop(SENSOR, numerics=Numerics(engine="compiled"), **kw)
    scale = np.max(np.abs(a["estimated_force"]))
    v = np.where(a["dropout"] > 0, np.nan, a["voltage_measured"])
    base = -(a["base_measured"] - a.info["surface_position_m"])  # the loop's S
    est.reset()
    replay = np.array([est.update(vk, bk) for vk, bk in zip(v, base)])
    np.testing.assert_allclose(a["estimated_force"], replay, rtol=0, atol=1e-9 * scale)
    inside = a["dropout"] > 0
    assert inside.sum() == 30 and a.events["voltage_dropouts"] == 30
    # a constant true force: the prediction keeps the estimate near it
    assert np.max(np.abs(a["estimated_force"][inside] - 100e-9)) < 5e-9


def test_position_dropouts():
    faults = Faults(dropouts=((0.010, 0.0105),), dropout_sensor="position")
    r = simulate_loop(SENSOR, sample=Spring(5.0), trajectory="step:100e-9", duration=0.03,
                      faults=faults)
    assert r.events["position_dropouts"] == 50
    assert _all_finite(r) and not r.diverged
    # a missing base sample holds the estimate (kernels.filters), as a standalone
    # estimator does: over the window it keeps the value it had just before
    inside = np.flatnonzero(r["dropout"] > 0)
    assert np.all(r["estimated_force"][inside] == r["estimated_force"][inside[0] - 1])


def test_sample_ten_times_stiffer_than_assumed():
    r = simulate_loop(SENSOR, sample=Spring(50.0), trajectory="step:100e-9", duration=0.1,
                      reference=ForceReference(assumed_stiffness=5.0))
    assert _all_finite(r) and not r.diverged
    assert np.max(r["true_force"]) < 1e-6  # bounded
    assert _tail_mean(r, "true_force") == pytest.approx(100e-9, rel=0.03)


def test_ten_times_the_nominal_noise():
    kw = dict(sample=Spring(5.0), trajectory="step:100e-9", duration=0.05)
    nominal = simulate_loop(SENSOR, **kw).metrics(start=0.03)
    noisy = simulate_loop(SENSOR, faults=Faults(noise_scale=10.0), **kw)
    m = noisy.metrics(start=0.03)
    assert _all_finite(noisy) and not noisy.diverged
    assert m["rms_error_n"] > nominal["rms_error_n"]
    assert m["rms_error_n"] < 30e-9  # degraded, bounded


# ---- bad input ----------------------------------------------------------------
@pytest.mark.parametrize("kwargs, match", [
    (dict(duration=-1.0), "duration"),
    (dict(acquisition=lambda: Acquisition(rate_hz=1e2)), "rate_hz"),
    (dict(numerics=lambda: Numerics(plant_modes=0)), "plant_modes"),
    (dict(numerics=lambda: Numerics(engine="gpu")), "engine"),
    (dict(numerics=lambda: Numerics(plant_step=0.0)), "plant_step"),
    (dict(numerics=Acquisition()), "numerics must be a Numerics"),
    (dict(trajectory="wobble:1"), "unknown signal kind"),
    (dict(controller="lqr"), "controller"),
    (dict(surface=Surface(position=50e-6)), "outside the stage"),
    (dict(duration=1e-5), "fewer than 2"),
])
def test_simulate_loop_rejects_bad_input(kwargs, match):
    base = dict(sample=Spring(5.0), trajectory="step:1e-7", duration=0.01)
    base.update(kwargs)
    with pytest.raises((LoopError, ParameterError), match=match):
        # a bad option group fails where it is made (the lambdas), before the loop
        simulate_loop(SENSOR, **{k: v() if isinstance(v, types.FunctionType) else v
                                 for k, v in base.items()})


def test_compiled_engine_refuses_a_callable_sample():
    user = CallableSample(function=lambda d, v: 5.0 * max(d, 0.0), stiffness=5.0)
    with pytest.raises(LoopError, match="engine='python'"):
        simulate_loop(SENSOR, sample=user, trajectory="step:1e-7", duration=0.001,
                      numerics=Numerics(engine="compiled"))


@pytest.mark.parametrize("kwargs, match", [
    (dict(dropouts=((0.2, 0.1),)), "start < stop"),
    (dict(dropout_sensor="bridge"), "dropout_sensor"),
    (dict(noise_scale=-1.0), "noise_scale"),
])
def test_faults_reject_bad_values(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        Faults(**kwargs)


def test_trajectory_from_csv(tmp_path):
    from piezocantilever.io import write_csv
    t = np.linspace(0, 0.02, 201)
    write_csv(tmp_path / "f.csv", {"time": t, "force": 1e-7 * t / 0.02})
    r = simulate_loop(SENSOR, sample=Spring(5.0), trajectory=str(tmp_path / "f.csv"),
                      duration=0.03)
    assert _tail_mean(r, "desired_force") == pytest.approx(1e-7)
    write_csv(tmp_path / "bad.csv", {"time": t, "f": t})
    with pytest.raises(InputError, match="missing column.s. force"):
        simulate_loop(SENSOR, sample=Spring(5.0), trajectory=str(tmp_path / "bad.csv"),
                      duration=0.03)


class _UnstableEstimator:
    """A linear 'estimator' whose filter diverges (a broken user design)."""

    name = "unstable"
    dt = 1e-5

    def reset(self):
        pass

    def discrete_filter(self):
        from piezocantilever.models.statespace import DiscreteModel
        return DiscreteModel(Ad=np.array([[1.5]]), Bd=np.array([[1e3, 0.0]]),
                             C=np.array([[1.0]]), D=np.zeros((1, 2)), dt=self.dt)


def test_divergence_is_reported_never_silent():
    r = simulate_loop(SENSOR, sample=Spring(5.0), trajectory="step:1e-7", duration=0.02,
                      estimator=_UnstableEstimator())
    assert r.diverged
    k = r.events["diverged_step"]
    assert 0 < k < r.t.size - 1
    assert np.all(np.isfinite(r["true_force"][:k]))
    assert np.all(np.isnan(r["true_force"][k + 1:]))
    assert r.to_dict()["diverged"] is True


def test_loop_result_speaks_the_result_protocol():
    import json

    from piezocantilever.results import Result
    r = simulate_loop(SENSOR, sample=Spring(5.0), trajectory="step:1e-7", duration=0.002)
    assert isinstance(r, Result)
    d = r.to_dict()
    json.dumps(d, allow_nan=False)
    assert d["controller"] == "mrcpe" and d["events"] == r.events
    cols = r.columns()
    assert set(cols) == set(r.column_units()) and {len(v) for v in cols.values()} == {r.t.size}
    assert r.column_units()["true_force"] == "N" and r.column_units()["stage_command"] == "V"
    pytest.importorskip("pandas")
    frame = r.to_frame()
    assert len(frame.columns) == len(cols) and frame.attrs["units"]["time_s"] == "s"
    pytest.importorskip("matplotlib")
    import matplotlib
    matplotlib.use("Agg")
    fig = r.plot()
    assert fig.axes
