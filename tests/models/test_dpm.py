"""DPM-n and the LPM against the exact PDE solution and closed-form statics."""

import numpy as np
import pytest
import scipy.signal

from piezocantilever import ParameterError, presets
from piezocantilever.beam import mode_set
from piezocantilever.models import dpm, exact_frequency_response, lpm


@pytest.fixture
def undamped():
    # damping is not in the PDE reference: compare without it
    return presets.prc400().with_damping(1e12)


def test_textbook_sensitivity():
    # Doll, Park & Pruitt 2009 (without efficiency factors): resistor on [0, l],
    # narrow beam, quarter bridge, no geometric term:
    # V/f = (V_b / 4) 6 pi_l (L - l/2) / (b h^2)
    s = presets.prc400().with_piezoresistor(geometric_term=False)
    c, pr = s.cantilever, s.piezoresistor
    expected = s.bridge.bias / 4 * 6 * pr.pi_longitudinal * (c.length - pr.end / 2) / (
        c.width * c.thickness ** 2)
    assert exact_frequency_response(s, [0.0])[0].real == pytest.approx(expected, rel=1e-12)
    assert expected == pytest.approx(1.17e3, rel=0.01)  # docs/theory.md section 4


def test_static_correction_is_exact_statically_for_every_n():
    s = presets.prc400().with_cantilever(tip_mass=1e-10)
    exact = exact_frequency_response(s, [0.0])[0].real
    for n in range(1, 9):
        m = dpm(s, n, form="static-correction")
        assert m.sensitivity() == pytest.approx(exact, rel=1e-12)
        assert m.sensitivity(output="tip-deflection") == pytest.approx(1 / s.stiffness,
                                                                       rel=1e-12)


def test_classical_static_error_converges_not_monotonically():
    s = presets.prc400()
    exact = exact_frequency_response(s, [0.0])[0].real
    err = {n: dpm(s, n, form="classical").sensitivity() / exact - 1 for n in (1, 2, 3, 6, 20, 60)}
    # docs/theory.md section 3 quotes +5.4 %, +0.13 %, -0.51 %, -0.07 %
    assert err[1] == pytest.approx(0.054, abs=0.001)
    assert err[2] == pytest.approx(0.0013, abs=0.0002)
    assert err[3] == pytest.approx(-0.0051, abs=0.0002)
    assert err[6] == pytest.approx(-0.0007, abs=0.0001)
    assert abs(err[20]) < 1e-5 and abs(err[60]) < 1e-6
    # classical static gain = sum a_i phi_i(L) / omega_i^2, the modal expansion of
    # D2; its terms fall like 1/lambda_i^3, so the tail like 1/n^2: 20 -> 60 gives ~9x
    assert abs(err[20]) / abs(err[60]) > 6


def test_lpm_overpredicts_by_2L_over_2L_minus_l():
    # docs/theory.md section 5: +20 % for a resistor on [0, L/3]
    for frac in (1 / 3, 0.2, 0.5):
        s = presets.prc400().with_piezoresistor(end=400e-6 * frac)
        exact = exact_frequency_response(s, [0.0])[0].real
        L, l = s.cantilever.length, s.piezoresistor.end
        assert lpm(s).sensitivity() / exact == pytest.approx(2 * L / (2 * L - l), rel=1e-12)


def test_lpm_parameters():
    s = presets.prc400().with_cantilever(tip_mass=2e-10)
    m = lpm(s)
    w1 = mode_set(s, 1).omega[0]
    np.testing.assert_allclose(np.sort(np.abs(m.realization.poles())), [w1, w1], rtol=1e-12)
    assert m.sensitivity(output="tip-deflection") == pytest.approx(1 / s.stiffness)
    # m_b is chosen so the static tip deflection under S'' is the exact one
    L, EI = s.cantilever.length, s.bending_stiffness
    exact = -(s.mass_per_length * L ** 4 / (8 * EI) + s.cantilever.tip_mass * L ** 3 / (3 * EI))
    assert m.sensitivity(input="base-acceleration", output="tip-deflection") == \
        pytest.approx(exact, rel=1e-12)


@pytest.mark.parametrize("channel", [("force", "voltage"), ("force", "tip-deflection"),
                                     ("base-acceleration", "voltage"),
                                     ("base-acceleration", "tip-deflection")])
def test_frequency_response_converges_to_exact(undamped, channel):
    inp, out = channel
    f = np.array([1e3, 1e4, 2e4, 5e4, 1.2e5, 3e5])  # between resonances, below mode 4
    exact = exact_frequency_response(undamped, f, input=inp, output=out)
    errs = []
    for n in (4, 8, 16, 32):
        g = dpm(undamped, n, form="static-correction").frequency_response(f, input=inp,
                                                                           output=out)
        errs.append(np.max(np.abs(g / exact - 1)))
    # the force path has the static correction; the S'' path converges like n^-5
    final = 1e-6 if inp == "force" else 1e-5
    assert errs[0] < 0.1 and errs[-1] < final
    assert errs[-1] < errs[0] / 100


def test_static_correction_beats_classical_at_low_frequency(undamped):
    f = np.array([1e3, 1e4])
    exact = exact_frequency_response(undamped, f)
    for n in (2, 4, 8):
        e_sc = np.abs(dpm(undamped, n, form="static-correction").frequency_response(f)
                      / exact - 1)
        e_cl = np.abs(dpm(undamped, n, form="classical").frequency_response(f) / exact - 1)
        assert np.all(e_sc < e_cl)


def test_hysteretic_reference_matches_damped_modes_near_resonance():
    # viscous zeta = eta / 2 and hysteretic eta agree at the resonance
    q = 100.0
    s = presets.prc400().with_damping(q)
    w1 = mode_set(s, 1).omega[0]
    f = np.array([w1 / (2 * np.pi)])
    g = dpm(s, 12, form="static-correction").frequency_response(f, output="tip-deflection")
    ex = exact_frequency_response(s, f, output="tip-deflection", loss_factor=1 / q)
    assert abs(g[0]) == pytest.approx(abs(ex[0]), rel=0.01)


def test_paper_form_equals_two_input_realisation():
    s = presets.prc400().with_cantilever(tip_mass=5e-11)
    m = dpm(s, 5, form="static-correction", points=[1e-4, 3e-4])
    f = np.array([3e3, 4e4, 2.5e5])
    sv = 2j * np.pi * f
    P = m.derivative_inputs.frequency_response(f)
    R = m.realization.frequency_response(f)
    # U = [S'', f, f', f'']: a harmonic force drives the last three as f, s f, s^2 f
    combined = P[:, 1] + sv * P[:, 2] + sv ** 2 * P[:, 3]
    np.testing.assert_allclose(combined, R[:, 1], rtol=1e-10)
    np.testing.assert_allclose(P[:, 0], R[:, 0], rtol=1e-10)


def test_exports_to_control_and_scipy():
    import control
    m = dpm(presets.prc400(), 3)
    sys_c = m.derivative_inputs.to_control()
    assert isinstance(sys_c, control.StateSpace)
    assert sys_c.input_labels == list(m.derivative_inputs.input_names)
    f = np.array([1e3, 5e4])
    resp = sys_c.frequency_response(2 * np.pi * f)
    np.testing.assert_allclose(np.asarray(resp.frdata), m.derivative_inputs.frequency_response(f),
                               rtol=1e-12)
    sys_s = m.derivative_inputs.to_scipy()
    assert isinstance(sys_s, scipy.signal.StateSpace)
    np.testing.assert_array_equal(sys_s.A, m.derivative_inputs.A)


def test_field_outputs_export_to_control():
    """A model with field points (names like 'w@0.0002') exports to
    python-control, which forbids '.' in names, and keeps its response."""
    import control
    sensor = presets.prc400()
    x = 0.5 * sensor.cantilever.length
    m = dpm(sensor, 3, points=[x])
    sys_c = m.derivative_inputs.to_control()
    assert isinstance(sys_c, control.StateSpace)
    assert all("." not in name for name in sys_c.output_labels)
    f = np.array([1e3, 5e4])
    np.testing.assert_allclose(np.asarray(sys_c.frequency_response(2 * np.pi * f).frdata),
                               m.derivative_inputs.frequency_response(f), rtol=1e-12)


def test_outputs_at_points_match_exact_shape(undamped):
    L = undamped.cantilever.length
    x = [0.25 * L, 0.5 * L, L]
    m = dpm(undamped, 24, form="static-correction", points=x)
    f = np.array([0.0, 2e4, 1e5])
    R = m.realization.frequency_response(f)
    for k, xk in enumerate(x):
        ex = exact_frequency_response(undamped, f, output=f"w@{xk}")
        np.testing.assert_allclose(R[2 + k, 1], ex, rtol=1e-6)


def test_voltage_is_cpz_times_slope():
    # C_pz by hand (docs/theory.md section 4): G_a n V_b / 4 (1 + 2 nu + pi_l E) z / (L2 - L1)
    s = presets.prc400()
    cpz = 1.0 * 1 * 2.0 / 4 * (1 + 2 * 0.064 + 71.8e-11 * 169e9) * 1.75e-6 / 133.33e-6
    m = dpm(s, 2)
    assert m.coefficients.voltage_per_slope == pytest.approx(cpz, rel=1e-12)
    # the voltage row is C_pz times phi'(L2) - phi'(L1), here by central differences
    h = 1e-4 * s.cantilever.length
    L1, L2 = s.piezoresistor.start, s.piezoresistor.end

    def slope(x):
        return (m.modes.shape(np.array([x + h]))[:, 0]
                - m.modes.shape(np.array([max(x - h, 0.0)]))[:, 0]) / (x + h - max(x - h, 0.0))
    # at x = 0 the one-sided difference of phi ~ x^2 is h phi''(0) / 2: subtract it
    a = slope(L2) - (slope(L1) - h * m.modes.shape(np.array([0.0]), 2)[:, 0] / 2)
    np.testing.assert_allclose(m.derivative_inputs.C[0, :2], cpz * a, rtol=1e-6)


def test_zeros_report_the_right_half_plane_zero():
    s = presets.prc400()
    m = dpm(s, 12, form="static-correction")
    w1 = m.modes.omega[0]
    z = m.zeros()
    rhp = z[z.real > 0]
    # the exact PDE has real RHP zeros at 6.08 and 38.67 omega_1 (brentq on the
    # exact transfer function, tests/beam/test_exact.py); DPM-12 finds both
    assert abs(rhp[0].imag) < 1e-6 * w1 and abs(rhp[1].imag) < 1e-6 * w1
    assert rhp[0].real / w1 == pytest.approx(6.08, abs=0.02)
    assert rhp[1].real / w1 == pytest.approx(38.67, rel=0.01)
    assert not m.is_minimum_phase()
    # a resistor spanning the whole beam senses the tip slope: collocated-like, no RHP zero
    full = dpm(s.with_piezoresistor(end=s.cantilever.length * 0.999), 12,
               form="static-correction")
    assert full.zeros().real.max() < 0 or full.is_minimum_phase()


@pytest.mark.parametrize("kwargs, match", [
    (dict(n_modes=0), "number of modes"),
    (dict(n_modes=2, form="modal"), "form"),
    (dict(n_modes=2, points=[1.0]), "outside the beam"),
])
def test_bad_arguments(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        dpm(presets.prc400(), **kwargs)


def test_bad_channel_names():
    m = dpm(presets.prc400(), 2)
    with pytest.raises(ParameterError, match="input"):
        m.frequency_response([1.0], input="torque")
    with pytest.raises(ParameterError, match="output"):
        m.frequency_response([1.0], output="current")


@pytest.mark.parametrize("form", ["classical", "static-correction"])
def test_base_correction_is_exact_statically(form):
    s = presets.prc400().with_cantilever(tip_mass=2e-10)
    L = s.cantilever.length
    pts = [0.3 * L, 0.7 * L]
    ex = {o: exact_frequency_response(s, [0.0], input="base-acceleration", output=o)[0].real
          for o in ("voltage", "tip-deflection", f"w@{pts[0]}", f"w@{pts[1]}")}
    for n in (1, 3, 7):
        m = dpm(s, n, form=form, points=pts, base_correction=True)
        names = ["voltage", "tip-deflection", f"w@{pts[0]:.6g}", f"w@{pts[1]:.6g}"]
        for o, key in zip(names, ex):
            assert m.sensitivity(input="base-acceleration", output=o) == \
                pytest.approx(ex[key], rel=1e-10)
        # the paper form carries the same feedthrough
        np.testing.assert_allclose(m.derivative_inputs.D[:, 0], m.realization.D[:, 0])


def test_base_correction_speeds_up_dynamic_convergence():
    s = presets.prc400().with_cantilever(tip_mass=presets.prc400().beam_mass).with_damping(1e12)
    m1 = dpm(s, 2, form="static-correction")
    f = np.array([0.3 * m1.modes.frequencies_hz[0]])
    ex = exact_frequency_response(s, f, input="base-acceleration")
    plain = abs(m1.frequency_response(f, input="base-acceleration")[0] / ex[0] - 1)
    corr = abs(dpm(s, 2, form="static-correction", base_correction=True)
               .frequency_response(f, input="base-acceleration")[0] / ex[0] - 1)
    assert corr < plain / 1000
