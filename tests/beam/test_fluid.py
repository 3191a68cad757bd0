"""The medium: named fluids against handbook values, Sader's hydrodynamic
function against published tables and its asymptotic limits (theory 16)."""

import math

import numpy as np
import pytest
import scipy.special

from piezocantilever.beam.fluid import (Fluid, air, circular_hydrodynamic_function,
                                        hydrodynamic_function, named_fluid,
                                        rectangular_correction, reynolds_number, water)
from piezocantilever.errors import ParameterError

# Brumley, Willcox and Sader, "Oscillation of cylinders of rectangular cross
# section immersed in fluid", Phys. Fluids 22, 052001 (2010), Table I, the
# thin-blade column (thickness/width = 0), with its erratum: log10(Re), Re[Gamma],
# Im[Gamma], printed to six significant figures. Sader's rational fit (1998,
# eq. 21) is stated to hold to about 0.1 %, which is the tolerance below.
BRUMLEY_2010 = [
    (-3.0, 212.184, 1018.72), (-2.5, 91.6984, 374.276), (-2.0, 41.6417, 140.659),
    (-1.5, 20.1196, 54.4049), (-1.0, 10.4849, 21.8269), (-0.5, 5.96655, 9.16870),
    (0.0, 3.73387, 4.07467), (0.5, 2.56548, 1.93366), (1.0, 1.91834, 0.981710),
    (1.5, 1.54554, 0.527773), (2.0, 1.32633, 0.296143), (2.5, 1.19577, 0.171115),
    (3.0, 1.11746, 0.100688),
]


@pytest.mark.parametrize("log_re, real, imag", BRUMLEY_2010)
def test_gamma_matches_brumley_table(log_re, real, imag):
    g = complex(hydrodynamic_function(10.0 ** log_re))
    assert g.real == pytest.approx(real, rel=1e-3)
    assert g.imag == pytest.approx(imag, rel=1e-3)


def test_circular_large_re_boundary_layer_limit():
    # K_1/K_0 -> 1 + 1/(2z): Gamma_circ -> 1 + 2 sqrt(2) (1 + i) / sqrt(Re) + O(1/Re)
    for re in (1e6, 1e8, 1e10):
        g = complex(circular_hydrodynamic_function(re))
        expected = 1 + 2 * math.sqrt(2) * (1 + 1j) / math.sqrt(re)
        assert abs(g - expected) < 5.0 / re


def test_rectangular_large_re_inviscid_limit():
    # the inviscid added mass of a thin plate equals that of the circumscribed
    # cylinder: Re[Gamma] -> Re[Omega] -> 1 and the loss vanishes
    re = np.array([1e4, 1e6, 1e8])
    g = hydrodynamic_function(re)
    omega = rectangular_correction(re)
    assert np.all(np.abs(g.real / omega.real - 1) < 3 / np.sqrt(re))
    assert np.all(np.abs(omega - 1) < 2 / np.sqrt(re))
    assert np.all(g.imag < 4 / np.sqrt(re))


def test_circular_small_re_stokes_limit():
    # K_1(z) -> 1/z, K_0(z) -> -ln(z/2) - gamma_E: Gamma_circ -> 4 i / (Re K_0)
    for re in (1e-6, 1e-8):
        z = -1j * np.sqrt(1j * re)
        k0 = -np.log(z / 2) - np.euler_gamma
        expected = 1 + 4j / (re * k0)
        g = complex(circular_hydrodynamic_function(re))
        assert abs(g / expected - 1) < 10 * re * abs(np.log(re))


def test_kve_form_equals_plain_bessel_where_both_fit():
    re = np.logspace(-3, 2, 11)
    z = -1j * np.sqrt(1j * re)
    plain = 1 + 4j * scipy.special.kv(1, z) / (np.sqrt(1j * re) * scipy.special.kv(0, z))
    np.testing.assert_allclose(circular_hydrodynamic_function(re), plain, rtol=1e-12)


def test_named_fluids_against_handbook_values():
    # IAPWS / NIST values at 25 C: 997.05 kg/m^3, 0.8900 mPa s; at 20 C: 998.21, 1.0016
    w25, w20 = water(298.15), water(293.15)
    assert w25.density == pytest.approx(997.05, abs=0.02)
    assert w20.density == pytest.approx(998.21, abs=0.02)
    assert w25.viscosity == pytest.approx(0.8900e-3, rel=5e-3)
    assert w20.viscosity == pytest.approx(1.0016e-3, rel=5e-3)
    # dry air at 20 C, 1 atm: 1.204 kg/m^3, 18.13 uPa s (White, Viscous Fluid Flow)
    a = air(293.15)
    assert a.density == pytest.approx(1.204, rel=1e-3)
    assert a.viscosity == pytest.approx(1.813e-5, rel=5e-3)
    assert named_fluid("vacuum").is_vacuum


def test_reynolds_number_definition():
    f = Fluid(name="x", density=1000.0, viscosity=1e-3)
    assert float(reynolds_number(f, 50e-6, 1e5)) == pytest.approx(1000 * 1e5 * 2.5e-9 / 4e-3)


@pytest.mark.parametrize("kwargs, match", [
    (dict(density=-1.0, viscosity=1e-3), "density"),
    (dict(density=1000.0, viscosity=0.0), "viscosity"),
    (dict(density=1000.0, viscosity=1e-3, heat_transfer_coefficient=math.nan), "heat_transfer"),
    (dict(name="", density=0.0), "name"),
])
def test_fluid_refuses_bad_values(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        Fluid(**kwargs)


@pytest.mark.parametrize("name, temperature", [("glycerol", 300.0), ("water", 400.0),
                                               ("air", 20.0)])
def test_named_fluid_refuses(name, temperature):
    with pytest.raises(ParameterError):
        named_fluid(name, temperature=temperature)
