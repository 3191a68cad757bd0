"""Fluid-loaded state-space models (theory 16.4) against the exact
fluid-loaded PDE response (theory 16.2)."""

import numpy as np
import pytest

from piezocantilever import presets
from piezocantilever.beam.fluid import Fluid, air, fluid_modes, hydrodynamic_function, water
from piezocantilever.beam.fluid import reynolds_number
from piezocantilever.models import dpm, exact_frequency_response, lpm
from piezocantilever.models.fluid_loading import fit_hydrodynamic_function


def _levers():
    s = presets.prc400()
    other = s.with_cantilever(length=300e-6, width=40e-6, thickness=2.5e-6).with_damping(300.0)
    return [("prc400 water", s.with_fluid(water())), ("prc400 air", s.with_fluid(air())),
            ("other lever, viscous liquid", other.with_fluid(
                Fluid(name="liquid", density=1050.0, viscosity=1.5e-3))),
            ("other lever, air at 350 K", other.with_fluid(air(350.0)))]


LEVERS = _levers()


def _band(sensor):
    fr = fluid_modes(sensor, 1).fluid_frequency_hz[0]
    return np.geomspace(0.2 * fr, 2 * fr, 120)


@pytest.mark.parametrize("label, sensor", LEVERS, ids=[x[0] for x in LEVERS])
@pytest.mark.parametrize("form", ["classical", "static-correction"])
def test_dpm8_in_fluid_matches_exact_pde(label, sensor, form):
    f = _band(sensor)
    q = 1 / (2 * sensor.damping.zeta(1)[0])  # intrinsic Q, a loss factor 1/Q in the PDE
    model = dpm(sensor, 8, form=form)
    for out in ("voltage", "tip-deflection"):
        exact = exact_frequency_response(sensor, f, output=out, loss_factor=1 / q)
        ratio = model.frequency_response(f, output=out) / exact
        assert np.max(np.abs(np.abs(ratio) - 1)) < 0.02, out
        assert np.max(np.abs(np.degrees(np.angle(ratio)))) < 2.0, out


def test_water_lever_has_low_q():
    assert fluid_modes(LEVERS[0][1], 1).quality_factor[0] < 5


@pytest.mark.parametrize("label, sensor", LEVERS[:3], ids=[x[0] for x in LEVERS[:3]])
def test_base_acceleration_channel_in_fluid(label, sensor):
    f = _band(sensor)
    q = 1 / (2 * sensor.damping.zeta(1)[0])
    exact = exact_frequency_response(sensor, f, input="base-acceleration",
                                     output="tip-deflection", loss_factor=1 / q)
    g = dpm(sensor, 8, form="static-correction", base_correction=True, fluid_method="rational"
            ).frequency_response(f, input="base-acceleration", output="tip-deflection")
    assert np.max(np.abs(g / exact - 1)) < 0.03


def test_frozen_route_in_air_and_its_miss_in_water():
    s_air, s_water = LEVERS[1][1], LEVERS[0][1]
    f = _band(s_air)
    exact = exact_frequency_response(s_air, f, loss_factor=1 / 160)
    g = dpm(s_air, 8, form="static-correction", fluid_method="frozen").frequency_response(f)
    assert np.max(np.abs(g / exact - 1)) < 5e-3
    f = _band(s_water)
    exact = exact_frequency_response(s_water, f, loss_factor=1 / 160)
    g = dpm(s_water, 8, form="static-correction", fluid_method="frozen").frequency_response(f)
    assert np.max(np.abs(np.abs(g / exact) - 1)) > 0.03  # why liquids take the rational fit


def test_rational_fit_is_passive_and_accurate():
    fl = water()
    w = 2 * np.pi * 1e4
    fit = fit_hydrodynamic_function(fl, 50e-6, w / 5, w * 5)
    assert np.all(fit.poles > 0) and np.all(fit.residues >= 0) and fit.infinity >= 0
    ww = np.geomspace(w / 5, w * 5, 50)
    g = np.conj(hydrodynamic_function(reynolds_number(fl, 50e-6, ww)))
    assert np.max(np.abs(fit(ww) / g - 1)) < 3e-3
    # passive everywhere: the loss part -Im stays >= 0 far outside the band too
    assert np.all(-fit(np.geomspace(1.0, 1e9, 200)).imag >= 0)


@pytest.mark.parametrize("label, sensor", LEVERS, ids=[x[0] for x in LEVERS])
def test_fluid_models_are_stable_and_statically_exact(label, sensor):
    for m in (dpm(sensor, 6, form="static-correction"), lpm(sensor)):
        assert np.all(np.linalg.eigvals(m.realization.A).real < 0)
    vac = dpm(presets.prc400().with_cantilever(**{k: getattr(sensor.cantilever, k) for k in (
        "length", "width", "thickness")}), 6, form="static-correction")
    fl = dpm(sensor, 6, form="static-correction")
    assert fl.sensitivity() == pytest.approx(vac.sensitivity(), rel=1e-12)


def test_lpm_in_fluid_resonates_at_sader_frequency():
    s = LEVERS[0][1]
    fm = fluid_modes(s, 1)
    m = lpm(s)
    wn = np.sqrt(-m.realization.A[1, 0])
    assert wn / (2 * np.pi) == pytest.approx(fm.fluid_frequency_hz[0], rel=1e-12)
    assert -m.realization.A[1, 1] / wn == pytest.approx(1 / fm.quality_factor[0], rel=1e-12)


# -- the fluid couples the modes through a tip mass (theory 16.4) ------------------------
HEAVY_TIP = presets.prc400().with_cantilever(tip_mass=2 * presets.prc400().beam_mass)


def _modal_frf(mc, loading, f):
    """Tip force -> tip deflection of the plant of fluid_modal_matrices, with the residual."""
    from piezocantilever.models.fluid_loading import fluid_modal_matrices
    A, B = fluid_modal_matrices(mc, loading)
    C = np.concatenate([mc.tip, np.zeros(A.shape[0] - mc.n_modes)])
    eye = np.eye(A.shape[0])
    return np.array([C @ np.linalg.solve(2j * np.pi * x * eye - A, B[:, 1]) for x in f]) \
        + mc.force_residual[1]


def test_fluid_mass_matrix_is_the_beam_integral_of_the_mode_products():
    # C_ij = (pi/4) rho_f b^2 int_0^L phi_i phi_j dx by quadrature of the mode shapes
    from piezocantilever.models.cantilever import modal_coefficients
    from piezocantilever.models.fluid_loading import fluid_mass_matrix
    s = HEAVY_TIP.with_fluid(water())
    mc = modal_coefficients(s, 5)
    x, w = np.polynomial.legendre.leggauss(200)
    L = s.cantilever.length
    x, w = 0.5 * L * (x + 1), 0.5 * L * w
    phi = mc.modes.shape(x)
    scale = 0.25 * np.pi * s.fluid.density * s.cantilever.width ** 2
    C, d = fluid_mass_matrix(mc)
    np.testing.assert_allclose(C, scale * (phi * w) @ phi.T, atol=1e-12 * np.abs(C).max())
    np.testing.assert_allclose(d, scale * phi @ w, rtol=1e-10)
    assert abs(C[0, 1]) > 0.3 * C[0, 0]  # a heavy tip mass: far from diagonal


@pytest.mark.parametrize("form", ["classical", "static-correction"])
def test_heavy_tip_mass_in_water_needs_the_coupling(form):
    # mu = 2 in water: the coupled DPM-8 holds 2 % / 2 degrees from 0.2 to 10 times the
    # first resonance; the same model with C cut to its diagonal misses by far more
    import dataclasses

    from piezocantilever.models.fluid_loading import fluid_loading
    s = HEAVY_TIP.with_fluid(water())
    fr = fluid_modes(s, 1).fluid_frequency_hz[0]
    f = np.geomspace(0.2 * fr, 10 * fr, 200)
    q = 1 / (2 * s.damping.zeta(1)[0])
    exact = exact_frequency_response(s, f, output="tip-deflection", loss_factor=1 / q)
    model = dpm(s, 8, form=form, fluid_method="rational")
    assert np.all(np.linalg.eigvals(model.realization.A).real < 0)
    ratio = model.frequency_response(f, output="tip-deflection") / exact
    assert np.max(np.abs(np.abs(ratio) - 1)) < 0.02
    assert np.max(np.abs(np.degrees(np.angle(ratio)))) < 2.0
    mc, loading = model.coefficients, fluid_loading(model.coefficients, method="rational")
    # one state per pole of each mode's fit, as without coupling (about 7 a mode)
    assert model.realization.n_states == 16 + loading.n_extra_states <= 16 + 8 * 8
    diagonal = dataclasses.replace(loading, mass_matrix=np.diag(np.diag(loading.mass_matrix)))
    uncoupled = _modal_frf(mc, diagonal, f) / exact
    assert np.max(np.abs(np.abs(uncoupled) - 1)) > 0.3
    # the frozen variant and the exact-Gamma frequency-domain DPM carry the full matrix too
    frozen = dpm(s, 8, form=form, fluid_method="frozen").frequency_response(
        f, output="tip-deflection") / exact
    frozen_diag = _modal_frf(mc, dataclasses.replace(
        fluid_loading(mc, method="frozen"), mass_matrix=diagonal.mass_matrix), f) / exact
    assert np.max(np.abs(frozen - 1)) < 0.5 * np.max(np.abs(frozen_diag - 1))
    assert np.max(np.abs(mc.transfer(f, output="tip-deflection") / exact - 1)) < 0.02


def test_heavy_tip_mass_thermal_noise_in_water_follows_the_exact_fdt():
    from piezocantilever.readout.noise import thermomechanical_psd, thermomechanical_tip_psd
    s = HEAVY_TIP.with_fluid(water()).with_damping(1e7)
    fr = fluid_modes(s, 1).fluid_frequency_hz[0]
    f = np.geomspace(0.2 * fr, 10 * fr, 100)
    exact = thermomechanical_tip_psd(s, f, loss_factor=1e-7)
    modal = thermomechanical_psd(s, f, n_modes=8, output="tip-deflection")
    np.testing.assert_allclose(modal, exact, rtol=2e-2)
