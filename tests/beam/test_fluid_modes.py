"""Resonances in a fluid (theory 16.3): Sader's omega_R and Q against the
exact fluid-loaded response's -90 degree crossing and half-power bandwidth."""

import math

import numpy as np
import pytest
import scipy.optimize as so

from piezocantilever import presets
from piezocantilever.beam.fluid import (Fluid, air, fluid_modes, hydrodynamic_function,
                                        reynolds_number, water)
from piezocantilever.beam.modes import mode_set
from piezocantilever.models import exact_frequency_response


def _exact_resonance(sensor, f_guess, eta):
    """-90 degree crossing, peak and half-power Q of the exact tip response."""
    def h(f):
        return exact_frequency_response(sensor, [f], output="tip-deflection", loss_factor=eta)[0]

    f90 = so.brentq(lambda f: h(f).real, 0.8 * f_guess, 1.2 * f_guess, xtol=1e-10 * f_guess)
    fp = so.minimize_scalar(lambda f: -abs(h(f)), bounds=(0.5 * f_guess, 1.5 * f_guess),
                            method="bounded", options=dict(xatol=1e-10 * f_guess)).x
    half = abs(h(fp)) ** 2 / 2
    f1 = so.brentq(lambda f: abs(h(f)) ** 2 - half, 0.3 * fp, fp)
    f2 = so.brentq(lambda f: abs(h(f)) ** 2 - half, fp, 2.5 * fp)
    return f90, fp / (f2 - f1)


def _levers():
    s = presets.prc400()
    return [
        ("prc400 air", s.with_fluid(air())),
        ("prc400 water", s.with_fluid(water())),
        ("prc400 water, tip mass", s.with_fluid(water()).with_cantilever(
            tip_mass=0.5 * s.beam_mass)),
        ("long thick lever in ethanol-like liquid", s.with_cantilever(
            length=600e-6, width=80e-6, thickness=6e-6).with_fluid(
            Fluid(name="ethanol-like", density=789.0, viscosity=1.1e-3)).with_damping(400.0)),
        ("short lever in water at 310 K", s.with_cantilever(length=200e-6, width=30e-6,
                                                             thickness=2e-6).with_fluid(
            water(310.0)).with_damping(80.0)),
    ]


LEVERS = _levers()


@pytest.mark.parametrize("label, sensor", LEVERS, ids=[x[0] for x in LEVERS])
def test_sader_resonance_and_q_against_exact_response(label, sensor):
    fm = fluid_modes(sensor, 3)
    q = float(fm.quality_factor[0])
    assert q > 3
    f90, q_hp = _exact_resonance(sensor, fm.fluid_frequency_hz[0],
                                 1 / fm.intrinsic_quality_factor[0])
    assert abs(fm.fluid_frequency_hz[0] / f90 - 1) < 5e-3
    # theory 16.3: Q_hp / Q = 1 + delta + O(1/Q^2), delta = omega Gamma_r' / (2 (1/c + Gamma_r))
    c, w = fm.added_mass_coefficient[0], 2 * math.pi * fm.fluid_frequency_hz[0]
    b = sensor.cantilever.width

    def gr(x):
        return float(hydrodynamic_function(reynolds_number(sensor.fluid, b, x)).real)

    delta = (gr(w * (1 + 1e-5)) - gr(w * (1 - 1e-5))) / 2e-5 / (2 * (1 / c + fm.gamma[0].real))
    assert abs(q_hp / q - 1) < 1 / q
    assert abs(q_hp / q - 1 - delta) < 1 / q ** 2


def test_massless_tip_coefficient_is_sader_ratio():
    s = presets.prc400().with_fluid(water())
    fm = fluid_modes(s, 4)
    ratio = math.pi * s.fluid.density * s.cantilever.width / (
        4 * s.material.density * s.cantilever.thickness)
    np.testing.assert_allclose(fm.added_mass_coefficient, ratio, rtol=1e-12)
    # omega_R solves Sader's equation
    om = 2 * np.pi * fm.fluid_frequency_hz
    g = hydrodynamic_function(reynolds_number(s.fluid, s.cantilever.width, om))
    np.testing.assert_allclose(om, mode_set(s, 4).omega / np.sqrt(1 + ratio * g.real),
                               rtol=1e-12)


def test_vacuum_modes_are_the_vacuum_ones():
    s = presets.prc400()
    fm = fluid_modes(s, 3)
    np.testing.assert_array_equal(fm.fluid_frequency_hz, mode_set(s, 3).frequencies_hz)
    np.testing.assert_allclose(fm.quality_factor, 160.0)
