"""Noise sources, integrated noise and force resolution, against numbers
derived by hand from the published formulas (Nyquist; Hooge; Harley and
Kenny 2000; Doll, Park and Pruitt 2009; Gabrielson 1993) and equipartition."""

import math

import numpy as np
import pytest

from piezocantilever import presets
from piezocantilever.beam.modes import max_frequency_hz
from piezocantilever.models.cantilever import modal_coefficients
from piezocantilever.errors import ParameterError
from piezocantilever.readout.noise import (Amplifier, NoiseModel, ResistorGeometry,
                                           amplifier_psd, bias_power,
                                           bridge_johnson_density, hooge_psd,
                                           hooge_resistor_psd, johnson_arm_psd,
                                           johnson_psd, noise_budget,
                                           resolution, thermomechanical_psd,
                                           with_resistor_geometry)

KB = 1.380649e-23


@pytest.fixture(scope="module")
def sensor():
    return presets.prc400()


def test_johnson_800_ohm_by_hand(sensor):
    # 4 k_B T R = 4 * 1.380649e-23 * 300 * 800 = 1.32542304e-17 V^2/Hz
    assert bridge_johnson_density(sensor) == pytest.approx(math.sqrt(1.32542304e-17), rel=1e-12)
    assert bridge_johnson_density(sensor) == pytest.approx(3.6406e-9, rel=1e-4)
    psd = johnson_psd(sensor, NoiseModel(), [1.0, 1e3, 1e5])
    np.testing.assert_allclose(psd, 1.32542304e-17, rtol=1e-12)


def test_budget_table_names_the_total_psd_as_a_thermal_spectrum_reads_it(sensor, tmp_path):
    from piezocantilever.calibration import read_thermal
    from piezocantilever.io import write_csv
    # far below the first mode of a Johnson-only readout the total is 4 k_B T R
    # plus the thermomechanical floor, 1e-4 of it there
    b = noise_budget(sensor, NoiseModel(), [10.0, 100.0, 1e3])
    cols = b.columns()
    assert list(cols) == ["frequency_hz", "psd_v2_per_hz", "psd_johnson_v2_per_hz",
                          "psd_hooge_v2_per_hz", "psd_amplifier_v2_per_hz",
                          "psd_thermomechanical_v2_per_hz", "psd_base_sensor_v2_per_hz",
                          "force_density_n_per_rthz"]
    assert set(b.column_units()) == set(cols)
    np.testing.assert_allclose(cols["psd_v2_per_hz"], 4 * KB * 300 * 800, rtol=2e-4)
    write_csv(tmp_path / "psd.csv", cols)
    spectrum = read_thermal(tmp_path / "psd.csv")
    np.testing.assert_array_equal(spectrum.psd, cols["psd_v2_per_hz"])


def test_johnson_of_four_arms_is_thevenin_resistance(sensor):
    # quarter bridge, completion half of 2 kOhm: R_th = 800 || 800 + 2000 || 2000 = 1400 ohm
    nm = NoiseModel(completion_resistance=2000.0)
    assert johnson_psd(sensor, nm, [10.0])[0] == pytest.approx(4 * KB * 300 * 1400, rel=1e-12)
    arms = johnson_arm_psd(sensor, nm)
    assert len(arms) == 4
    assert arms["arm1_active"] == pytest.approx(KB * 300 * 800)
    assert arms["arm3_completion"] == pytest.approx(KB * 300 * 2000)
    # a full bridge has no completion arms: R_c is ignored
    full = sensor.with_bridge(active_arms=4)
    assert johnson_psd(full, nm, [10.0])[0] == pytest.approx(4 * KB * 300 * 800)


def test_gain_scales_every_source_squared(sensor):
    nm = NoiseModel(hooge_alpha=1e-5, carrier_count=1e9,
                    amplifier=Amplifier(voltage_density=5e-9))
    f = np.array([3.0, 300.0, 30e3])
    b1 = noise_budget(sensor, nm, f)
    b10 = noise_budget(sensor.with_bridge(gain=10.0), nm, f)
    for k in b1.sources:
        np.testing.assert_allclose(b10.sources[k], 100 * b1.sources[k], rtol=1e-10)
    # and the force-referred noise does not change with the gain
    np.testing.assert_allclose(b10.force_density, b1.force_density, rtol=1e-10)


def test_hooge_from_the_bridge_equation(sensor):
    # V_out = V_b (R1/(R1+R2) - R3/(R3+R4)); dV/dR1 = V_b R2/(R1+R2)^2 = V_b/(4R)
    # S_R/R^2 = alpha/(N f)  (Hooge)  =>  S_V = (V_b/(4R))^2 R^2 alpha/(N f)
    alpha, N, Vb, R = 2e-6, 3.0e10, sensor.bridge.bias, sensor.piezoresistor.resistance
    nm = NoiseModel(hooge_alpha=alpha, carrier_count=N)
    f = np.array([1.0, 10.0, 1e3])

    def vout(r1):
        return Vb * (r1 / (r1 + R) - R / (R + R))
    dv_dr = (vout(R * (1 + 1e-6)) - vout(R * (1 - 1e-6))) / (2e-6 * R)
    expected = dv_dr ** 2 * R ** 2 * alpha / (N * f)
    np.testing.assert_allclose(hooge_psd(sensor, nm, f), expected, rtol=1e-8)
    # Harley & Kenny's resistor voltage alpha V_R^2/(N f) with V_R = V_b/2 ...
    np.testing.assert_allclose(hooge_resistor_psd(sensor, nm, f),
                               alpha * (Vb / 2) ** 2 / (N * f), rtol=1e-12)
    # ... which is Doll/piezod's bridge figure alpha V_b^2 n/(4 N f): 4x ours (the divider)
    doll = alpha * Vb ** 2 * 1 / (4 * N * f)
    np.testing.assert_allclose(hooge_psd(sensor, nm, f), doll / 4, rtol=1e-12)
    # n active arms add their independent PSDs
    np.testing.assert_allclose(hooge_psd(sensor.with_bridge(active_arms=4), nm, f),
                               4 * expected, rtol=1e-8)


def test_hooge_integrated_is_logarithmic(sensor):
    alpha, N = 1e-5, 5e9
    nm = NoiseModel(hooge_alpha=alpha, carrier_count=N)
    r = resolution(sensor, nm, band=(1.0, 1e4))
    by_hand = math.sqrt(alpha * 2.0 ** 2 / (16 * N) * math.log(1e4))
    assert r.rms["hooge"] == pytest.approx(by_hand, rel=1e-4)
    # Johnson over 1..10 kHz: sqrt(4kTR * 9999 Hz)
    assert r.rms["johnson"] == pytest.approx(math.sqrt(1.32542304e-17 * 9999), rel=1e-9)


def test_amplifier_noise_by_hand(sensor):
    amp = Amplifier(voltage_density=8e-9, current_density=40e-15, voltage_corner=10.0)
    nm = NoiseModel(amplifier=amp, completion_resistance=1000.0)
    f = np.array([1.0, 10.0, 1e4])
    # e_n^2 (1 + 10/f) + i_n^2 ((800/2)^2 + (1000/2)^2)
    expected = 64e-18 * (1 + 10 / f) + (40e-15) ** 2 * (400.0 ** 2 + 500.0 ** 2)
    np.testing.assert_allclose(amplifier_psd(sensor, nm, f), expected, rtol=1e-12)


def test_resolution_of_the_preset_is_about_0p3_nN(sensor):
    # docs/theory.md section 4: Doll's quarter-bridge V/f = (V_b/4) 6 pi_l (L - l_pr/2)/(b h^2)
    s = sensor.with_piezoresistor(geometric_term=False, end=400e-6 / 3)
    L, b, h = 400e-6, 50e-6, 3.5e-6
    v_per_n = 0.5 * 6 * 71.8e-11 * (L - L / 6) / (b * h ** 2)
    assert v_per_n == pytest.approx(1172.5, rel=1e-3)  # "1.17 kV/N"
    r = resolution(s, NoiseModel(), band=(1.0, 10e3))
    assert r.sensitivity == pytest.approx(v_per_n, rel=1e-9)
    mdf = math.sqrt(4 * KB * 300 * 800 * (10e3 - 1)) / v_per_n
    assert mdf == pytest.approx(0.31e-9, rel=0.01)
    # thermomechanical noise adds a little (< 0.1 %) at Q = 160
    assert r.mdf_static == pytest.approx(mdf, rel=1e-3)
    # far below f1 = 30 kHz the dynamic figure is the static one within the
    # (f/f1)^2 roll-up of |G_f|
    assert r.mdf_dynamic == pytest.approx(r.mdf_static, rel=0.05)
    assert r.mdf_dynamic < r.mdf_static
    # LPM over-predicts V/f by 2L/(2L - l_pr) = 1.2 (docs/theory.md section 5)
    assert r.lumped_sensitivity / r.sensitivity == pytest.approx(1.2, rel=1e-9)


def test_bias_power_per_arm(sensor):
    p = bias_power(sensor)
    assert p["per_arm_w"] == pytest.approx(2.0 ** 2 / (4 * 800))  # 1.25 mW
    assert p["bridge_w"] == pytest.approx(4 * 1.25e-3)


def test_resistor_geometry_by_hand():
    g = ResistorGeometry(width=5e-6, junction_depth=0.2e-6, legs=2, sheet_resistance=100.0,
                         carrier_concentration=1e25)
    assert g.resistance(100e-6) == pytest.approx(100 * 2 * 100 / 5)  # 4 kOhm, 40 squares
    assert g.carrier_count(100e-6) == pytest.approx(1e25 * 2 * 100e-6 * 5e-6 * 0.2e-6)
    g2 = ResistorGeometry(width=5e-6, junction_depth=0.2e-6, resistivity=2e-5)
    assert g2.sheet == pytest.approx(100.0)


def test_from_geometry_sets_resistance_and_carriers(sensor):
    g = ResistorGeometry(width=10e-6, junction_depth=0.3e-6, legs=2, sheet_resistance=30.0,
                         carrier_concentration=1e25)
    nm = NoiseModel.from_geometry(sensor, g, hooge_alpha=1e-5)
    s = with_resistor_geometry(sensor, g)
    lp = sensor.piezoresistor.length
    assert s.piezoresistor.resistance == pytest.approx(30 * 2 * lp / 10e-6)
    assert nm.carrier_count == pytest.approx(1e25 * 2 * lp * 10e-6 * 0.3e-6)


@pytest.mark.parametrize("q", [5.0, 160.0])
def test_thermomechanical_equipartition(sensor, q):
    # int_0^inf S_w df = k_B T / k, as the number of modes grows: mode i holds
    # 12 / lambda_i^4 of it (phi_i(L)^2 = 4/(mL)), the tail beyond 30 modes ~2e-6
    # a thin beam, so that 50 f_30 stays in the Euler-Bernoulli range (beta h < 1)
    s = sensor.with_cantilever(thickness=0.1e-6).with_damping(q)
    n = 30
    fi = mode_set_freqs(s, n)
    zeta = 1 / (2 * q)
    grids = [np.geomspace(1e-3, 50 * fi[-1], 20000)]
    for f0 in fi:
        grids.append(f0 * (1 + zeta * np.sinh(np.linspace(-14, 14, 4001))))
    f = np.unique(np.concatenate(grids))
    # the tail above the model's range holds < 1e-12 of the variance (PSD ~ f^-4)
    f = f[(f > 0) & (f <= max_frequency_hz(s))]
    psd = thermomechanical_psd(s, f, n_modes=n, output="tip-deflection")
    var = np.trapezoid(psd, f)
    assert var == pytest.approx(KB * 300 / s.stiffness, rel=2e-4)
    # mode 1 alone: 12 / 1.8751041^4 of it
    psd1 = thermomechanical_psd(s, f, n_modes=1, output="tip-deflection")
    assert np.trapezoid(psd1, f) == pytest.approx(KB * 300 / s.stiffness * 12 / 1.8751041 ** 4,
                                                  rel=2e-4)


def mode_set_freqs(s, n):
    from piezocantilever.beam.modes import mode_set
    return mode_set(s, n).frequencies_hz


def test_thermomechanical_shows_resonances(sensor):
    f1 = mode_set_freqs(sensor, 2)
    f = np.array([f1[0] / 10, f1[0], 3 * f1[0], f1[1]])
    psd = thermomechanical_psd(sensor, f, output="voltage")
    assert psd[1] > 1e3 * psd[0]  # Q^2 ~ 2.6e4 peak over the floor
    assert psd[3] > 10 * psd[2]  # the second mode is visible too


def test_thermal_force_floor_matches_single_mode_textbook(sensor):
    # Gabrielson (1993): force noise sqrt(4 k_B T k / (omega_1 Q)) below resonance
    f = np.array([100.0])
    thermo = thermomechanical_psd(sensor, f, output="voltage")
    g = modal_coefficients(sensor, 6).transfer(f)
    w1 = 2 * np.pi * mode_set_freqs(sensor, 1)[0]
    textbook = 4 * KB * 300 * sensor.stiffness / (w1 * 160)
    assert thermo[0] / abs(g[0]) ** 2 == pytest.approx(textbook, rel=0.15)


def test_force_density_below_resonance_is_johnson_over_sensitivity(sensor):
    b = noise_budget(sensor, NoiseModel(), [10.0])
    sens = resolution(sensor, NoiseModel(), band=(1, 10)).sensitivity
    assert b.force_density[0] == pytest.approx(3.6406e-9 / sens, rel=1e-3)


def test_base_sensor_noise_static_limit(sensor):
    # at low frequency G_S -> C_pz * (static Y per S''); check against the core static result
    from piezocantilever.beam.static import slope_difference_per_base_acceleration
    from piezocantilever.readout.piezoresistor import voltage_per_slope
    nm = NoiseModel(base_acceleration_density=1e-3)
    b = noise_budget(sensor, nm, [1.0])
    gs = voltage_per_slope(sensor) * slope_difference_per_base_acceleration(sensor)
    assert b.sources["base_sensor"][0] == pytest.approx((gs * 1e-3) ** 2, rel=1e-6)


def test_modal_transfer_converges_to_the_exact_response():
    # the DPM-n with its static residuals against the exact PDE (docs/theory.md
    # section 9), undamped, between resonances: the error falls as n grows
    from piezocantilever.models import exact_frequency_response
    s = presets.prc400().with_damping(1e12)
    f = np.array([50.0, 2e4, 1.0e5, 3.0e5])
    errs = []
    for n in (2, 4, 8, 16):
        mc = modal_coefficients(s, n)
        for inp in ("force", "base-acceleration"):
            for out in ("voltage", "tip-deflection"):
                exact = exact_frequency_response(s, f, input=inp, output=out)
                errs.append((n, np.max(np.abs(mc.transfer(f, input=inp, output=out) / exact
                                              - 1))))
    worst = {n: max(e for m, e in errs if m == n) for n in (2, 4, 8, 16)}
    assert worst[16] < 1e-6
    assert worst[16] < worst[8] < worst[4]


@pytest.mark.parametrize("kwargs, match", [
    (dict(temperature=-1.0), "temperature"),
    (dict(hooge_alpha=1e-5), "carrier count"),
    (dict(hooge_alpha=-1.0), "hooge_alpha"),
    (dict(carrier_count=0.0), "carrier_count"),
    (dict(completion_resistance=-5.0), "completion_resistance"),
    (dict(n_modes=0), "n_modes"),
    (dict(base_displacement_density=float("nan")), "base_displacement_density"),
])
def test_noise_model_rejects(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        NoiseModel(**kwargs)


@pytest.mark.parametrize("kwargs, match", [
    (dict(width=5e-6, junction_depth=1e-7), "exactly one"),
    (dict(width=5e-6, junction_depth=1e-7, sheet_resistance=1.0, resistivity=1.0),
     "exactly one"),
    (dict(width=0.0, junction_depth=1e-7, sheet_resistance=1.0), "width"),
    (dict(width=5e-6, junction_depth=1e-7, sheet_resistance=1.0, legs=0), "legs"),
])
def test_resistor_geometry_rejects(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        ResistorGeometry(**kwargs)


@pytest.mark.parametrize("band, match", [
    ((10.0, 1.0), "f_lo < f_hi"), ((0.0, 1.0), "positive"), ((1.0,), "two frequencies"),
    ((1.0, 1e300), "Euler-Bernoulli"),
])
def test_resolution_rejects_bad_band(sensor, band, match):
    with pytest.raises(ParameterError, match=match):
        resolution(sensor, NoiseModel(), band=band)


def test_amplifier_rejects_negative():
    with pytest.raises(ParameterError, match="voltage_density"):
        Amplifier(voltage_density=-1e-9)


def test_frequencies_must_be_positive(sensor):
    with pytest.raises(ParameterError, match="> 0 Hz"):
        johnson_psd(sensor, NoiseModel(), [0.0, 1.0])


# -- the noise command and the noise study ------------------------------------------
def _run_json(capsys, *argv):
    import json
    from piezocantilever.cli.main import main
    assert main(list(argv)) == 0
    out = capsys.readouterr().out
    assert out.count("\n") == 1
    return json.loads(out)


def test_noise_command_reproduces_the_0p3_nN_check(capsys, tmp_path):
    d = _run_json(capsys, "noise", "--preset", "prc400", "--band", "1:10e3", "--json",
                  "--plot", str(tmp_path / "n.png"), "--out", str(tmp_path / "n.csv"))
    assert d["rms_v"]["johnson"] == pytest.approx(math.sqrt(1.32542304e-17 * 9999), rel=1e-9)
    assert d["mdf_static_n"] == pytest.approx(0.31e-9, rel=0.02)
    assert d["power"]["per_arm_w"] == pytest.approx(1.25e-3)
    assert (tmp_path / "n.png").stat().st_size > 0
    import pandas as pd
    cols = pd.read_csv(tmp_path / "n.csv")
    assert {"frequency_hz", "psd_johnson_v2_per_hz", "psd_v2_per_hz"} <= set(cols)


def test_noise_command_geometry_and_units(capsys):
    d = _run_json(capsys, "noise", "--preset", "prc400", "--band", "1 Hz:10 kHz", "--json",
                  "--hooge-alpha", "1e-5", "--sheet-resistance", "30", "--resistor-width",
                  "10 um", "--junction-depth", "0.3 um", "--doping", "1e19 cm^-3",
                  "--amplifier-voltage-noise", "4 nV/Hz^0.5")
    lp = 133.33e-6
    assert d["resistance_ohm"] == pytest.approx(30 * 2 * lp / 10e-6)
    N = 1e25 * 2 * lp * 10e-6 * 0.3e-6
    assert d["carrier_count"] == pytest.approx(N, rel=1e-9)
    assert d["rms_v"]["hooge"] == pytest.approx(
        math.sqrt(1e-5 * 4 / (16 * N) * math.log(1e4)), rel=1e-4)
    assert d["rms_v"]["amplifier"] == pytest.approx(4e-9 * math.sqrt(9999), rel=1e-6)


@pytest.mark.parametrize("argv, match", [
    (["--band", "10"], "F_LO:F_HI"),
    (["--band", "10:1"], "0 < F_LO < F_HI"),
    (["--band", "1:10e3", "--temperature", "300 m"], "dimension"),
    (["--band", "1:10e3", "--hooge-alpha", "1e-5"], "carrier count"),
    (["--band", "1:10e3", "--sheet-resistance", "30"], "resistor_width"),
])
def test_noise_command_errors(capsys, argv, match):
    from piezocantilever.cli.main import main
    assert main(["noise", "--preset", "prc400", *argv]) == 2
    err = capsys.readouterr().err
    assert match in err and "Traceback" not in err


def test_noise_study_quick(tmp_path):
    from piezocantilever.studies import noise as study
    s = study.run(tmp_path, quick=True, progress=lambda m: None)
    for name in s["figures"] + s["tables"]:
        assert (tmp_path / name).stat().st_size > 0
    assert s["mdf_johnson_only_1hz_10khz_n"] == pytest.approx(0.31e-9, rel=0.02)
    # more sources, more noise; the DPM figure is below the static one below f1
    assert s["mdf_1hz_10khz_n"]["dpm"] > s["mdf_johnson_only_1hz_10khz_n"]
    # Hooge/Johnson knee by hand: alpha V_b^2 / (16 N) / (4 k T R)
    N = 1e25 * 2 * 133.33e-6 * 10e-6 * 0.3e-6
    R = 30 * 2 * 133.33e-6 / 10e-6
    assert s["hooge_johnson_knee_hz"] == pytest.approx(
        1e-5 * 4 / (16 * N) / (4 * KB * 300 * R), rel=1e-9)


def test_thermomechanical_peaks_agree_with_fdt_on_the_exact_pde(sensor):
    # FDT for the collocated tip: S_w = (4 k_B T / omega) |Im G_tip(omega)|; for the
    # exact PDE with hysteretic loss eta = 1/Q the peak matches a viscous mode of the
    # same Q (both give 2 k_B T phi_L^2 / (zeta omega_1^3) there)
    from piezocantilever.beam.exact import exact_response
    from piezocantilever.beam.modes import mode_set
    f_modes = mode_set(sensor, 2).frequencies_hz
    for fi in f_modes:
        ex = exact_response(sensor, [fi], loss_factor=1 / 160).tip_f[0]
        fdt = 4 * KB * 300 / (2 * np.pi * fi) * abs(ex.imag)
        ours = thermomechanical_psd(sensor, [fi], n_modes=8, output="tip-deflection")[0]
        assert ours == pytest.approx(fdt, rel=0.01)


def test_bias_tradeoff_johnson_limited_and_hooge_limited(sensor):
    from piezocantilever.readout.noise import bias_tradeoff
    # Johnson only: MDF ~ 1/V_b, power ~ V_b^2
    t = bias_tradeoff(sensor, NoiseModel(), band=(1, 1e3), biases=[1.0, 2.0, 4.0])
    np.testing.assert_allclose(t.mdf_static[0] / t.mdf_static, [1, 2, 4], rtol=1e-3)
    np.testing.assert_allclose(t.power_per_arm, np.array([1, 4, 16]) / (4 * 800))
    # Hooge-dominated: signal and 1/f noise both ~ V_b, the MDF saturates at
    # sqrt(alpha ln(f2/f1) / (16 N)) / (S / V_b)
    nm = NoiseModel(hooge_alpha=1e-3, carrier_count=1e6)
    t = bias_tradeoff(sensor, nm, band=(1, 100), biases=[10.0, 20.0])
    sens_per_volt = resolution(sensor, NoiseModel(), band=(1, 100)).sensitivity / 2.0
    floor = math.sqrt(1e-3 * math.log(100) / (16 * 1e6)) / sens_per_volt
    np.testing.assert_allclose(t.mdf_static, floor, rtol=1e-3)
    with pytest.raises(ParameterError, match="biases"):
        bias_tradeoff(sensor, NoiseModel(), band=(1, 10), biases=[-1.0])


def test_noise_table_in_the_config_equals_the_flags(tmp_path, capsys):
    # the same readout given as a [noise] table and as flags gives the same numbers;
    # a flag given on the command line wins over the table
    import json
    from piezocantilever.cli.main import main
    cfg = tmp_path / "c.toml"
    cfg.write_text('preset = "prc400"\n[noise]\nhooge_alpha = 1e-5\ncarrier_count = 1e9\n'
                   'amplifier_voltage_noise = "4 nV/Hz**0.5"\ntemperature = "310 K"\n')
    assert main(["noise", str(cfg), "--band", "1:10e3", "--json"]) == 0
    from_table = json.loads(capsys.readouterr().out)
    assert main(["noise", "--preset", "prc400", "--band", "1:10e3", "--json",
                 "--hooge-alpha", "1e-5", "--carrier-count", "1e9",
                 "--amplifier-voltage-noise", "4 nV/Hz**0.5", "--temperature", "310"]) == 0
    from_flags = json.loads(capsys.readouterr().out)
    assert from_table["rms_v"] == pytest.approx(from_flags["rms_v"], rel=1e-12)
    assert from_table["rms_v"]["hooge"] > 0
    assert main(["noise", str(cfg), "--band", "1:10e3", "--json", "--hooge-alpha", "0"]) == 0
    assert json.loads(capsys.readouterr().out)["rms_v"]["hooge"] == 0


def test_noise_table_rejects_unknown_keys(tmp_path):
    from piezocantilever.config import ConfigError, load_config
    cfg = tmp_path / "c.toml"
    cfg.write_text('preset = "prc400"\n[noise]\nhoge_alpha = 1e-5\n')
    with pytest.raises(ConfigError, match="unknown key noise.hoge_alpha"):
        load_config(cfg)
    cfg.write_text('preset = "prc400"\n[noise]\nmodes = 0\n')
    with pytest.raises(ConfigError, match="noise.modes"):
        load_config(cfg)
