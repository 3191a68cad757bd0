"""The paper's Fig. 6 study, the convergence table and the Bode data, checked
against closed forms (docs/theory.md sections 3-5 and 9)."""

import json

import numpy as np
import pytest

from piezocantilever import presets
from piezocantilever.studies.bode import bode
from piezocantilever.studies.convergence import convergence
from piezocantilever.studies.fig6 import fig6
from piezocantilever.studies.reproduce import reproduce


@pytest.fixture(scope="module")
def res():
    return fig6(presets.prc400(), n_force=11)


def test_fig6_slopes_against_closed_forms(res):
    s = presets.prc400()
    c, pr = s.cantilever, s.piezoresistor
    # exact slope: the textbook formula, with the geometric term (1 + 2 nu) added
    gf = 1 + 2 * s.material.poisson_ratio + pr.pi_longitudinal * s.material.youngs_modulus
    exact = s.bridge.bias / 4 * gf * 6 * (c.length - pr.end / 2) / (
        s.material.youngs_modulus * c.width * c.thickness ** 2)
    assert res.slopes["exact"] == pytest.approx(exact, rel=1e-12)
    # LPM: +20 % for a resistor on [0, L/3] (docs/theory.md section 5), i.e. 2L / (2L - L/3) - 1
    assert res.errors["LPM"] == pytest.approx(2 / (2 - pr.end / c.length) - 1, rel=1e-9)
    assert res.errors["LPM"] == pytest.approx(0.20, abs=0.001)
    assert res.errors["DPM-1"] == pytest.approx(0.054, abs=0.001)
    for n in (2, 3, 4):
        assert abs(res.errors[f"DPM-{n}"]) < 0.01
    # the data are the slope times the force
    np.testing.assert_allclose(res.voltage["LPM"], res.slopes["LPM"] * res.force)


def test_fig6_synthetic_experiments_are_exact_plus_noise(res):
    # slopes recovered from the noisy series agree with the exact slope within 4 se
    for slope, se in res.experiment_slopes:
        assert abs(slope - res.slopes["exact"]) < 4 * se
    # noise level: Johnson noise 3.64 nV/sqrt(Hz) over 1 kHz
    assert res.noise_rms_v == pytest.approx(np.sqrt(4 * 1.380649e-23 * 300 * 800 * 1e3),
                                            rel=1e-9)


def test_fig6_steps_settle_to_the_steady_state(res):
    for k, v in res.step_response.items():
        assert v[-1] == pytest.approx(res.slopes[k] * res.step_force, rel=1e-4)


def test_convergence_table():
    r = convergence(presets.prc400(), n_max=10, n_freq=40)
    assert np.max(np.abs(r.static_error["static-correction"])) < 1e-13
    cl = np.abs(r.static_error["classical"])
    assert cl[0] > 0.05 and cl[-1] < 1e-3
    # the dynamic error of both forms falls by orders of magnitude, not monotonically
    for form in r.frf_error:
        assert np.min(r.frf_error[form][-3:]) < r.frf_error[form][0] / 50
    assert np.all(r.frf_error["static-correction"] < r.frf_error["classical"])


def test_bode_low_frequency_limits():
    s = presets.prc400()
    r = bode(s, n_freq=50)
    low = r.freq_hz < 2e3
    # magnitudes: the hysteretic exact curve lags by eta rad even at low frequency
    ex = np.abs(r.response["exact"][low])
    assert np.all(np.abs(np.abs(r.response["LPM"][low]) / ex - 1.2) < 0.01)
    assert np.all(np.abs(np.abs(r.response["DPM-2"][low]) / ex - 1) < 0.005)
    np.testing.assert_allclose(np.angle(r.response["exact"][low]),
                               -np.arctan(2 * s.damping.zeta(1)[0]), rtol=0.05)


@pytest.mark.slow
def test_reproduce_writes_everything(tmp_path):
    summary = reproduce(tmp_path, quick=True, only=["fig6", "convergence", "bode"],
                        progress=lambda m: None)
    for name in ("fig6/fig6.png", "fig6/fig6_slopes.csv", "fig6/fig6_data.csv",
                 "convergence/convergence.png", "convergence/convergence.csv",
                 "bode/bode.png", "bode/bode.csv", "summary.json"):
        assert (tmp_path / name).stat().st_size > 0
    on_disk = json.loads((tmp_path / "summary.json").read_text())
    assert on_disk["fig6"]["errors_vs_exact"]["lpm"] == pytest.approx(0.2, abs=1e-3)
    assert set(summary) == {"fig6", "convergence", "bode"}
    assert not list(tmp_path.rglob("*.part"))


def test_reproduce_rejects_unknown_study(tmp_path):
    with pytest.raises(ValueError, match="unknown studies"):
        reproduce(tmp_path, only=["fig7"], progress=lambda m: None)
