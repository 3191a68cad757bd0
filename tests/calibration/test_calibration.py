"""Calibration: synthetic data from a known cantilever with noise are
recovered within the stated uncertainty; parameters the data cannot
determine are reported as such; CSV inputs are checked."""

import numpy as np
import pytest

from piezocantilever import presets
from piezocantilever.beam.modes import mode_set
from piezocantilever.calibration import (CalibrationDataError, CalibrationError, FRFData,
                                         StaticData, ThermalData, calibrate, read_frf,
                                         read_static, read_thermal)
from piezocantilever.config import load_config
from piezocantilever.models.cantilever import modal_coefficients
from piezocantilever.readout import static_sensitivity
from piezocantilever.readout.noise import thermomechanical_psd


@pytest.fixture(scope="module")
def nominal():
    return presets.prc400()


@pytest.fixture(scope="module")
def true_sensor(nominal):
    # thinner than nominal, effective offset 80 % of h/2, Q 120
    h = 3.3e-6
    return (nominal.with_cantilever(thickness=h).with_piezoresistor(offset=0.8 * h / 2)
            .with_damping(120.0))


def static_data(sensor, rng, sigma=2e-6):
    force = np.linspace(0, 200e-9, 25)
    sens = float(static_sensitivity(sensor))
    v = sens * force + 3e-4 + rng.normal(0, sigma, force.size)
    return StaticData(force=force, voltage=v)


def frf_data(sensor, rng, rel=0.01):
    f1 = mode_set(sensor, 1).frequencies_hz[0]
    f = np.unique(np.concatenate([np.geomspace(1e3, 6e4, 200),
                                  f1 * (1 + np.linspace(-0.03, 0.03, 150))]))
    g = modal_coefficients(sensor, 6).transfer(f, input="base-acceleration")
    g = g * np.exp(rng.normal(0, rel, f.size) + 1j * rng.normal(0, rel, f.size))
    return FRFData(freq=f, response=g)


def thermal_data(sensor, rng, K=64, floor=1.3e-17):
    f1 = mode_set(sensor, 1).frequencies_hz[0]
    f = np.unique(np.concatenate([np.linspace(5e3, 6e4, 400),
                                  f1 * (1 + np.linspace(-0.03, 0.03, 200))]))
    s = thermomechanical_psd(sensor, f, n_modes=6) + floor
    return ThermalData(freq=f, psd=s * rng.gamma(K, 1.0 / K, f.size), averages=K)


def truth(sensor, name):
    return {"thickness": sensor.cantilever.thickness, "offset": sensor.offset,
            "q1": 120.0, "youngs_modulus": sensor.material.youngs_modulus}[name]


@pytest.mark.slow
def test_static_and_frf_recover_thickness_offset_q_within_uncertainty(nominal, true_sensor):
    # 12 noise realisations: the standardised errors must look like N(0, 1)
    z = {n: [] for n in ("thickness", "offset", "q1")}
    for seed in range(12):
        rng = np.random.default_rng(seed)
        r = calibrate(nominal, static=static_data(true_sensor, rng),
                      frf=frf_data(true_sensor, rng), fit="thickness,offset,q1")
        assert r.success
        for n in z:
            p = r.parameter(n)
            assert p.identifiable and p.std > 0
            z[n].append((p.value - truth(true_sensor, n)) / p.std)
        assert r.nuisance["voltage_offset"][0] == pytest.approx(3e-4, rel=0.05)
    for n, vals in z.items():
        vals = np.array(vals)
        assert np.all(np.abs(vals) < 4.5), (n, vals)
        assert 0.4 < np.std(vals) < 2.0, (n, vals)  # the stated uncertainty is honest
        assert np.mean(np.abs(vals) < 2) >= 0.75, (n, vals)


def test_recovered_values_are_close(nominal, true_sensor):
    rng = np.random.default_rng(99)
    r = calibrate(nominal, static=static_data(true_sensor, rng), frf=frf_data(true_sensor, rng),
                  fit=["thickness", "offset", "q1"])
    assert r.parameter("thickness").value == pytest.approx(3.3e-6, rel=1e-3)
    assert r.parameter("offset").value == pytest.approx(0.8 * 1.65e-6, rel=5e-3)
    assert r.parameter("q1").value == pytest.approx(120.0, rel=0.02)
    # the estimated scatter matches what was put in
    assert r.sigma["frf"] == pytest.approx(0.01, rel=0.15)
    assert r.sigma["static"] == pytest.approx(2e-6, rel=0.4)
    # correlations are a valid correlation matrix
    c = r.correlation
    assert c.shape == (3, 3)
    np.testing.assert_allclose(np.diag(c), 1.0)
    assert np.all(np.abs(c) <= 1 + 1e-9)
    assert np.all(np.linalg.eigvalsh(c) > -1e-9)
    # the fitted sensor reproduces the true static sensitivity
    s_fit = float(static_sensitivity(r.sensor))
    s_true = float(static_sensitivity(true_sensor))
    assert s_fit == pytest.approx(s_true, rel=2e-3)


@pytest.mark.slow
def test_thermal_spectrum_calibrates_gauge_and_q(nominal, true_sensor):
    from piezocantilever.readout.piezoresistor import gauge_factor
    # the preset's offset follows h/2, so an effective offset of 0.8 h/2 at the
    # nominal gauge factor reads as h/2 at 0.8 times the gauge factor
    gtrue = 0.8 * gauge_factor(nominal)
    z = {"gauge": [], "q1": [], "thickness": []}
    for seed in range(8):
        rng = np.random.default_rng(100 + seed)
        r = calibrate(nominal, thermal=thermal_data(true_sensor, rng),
                      fit="thickness,gauge,q1")
        for n, t in (("gauge", gtrue), ("q1", 120.0), ("thickness", 3.3e-6)):
            p = r.parameter(n)
            z[n].append((p.value - t) / p.std)
        assert r.parameter("thickness").value == pytest.approx(3.3e-6, rel=2e-3)
        assert r.nuisance["noise_floor"][0] == pytest.approx(1.3e-17, rel=0.1)
    for n, vals in z.items():
        vals = np.array(vals)
        assert np.all(np.abs(vals) < 4.5), (n, vals)
        assert np.mean(np.abs(vals) < 2) >= 0.6, (n, vals)


def test_static_data_cannot_separate_thickness_and_offset(nominal, true_sensor):
    # V/F is proportional to z / h^3: only the combination is determined
    rng = np.random.default_rng(5)
    r = calibrate(nominal, static=static_data(true_sensor, rng), fit="thickness,offset")
    off = r.parameter("offset")
    assert not off.identifiable
    assert off.value is None and off.std is None
    assert "confounded with thickness" in off.note
    th = r.parameter("thickness")
    assert th.identifiable and "given offset" in th.note


def test_static_data_cannot_see_q_or_tip_mass(nominal, true_sensor):
    rng = np.random.default_rng(6)
    r = calibrate(nominal, static=static_data(true_sensor, rng), fit="offset,q1,tip_mass")
    assert r.parameter("offset").identifiable
    for n in ("q1", "tip_mass"):
        p = r.parameter(n)
        assert not p.identifiable and p.value is None
        assert "do not depend" in p.note or "not determined" in p.note


def test_q2_outside_the_band_is_not_a_number(nominal, true_sensor):
    rng = np.random.default_rng(7)
    r = calibrate(nominal, frf=frf_data(true_sensor, rng), fit="thickness,offset,q1,q2")
    assert not r.parameter("q2").identifiable
    assert r.parameter("q2").value is None
    assert r.parameter("q1").identifiable


def test_vibrometer_frf_sees_no_piezoresistor(nominal, true_sensor):
    rng = np.random.default_rng(8)
    f = np.geomspace(1e3, 6e4, 300)
    g = modal_coefficients(true_sensor, 6).transfer(f, input="base-acceleration",
                                                    output="tip-deflection")
    g = g * np.exp(rng.normal(0, 0.01, f.size) + 1j * rng.normal(0, 0.01, f.size))
    r = calibrate(nominal, frf=FRFData(freq=f, response=g, kind="base-tip"),
                  fit="thickness,gauge")
    assert r.parameter("thickness").value == pytest.approx(3.3e-6, rel=2e-3)
    assert not r.parameter("gauge").identifiable


def test_written_config_is_read_back(tmp_path, nominal, true_sensor):
    from piezocantilever.config import write_config
    rng = np.random.default_rng(9)
    r = calibrate(nominal, static=static_data(true_sensor, rng), frf=frf_data(true_sensor, rng),
                  fit="thickness,offset,q1")
    path = write_config(r.sensor, tmp_path / "fitted.toml")
    back = load_config(path)
    assert back.cantilever.thickness == pytest.approx(r.parameter("thickness").value)
    assert back.offset == pytest.approx(r.parameter("offset").value)


def test_plot_has_a_panel_per_data_set(nominal, true_sensor):
    rng = np.random.default_rng(10)
    r = calibrate(nominal, static=static_data(true_sensor, rng), frf=frf_data(true_sensor, rng),
                  fit="thickness,offset")
    fig = r.plot()
    # static data; the FRF's magnitude and its phase
    assert len(fig.axes) == 3
    assert [ax.get_ylabel().split(" $")[0] for ax in fig.axes] == [
        "bridge output", "response per base acceleration", "phase"]
    import matplotlib.pyplot as plt
    plt.close(fig)



def test_force_tip_frf_fits_the_compliance_and_is_drawn_per_tip_force(nominal, true_sensor):
    # an AFM-style compliance FRF: tip deflection per tip force [m/N]; below
    # the first mode it is the static compliance L^3 / (3 E I) of the beam
    rng = np.random.default_rng(11)
    f = np.geomspace(1e3, 6e4, 300)
    g = modal_coefficients(true_sensor, 6).transfer(f, input="force", output="tip-deflection")
    c = true_sensor.cantilever
    k = true_sensor.material.youngs_modulus * c.width * c.thickness ** 3 / (4 * c.length ** 3)
    assert abs(g[0]) == pytest.approx(1 / k, rel=1e-2)
    g = g * np.exp(rng.normal(0, 0.01, f.size) + 1j * rng.normal(0, 0.01, f.size))
    r = calibrate(nominal, frf=FRFData(freq=f, response=g, kind="force-tip"),
                  fit="thickness")
    assert r.parameter("thickness").value == pytest.approx(3.3e-6, rel=2e-3)
    fig = r.plot()
    label = fig.axes[0].get_ylabel()
    assert label.startswith("response per tip force") and "m/N" in label
    import matplotlib.pyplot as plt
    plt.close(fig)

# -- CSV inputs --------------------------------------------------------------------
def write(path, text):
    path.write_text(text)
    return path


def test_units_from_header_and_flag(tmp_path):
    p = write(tmp_path / "s.csv", "# reference force sensor\nforce [nN],voltage\n0,0.001\n"
                                  "100,0.121\n200,0.241\n")
    d = read_static(p, units={"voltage": "V"})
    np.testing.assert_allclose(d.force, [0, 100e-9, 200e-9])
    p2 = write(tmp_path / "s2.csv", "force,voltage\n0,1\n100,121\n")
    d2 = read_static(p2, units={"force": "nN", "voltage": "mV"})
    np.testing.assert_allclose(d2.voltage, [1e-3, 0.121])


def test_frf_magnitude_phase_in_degrees(tmp_path):
    p = write(tmp_path / "f.csv", "frequency [kHz],magnitude [mV/(m/s^2)],phase [deg]\n"
                                  "1,2,0\n2,2,-90\n3,2,180\n")
    d = read_frf(p)
    np.testing.assert_allclose(d.freq, [1e3, 2e3, 3e3])
    np.testing.assert_allclose(d.response, [2e-3, -2e-3j, -2e-3], atol=1e-15)


def test_the_files_the_commands_write_are_read_by_their_suffixed_names(tmp_path):
    p = write(tmp_path / "f.csv", "frequency_hz,magnitude_v_s2_per_m,phase_rad,other\n"
                                  "1,2,0,9\n2,2,-1.5707963267948966,9\n3,2,3.141592653589793,9\n")
    d = read_frf(p)
    np.testing.assert_allclose(d.response, [2, -2j, -2], atol=1e-15)
    p = write(tmp_path / "v.csv", "frequency_hz,real_s2,imag_s2\n1,1e-9,0\n2,1e-9,0\n"
                                  "3,1e-9,1e-10\n")
    assert read_frf(p, kind="base-tip").response[2] == pytest.approx(1e-9 + 1e-10j)
    p = write(tmp_path / "s.csv", "force_n,voltage_v,voltage_sigma_v\n0,0,1e-6\n1e-7,1e-4,1e-6\n")
    d = read_static(p)
    np.testing.assert_allclose(d.sigma, [1e-6, 1e-6])


def test_thermal_units(tmp_path):
    p = write(tmp_path / "t.csv", "frequency,psd [nV**2/Hz]\n1,4\n2,5\n3,6\n")
    d = read_thermal(p, averages=10)
    np.testing.assert_allclose(d.psd, [4e-18, 5e-18, 6e-18])
    assert d.averages == 10


@pytest.mark.parametrize("text, reader, match", [
    ("force,volts\n1,2\n3,4\n", read_static,
     r"bad.csv: missing column\(s\) voltage; the file has force, volts"),
    ("force,voltage\n1,2\n,4\n3,nan\n5,6\n", read_static,
     r"bad.csv: data rows 2, 3 hold NaN, empty or infinite cells in the columns force, "
     "voltage"),
    ("force,voltage\n1,2\n3,inf\n", read_static, r"data row 2 hold NaN"),
    ("force,voltage\n", read_static, "has 0 data rows"),
    ("", read_static, "empty"),
    ("force [furlong],voltage\n1,2\n3,4\n", read_static, "column 'force'.*furlong"),
    ("force [parsec**2],voltage\n1,2\n3,4\n", read_static, "column 'force'.*dimension"),
    ("force,voltage\n1,2\n1,3\n", read_static, "2 distinct"),
    ("force,voltage,voltage_sigma\n1,2,1e-3\n2,3,0\n", read_static,
     "data row 2, column 'voltage_sigma': must be positive"),
    ("frequency,psd\n1,2\n3,4\n2,5\n", read_thermal,
     r"bad.csv: data row 3, column 'frequency': 2.0 Hz follows 3.0 Hz; frequencies must "
     "increase strictly"),
    ("frequency,psd\n1,2\n3,-4\n4,5\n", read_thermal,
     "data row 2, column 'psd': the PSD must be positive"),
    ("frequency,psd\n0,2\n3,4\n4,5\n", read_thermal,
     "data row 1, column 'frequency': frequencies must be > 0 Hz"),
    ("frequency_hz,psd_v2_per_hz\n1,2\n3,4\n", read_thermal, "has 2 data rows.*at least 3"),
    ("frequency,real\n1,2\n3,4\n4,5\n", read_frf, "has the column real but not imag"),
    ("frequency,imag\n1,2\n3,4\n4,5\n", read_frf, "an FRF needs frequency_hz with real_v_s2_per_m and imag_v_s2_per_m"),
    ("frequency,magnitude,phase\n1,2,0\n2,-2,0\n3,2,0\n", read_frf,
     "data row 2, column 'magnitude': a magnitude is negative"),
    ("force [nN,voltage\n1,2\n3,4\n", read_static, r"missing column\(s\) force"),
])
def test_bad_files_are_rejected(tmp_path, text, reader, match):
    p = write(tmp_path / "bad.csv", text)
    with pytest.raises(CalibrationDataError, match=match):
        reader(p)


def test_unit_given_twice(tmp_path):
    p = write(tmp_path / "s.csv", "force [nN],voltage\n0,1\n1,2\n")
    with pytest.raises(CalibrationDataError, match="given both in the file"):
        read_static(p, units={"force": "uN"})


@pytest.mark.parametrize("kwargs, match", [
    (dict(fit="thickness"), "no data"),
    (dict(fit="colour", static=True), "cannot fit 'colour'"),
    (dict(fit="", static=True), "nothing to fit"),
    (dict(fit="q1,q1", static=True), "names one twice"),
    (dict(fit="q1", static=True, temperature=-3.0), "temperature"),
])
def test_calibrate_rejects(nominal, true_sensor, kwargs, match):
    if kwargs.pop("static", None):
        kwargs["static"] = static_data(true_sensor, np.random.default_rng(0))
    with pytest.raises(CalibrationError, match=match):
        calibrate(nominal, **kwargs)


def test_frf_kind_is_checked():
    with pytest.raises(CalibrationDataError, match="kind"):
        FRFData(freq=[1.0, 2.0, 3.0], response=[1, 1, 1], kind="force-velocity")


def test_two_mode_frf_recovers_tip_mass_and_both_q(nominal):
    # a tip mass moves f2/f1 (docs/theory.md section 2 roots for mu = 0.5 vs 0), so
    # with both resonances in the data it separates from the thickness
    mt = 0.2 * nominal.beam_mass
    ts = nominal.with_cantilever(thickness=3.4e-6, tip_mass=mt).with_damping((120.0, 300.0))
    fi = mode_set(ts, 2).frequencies_hz
    f = np.unique(np.concatenate([np.geomspace(1e3, 3e5, 300)]
                                 + [x * (1 + np.linspace(-0.03, 0.03, 150)) for x in fi]))
    rng = np.random.default_rng(0)
    g = modal_coefficients(ts, 8).transfer(f, input="base-acceleration")
    g = g * np.exp(rng.normal(0, .01, f.size) + 1j * rng.normal(0, .01, f.size))
    r = calibrate(nominal, frf=FRFData(freq=f, response=g),
                  fit="thickness,tip_mass,gauge,q1,q2")
    for name, true in (("thickness", 3.4e-6), ("tip_mass", mt), ("q1", 120.0),
                       ("q2", 300.0)):
        p = r.parameter(name)
        assert p.identifiable
        assert abs(p.value - true) < 4.5 * p.std, (name, p.value, true, p.std)
    from piezocantilever.readout.piezoresistor import gauge_factor
    p = r.parameter("gauge")
    assert abs(p.value - gauge_factor(nominal)) < 4.5 * p.std


def test_nothing_determinable_is_said_so(nominal, true_sensor):
    rng = np.random.default_rng(11)
    d = frf_data(true_sensor, rng)
    low = FRFData(freq=d.freq[:40], response=d.response[:40])  # far below f2
    r = calibrate(nominal, frf=low, fit="q2")
    assert not r.success
    assert "no parameter" in r.message
    assert r.parameter("q2").value is None


def test_found_peak_sets_the_start_and_missing_peak_is_noted(nominal, true_sensor):
    from piezocantilever.calibration.problem import resonance_peak as _peak
    rng = np.random.default_rng(12)
    d = thermal_data(true_sensor, rng)
    f1 = mode_set(true_sensor, 1).frequencies_hz[0]
    pk = _peak(d.freq, d.psd)
    assert pk is not None and pk[0] == pytest.approx(f1, rel=2e-3)
    # half-power width f1 / Q within the PSD scatter
    assert pk[1] == pytest.approx(f1 / 120, rel=0.3)
    # a band without the resonance: no peak, and the result says so
    below = ThermalData(freq=d.freq[:100], psd=d.psd[:100], averages=64)
    assert _peak(below.freq, below.psd) is None
    r = calibrate(nominal, static=static_data(true_sensor, rng), thermal=below,
                  fit="thickness,gauge")
    assert any("no resonance peak" in n for n in r.notes)


@pytest.mark.parametrize("name, theta, field, expected", [
    ("thickness", 1.1, lambda s: s.cantilever.thickness, 1.1 * 3.5e-6),
    ("youngs_modulus", 1.1, lambda s: s.material.youngs_modulus, 1.1 * 169e9),
    # the piezoresistive part scales, the geometric 1 + 2 nu does not
    ("gauge", 1.1, lambda s: s.piezoresistor.pi_transverse, 1.1 * -66.3e-11),
    ("offset", 0.9, lambda s: s.offset, 0.9 * 1.75e-6),
    ("tip_mass", 0.5, lambda s: s.cantilever.tip_mass,
     0.05 * 2330 * 50e-6 * 3.5e-6 * 400e-6),
    ("q2", 1.1, lambda s: 1 / (2 * s.damping.zeta(2)[1]), 176.0),
])
def test_each_registered_parameter_moves_its_own_field(name, theta, field, expected):
    from piezocantilever.calibration.parameters import (PARAMETERS, build_sensor,
                                                        calibration_parameter)
    nominal = presets.prc400()
    p = calibration_parameter(name)
    s = build_sensor(nominal, {name: theta}, n_modes=3)
    assert field(s) == pytest.approx(expected, rel=1e-12)
    assert p.value(s) == pytest.approx(expected if name != "gauge" else
                                       1 + 2 * 0.064 + 1.1 * 71.8e-11 * 169e9, rel=1e-12)
    # the start value reproduces the nominal sensor, and nothing else moves
    assert build_sensor(nominal, {name: p.start(nominal)}, n_modes=3) == (
        nominal.with_piezoresistor(offset=nominal.offset) if name == "offset" else
        nominal.with_damping((160.0, 160.0, 160.0)) if name == "q2" else nominal)
    others = [q for q in PARAMETERS if q != name]
    for q in others:
        # z = h/2 follows h; the gauge factor pi_l E + ... follows E
        if (name, q) not in (("thickness", "offset"), ("youngs_modulus", "gauge")):
            assert PARAMETERS[q].value(s) == pytest.approx(PARAMETERS[q].value(nominal),
                                                           rel=1e-12)
