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
