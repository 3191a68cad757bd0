"""kalman, inverse and lpm: static exactness from beam theory, step settling against a
DPM-12 truth, stability, streaming = batch = an independent run of discrete_filter()."""

import math

import numpy as np
import pytest
import scipy.signal

from piezocantilever import presets
from piezocantilever.estimation import estimate_force, make_estimator
from piezocantilever.models.plant import sensor_plant
from piezocantilever.estimation.inverse import frequency_response
from piezocantilever.readout.noise import bridge_johnson_density

DT = 1e-6
LINEAR = ["kalman", "inverse", "lpm"]


@pytest.mark.parametrize("name", ["kalman", "inverse"])
@pytest.mark.parametrize("base_input", ["position", "acceleration"])
def test_static_force_is_exact(sensor, static_volts_per_newton, name, base_input):
    # a constant V = C_pz D2 F (textbook static slope, theory sections 3-4) must read back as F
    F = 80e-9
    n = 4000
    v = np.full(n, static_volts_per_newton * F)
    est = make_estimator(name, sensor, dt=DT, base_input=base_input)
    f = est.update_many(v, np.zeros(n))
    assert f[-1] == pytest.approx(F, rel=1e-6)


@pytest.mark.parametrize("base_input", ["position", "acceleration"])
@pytest.mark.parametrize("span", [(0.0, 1 / 3), (0.1, 0.4)])
def test_lpm_static_error_is_the_closed_form(sensor, base_input, span):
    # docs/theory.md section 5.3: the LPM over-predicts V/f by 2L / (2L - L1 - L2), so it
    # under-reads a static force by (2L - L1 - L2) / (2L): exactly 1/1.2 - 1 for [0, L/3]
    from piezocantilever.beam.static import slope_difference_per_force
    from piezocantilever.estimation import LPMEstimator
    from piezocantilever.readout.piezoresistor import voltage_per_slope
    L = sensor.cantilever.length
    s = sensor.with_piezoresistor(start=span[0] * L, end=span[1] * L)
    F = 100e-9
    v = np.full(3000, voltage_per_slope(s) * slope_difference_per_force(s) * F)
    f = LPMEstimator(s, dt=DT, base_input=base_input).update_many(v, np.zeros(3000))
    ratio = (2 - span[0] - span[1]) / 2
    assert f[-1] / F == pytest.approx(ratio, rel=1e-12)
    if span == (0.0, 1 / 3):
        assert f[-1] / F - 1 == pytest.approx(1 / 1.2 - 1, rel=1e-11)


@pytest.mark.parametrize("name", ["kalman", "inverse"])
def test_step_settles_within_100us_against_dpm12(sensor, truth12, name):
    n = 1500
    t = np.arange(n) * DT
    F = np.where(t >= 200e-6, 100e-9, 0.0)
    V = truth12.simulate(t, force=F)["voltage"]
    f = make_estimator(name, sensor, dt=DT).update_many(V, np.zeros(n))
    bad = np.flatnonzero(np.abs(f - F) > 5e-9)
    assert bad[-1] * DT - 200e-6 < 100e-6
    assert abs(np.mean(f[-300:]) / 100e-9 - 1) < 5e-3


@pytest.mark.parametrize("name", LINEAR)
def test_filter_is_stable_and_matches_dlsim(sensor, name):
    est = make_estimator(name, sensor, dt=DT)
    dm = est.discrete_filter()
    assert np.max(np.abs(np.linalg.eigvals(dm.Ad))) < 1
    rng = np.random.default_rng(0)
    v = rng.normal(0, 1e-5, 3000)
    b = rng.normal(0, 1e-9, 3000)
    f = est.update_many(v, b)
    _, y, _ = scipy.signal.dlsim((dm.Ad, dm.Bd, dm.C, dm.D, DT), np.column_stack([v, b]))
    np.testing.assert_allclose(f, y[:, 0], rtol=1e-9, atol=1e-9 * np.max(np.abs(y[:, 0])))


@pytest.mark.parametrize("name", LINEAR + ["observer"])
def test_streaming_equals_batch_and_chunks(sensor, name):
    rng = np.random.default_rng(1)
    v = rng.normal(0, 1e-5, 600)
    b = rng.normal(0, 1e-9, 600)
    est = make_estimator(name, sensor, dt=DT)
    batch = est.update_many(v, b)
    est.reset()
    stream = np.array([est.update(vk, bk) for vk, bk in zip(v, b)])
    est.reset()
    chunks = np.concatenate([est.update_many(v[:250], b[:250]), est.update_many(v[250:], b[250:])])
    np.testing.assert_array_equal(stream, batch)
    np.testing.assert_array_equal(chunks, batch)


def test_inverse_is_all_pass_times_lowpass(sensor):
    # reflecting the zeros keeps |H G| = |L|: the estimate is exact in magnitude up to the
    # band limit; without the low-pass H G is a unit all-pass
    from piezocantilever.estimation.inverse import inverse_partial_fractions, modal_realization
    pl = sensor_plant(sensor, n_modes=4, base_input="position", dt=DT)
    pf = inverse_partial_fractions(pl.discrete, reflect=True)
    assert pf.reflected.any()  # the exact causal inverse would be unstable
    H = modal_realization(pf)
    assert np.max(np.abs(np.linalg.eigvals(H.Ad))) < 1
    f = np.geomspace(10, 4.9e5, 300)
    G = frequency_response(pl.discrete, f)
    T = frequency_response(H, f)
    np.testing.assert_allclose(np.abs(T[0] * G[0]), 1.0, atol=1e-8)
    # base channel: with the base motion known, no force is read from it, relative to
    # the base-induced force equivalent (which vanishes as f^2 at low f); the position
    # input's second difference scales its column by 1/dt^2, which leaves a round-off
    # floor of ~3e-11 N per metre of base motion (3e-16 N for a 10 um stage offset)
    resid = np.abs(T[0] * G[1] + T[1])
    assert np.max(resid / np.abs(T[0] * G[1])) < 3e-4
    assert np.max(resid) < 1e-10


def test_inverse_reports_reflected_rhp_zero(sensor):
    est = make_estimator("inverse", sensor, dt=DT)
    refl = np.array(est.info["reflected_zeros_rad_s"])
    w1 = 2 * np.pi * 30.09e3
    real = refl[np.abs(refl[:, 1]) < 1e-6 * w1]
    # the sampled map's real unstable zero (continuous +6.1 omega_1, theory section 6) moves
    # with 1 us sampling, but stays a real right-half-plane zero of a few omega_1
    assert real.shape[0] == 1 and 3 < real[0, 0] / w1 < 7
    assert est.info["minimum_phase"] is False
    bw = est.bandwidth
    assert 0 < bw["complex_hz"] < bw["magnitude_hz"] <= 5e5
    assert any("reflect" in n for n in est.notes)


def test_kalman_force_std_matches_monte_carlo(sensor):
    # the posterior std is the error when the force is the random walk the filter assumes:
    # simulate exactly that (own plant, scipy's dlsim) and compare the error spread
    est = make_estimator("kalman", sensor, dt=DT, base_input="acceleration")
    sv = bridge_johnson_density(sensor) * math.sqrt(0.5 / DT)
    rng = np.random.default_rng(5)
    n = 40000
    F = np.cumsum(rng.normal(0, math.sqrt(est.info["process_noise"] * DT), n))
    dm = sensor_plant(sensor, n_modes=4, base_input="acceleration", dt=DT).discrete
    _, y, _ = scipy.signal.dlsim((dm.Ad, dm.Bd[:, [0]], dm.C[[0]], dm.D[[0]][:, [0]], DT), F)
    f = est.update_many(y[:, 0] + rng.normal(0, sv, n), np.zeros(n))
    assert np.std((f - F)[2000:]) == pytest.approx(est.force_std(), rel=0.1)


def test_kalman_noise_only_std_matches_monte_carlo(sensor):
    # a constant (zero) force: the estimate scatters by the measurement noise alone
    est = make_estimator("kalman", sensor, dt=DT, base_input="acceleration")
    sv = bridge_johnson_density(sensor) * math.sqrt(0.5 / DT)
    f = est.update_many(np.random.default_rng(6).normal(0, sv, 60000), np.zeros(60000))
    assert np.std(f[2000:]) == pytest.approx(est.info["noise_only_std"], rel=0.05)
    assert est.info["noise_only_std"] < est.force_std()


def test_kalman_integrated_random_walk_removes_ramp_lag(sensor, truth12):
    n = 3000
    t = np.arange(n) * DT
    F = 100e-9 * t / t[-1]
    V = truth12.simulate(t, force=F)["voltage"]
    e_rw = make_estimator("kalman", sensor, dt=DT).update_many(V, 0 * t)[-500:] - F[-500:]
    e_irw = make_estimator("kalman", sensor, dt=DT, force_model="integrated-random-walk") \
        .update_many(V, 0 * t)[-500:] - F[-500:]
    assert np.max(np.abs(e_irw)) < 0.1 * np.max(np.abs(e_rw))


def test_kalman_skips_nan_voltage(sensor, static_volts_per_newton):
    F = 50e-9
    n = 3000
    v = np.full(n, static_volts_per_newton * F)
    v[2000:2050] = np.nan
    res = estimate_force("kalman", sensor, t=np.arange(n) * DT, voltage=v)
    assert np.all(np.isfinite(res.force))
    assert res.force[2049] == pytest.approx(F, rel=1e-3)  # prediction holds a constant force
    assert res.force_std[2049] > res.force_std[1990]      # but is less certain
    assert res.force_std[-1] == pytest.approx(res.force_std[1990], rel=1e-3)
    est = make_estimator("kalman", sensor, dt=DT)
    est.update(float(v[0]), 0.0)
    assert math.isfinite(est.update(float("nan"), 0.0)) and est.predicted


@pytest.mark.parametrize("name", ["inverse", "lpm", "observer", "offline"])
def test_others_refuse_nan_naming_rows(sensor, name):
    v = np.zeros(100)
    v[[7, 42]] = np.nan
    with pytest.raises(ValueError, match=r"7, 42"):
        estimate_force(name, sensor, t=np.arange(100) * DT, voltage=v)


@pytest.mark.parametrize("name", ["inverse", "lpm", "observer"])
def test_streaming_holds_output_on_nan(sensor, name):
    est = make_estimator(name, sensor, dt=DT)
    for _ in range(5):
        last = est.update(1e-4, 0.0)
    assert est.update(float("nan"), 0.0) == last and est.held


@pytest.mark.parametrize("bw", [5e3, 50e3])
def test_bandwidths_are_what_was_asked(sensor, bw):
    # inverse: |H G| = |L| (all-pass times Butterworth), so the -3 dB point is the cut-off;
    # kalman: the random-walk intensity is set from the static-sensor Kalman-Bucy bandwidth
    # (module docstring), so it lands near the target despite the resonance
    pl = sensor_plant(sensor, n_modes=4, base_input="position", dt=DT)
    f = np.geomspace(100, 4e5, 4000)
    G = frequency_response(pl.discrete, f)[0]
    for name, tol in (("inverse", 0.01), ("kalman", 0.15)):
        H = frequency_response(make_estimator(name, sensor, dt=DT, bandwidth_hz=bw)
                               .discrete_filter(), f)[0]
        f3 = f[np.argmax(np.abs(H * G) < 1 / np.sqrt(2))]
        assert f3 == pytest.approx(bw, rel=tol), name


@pytest.mark.parametrize("dt", [1e-5, 1e-6])
@pytest.mark.parametrize("method", ["kalman", "inverse", "offline", "lpm"])
def test_smooth_base_motion_reads_no_force(method, dt):
    # A 1 kHz base motion, no tip force, truth DPM-12 driven by the exact S''. The base
    # is given as sampled position (the stage sensor), also at 100 kHz where modes 2-4
    # lie above the Nyquist frequency and respond to S quasi-statically. The inertial
    # force equivalent is m_b S'' (docs/theory.md section 5); the estimators remove it.
    import warnings
    from piezocantilever.models import dpm
    from piezocantilever.estimation import estimate_force
    s = presets.prc400()
    fine = 20  # the truth runs 20x finer, so its own ZOH lag (dt / 40) is negligible
    tf = np.arange(int(0.02 / dt) * fine) * (dt / fine)
    w, amp = 2 * np.pi * 1e3, 20e-9
    v = dpm(s, 12, form="static-correction").simulate(
        tf, base_acceleration=-w * w * amp * np.sin(w * (tf + dt / fine / 2)))["voltage"]
    t, v = tf[::fine], v[::fine]
    pos = amp * np.sin(w * t)
    inertial = 3 / 8 * s.beam_mass * w * w * amp
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        f = estimate_force(method, s, t=t, voltage=v, base=pos, base_input="position").force
    mid = slice(len(t) // 4, 3 * len(t) // 4)  # offline: away from the record's end
    rms = np.sqrt(2 * np.mean(f[mid] ** 2))
    # the model's own error (models.plant): half a sample of lag in S'' for the
    # modes above fs/10, pi f dt; a triangle hold on the slower ones, ~3.3 (f1 dt)^2.
    # (A triangle hold on every mode misses 90 % at 100 kHz, 5.6 % at 1 MHz.)
    bound = 1.5 * max(math.pi * 1e3 * dt, 3.3 * (30.1e3 * dt) ** 2)
    tol = 0.1 if method == "lpm" else bound  # the LPM's one-mode m_b is approximate
    assert rms < tol * inertial


def test_triangle_hold_of_the_force_keeps_the_deflection_consistent():
    # A smooth 1 kHz force sampled at 100 kHz (truth DPM-8 run 50x finer). Inverted
    # with a held-force (ZOH) model, the staircase drives the first mode (30 kHz,
    # near fs/2) and the tip deflection the model then gives is off by ~7e-4 of its
    # amplitude; with a triangle hold (values at the samples) by ~1e-5.
    from piezocantilever.models import dpm
    from piezocantilever.models.simulate import run_discrete
    s = presets.prc400()
    dt, fine, w = 1e-5, 50, 2 * np.pi * 1e3
    tf = np.arange(int(0.03 / dt) * fine) * (dt / fine)
    truth = dpm(s, 8, form="static-correction").simulate(
        tf, force=109e-9 * np.sin(w * (tf + dt / fine / 2)))
    t = tf[::fine]
    v, wl = truth["voltage"][::fine], truth["tip_deflection"][::fine]
    sel = t > 0.01

    def amplitude(x):
        M = np.column_stack([np.sin(w * t[sel]), np.cos(w * t[sel])])
        return np.hypot(*np.linalg.lstsq(M, x[sel], rcond=None)[0])

    err = {}
    for hold in ("zoh", "foh"):
        f = estimate_force("offline", s, t=t, voltage=v, base=np.zeros_like(t),
                           base_input="position", force_hold=hold, warn_nyquist=False).force
        plant = sensor_plant(s, n_modes=4, base_input="position", dt=dt, force_hold=hold)
        y, _ = run_discrete(plant.discrete, np.vstack([f, np.zeros_like(t)]))
        err[hold] = amplitude(y[1] - wl) / amplitude(wl)
    assert err["zoh"] > 3e-4
    assert err["foh"] < 5e-5


def test_force_hold_is_checked():
    with pytest.raises(ValueError, match="force_hold"):
        make_estimator("offline", presets.prc400(), dt=1e-6, force_hold="cubic")
