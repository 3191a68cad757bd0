"""The exact fluid-loaded frequency response (theory 16.2) against an
independent collocation solution of the beam ODE with the same complex mass,
and its vacuum limit."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_bvp

from piezocantilever import presets
from piezocantilever.beam.fluid import Fluid, air, hydrodynamic_function, water
from piezocantilever.models import exact_frequency_response


def _sader_mass(sensor, omega):
    """m + (pi/4) rho b^2 conj(Gamma), written from Sader's eq. directly."""
    fl, b = sensor.fluid, sensor.cantilever.width
    re = fl.density * omega * b ** 2 / (4 * fl.viscosity)
    return sensor.mass_per_length + math.pi / 4 * fl.density * b ** 2 * np.conj(
        complex(hydrodynamic_function(re)))


def _collocation(sensor, omega, *, force, base, eta):
    """Tip deflection and slope difference of EI* W'''' = m* (omega^2 W - A),
    solved by scipy's collocation BVP solver on the real and imaginary parts,
    in x / L with W scaled by L^3 / EI*, so that EI* W''' is the scaled third derivative."""
    L, EI = sensor.cantilever.length, sensor.bending_stiffness * (1 + 1j * eta)
    mc = _sader_mass(sensor, omega)
    mt = sensor.cantilever.tip_mass
    lam4 = mc * omega ** 2 * L ** 4 / EI
    a_hat = mc * base * L  # the d'Alembert load in the same scale
    tip_hat = mt * omega ** 2 * L ** 3 / EI
    f_hat = force
    a_tip = mt * base

    def rhs(x, y):
        z = y[:4] + 1j * y[4:]
        dz = np.vstack([z[1], z[2], z[3], lam4 * z[0] - a_hat])
        return np.vstack([dz.real, dz.imag])

    def bc(ya, yb):
        za, zb = ya[:4] + 1j * ya[4:], yb[:4] + 1j * yb[4:]
        res = np.array([za[0], za[1], zb[2], zb[3] + tip_hat * zb[0] - a_tip + f_hat])
        return np.concatenate([res.real, res.imag])

    x = np.linspace(0, 1, 401)
    sol = solve_bvp(rhs, bc, x, np.zeros((8, x.size)), tol=1e-10, max_nodes=200000)
    assert sol.success
    z = lambda xi: sol.sol(xi)[:4] + 1j * sol.sol(xi)[4:]
    pr = sensor.piezoresistor
    tip = complex(z(1.0)[0]) * L ** 3 / EI
    slope = complex(z(pr.end / L)[1] - z(pr.start / L)[1]) * L ** 2 / EI
    return tip, slope


CASES = [("water", water(), 0.0, 0.0), ("air", air(), 0.0, 1 / 160),
         ("water, tip mass", water(), 0.5, 0.01),
         ("glycerol-like", Fluid(name="visc", density=1260.0, viscosity=1.0), 0.0, 0.0)]


@pytest.mark.parametrize("label, fluid, mu, eta", CASES, ids=[c[0] for c in CASES])
@pytest.mark.parametrize("ratio", [0.3, 0.9, 2.5, 6.0])
def test_fluid_frf_matches_collocation(label, fluid, mu, eta, ratio):
    s = presets.prc400()
    s = s.with_cantilever(tip_mass=mu * s.beam_mass).with_fluid(fluid)
    f1 = 30.09e3
    f = ratio * f1 / (3 if fluid.density > 100 else 1)
    omega = 2 * math.pi * f
    for channel, (force, base) in (("force", (1.0, 0.0)), ("base-acceleration", (0.0, 1.0))):
        tip_ref, slope_ref = _collocation(s, omega, force=force, base=base, eta=eta)
        tip = exact_frequency_response(s, [f], input=channel, output="tip-deflection",
                                       loss_factor=eta)[0]
        slope = exact_frequency_response(s, [f], input=channel, output="voltage",
                                         loss_factor=eta)[0]
        from piezocantilever.readout import voltage_per_slope
        slope = slope / float(voltage_per_slope(s))
        assert abs(tip / tip_ref - 1) < 1e-6, channel
        assert abs(slope / slope_ref - 1) < 1e-6, channel


@pytest.mark.parametrize("ratio", [0.4, 1.0, 3.0])
def test_other_lever_in_glycerol_water_matches_collocation(ratio):
    # a lever and liquid of no other test: 250 x 35 x 1.8 um, m_t = 0.2 m L, a 40 %
    # glycerol-water mix (about 1099 kg/m^3 and 3.7 mPa s at 20 C), eta = 1/250
    s = presets.prc400().with_cantilever(length=250e-6, width=35e-6, thickness=1.8e-6)
    s = s.with_piezoresistor(start=0.0, end=80e-6, offset=0.9e-6)
    s = s.with_cantilever(tip_mass=0.2 * s.beam_mass).with_fluid(
        Fluid(name="glycerol-water", density=1099.3, viscosity=3.72e-3))
    f = ratio * 9.4e3  # the first resonance in the mix is near 9.4 kHz
    from piezocantilever.readout import voltage_per_slope
    for channel, (force, base) in (("force", (1.0, 0.0)), ("base-acceleration", (0.0, 1.0))):
        tip_ref, slope_ref = _collocation(s, 2 * math.pi * f, force=force, base=base,
                                          eta=1 / 250)
        tip = exact_frequency_response(s, [f], input=channel, output="tip-deflection",
                                       loss_factor=1 / 250)[0]
        slope = exact_frequency_response(s, [f], input=channel, output="voltage",
                                         loss_factor=1 / 250)[0] / float(voltage_per_slope(s))
        assert abs(tip / tip_ref - 1) < 1e-6, channel
        assert abs(slope / slope_ref - 1) < 1e-6, channel


def test_zero_density_reduces_to_vacuum():
    s = presets.prc400()
    f = np.concatenate([[0.0], np.logspace(2, 6.5, 60)])
    thin = s.with_fluid(Fluid(name="thin", density=0.0, viscosity=1e-3))
    for channel in ("force", "base-acceleration"):
        for out in ("voltage", "tip-deflection"):
            a = exact_frequency_response(s, f, input=channel, output=out, loss_factor=0.01)
            b = exact_frequency_response(thin, f, input=channel, output=out, loss_factor=0.01)
            np.testing.assert_allclose(b, a, rtol=1e-12, atol=0)


def test_vanishing_density_converges_to_vacuum():
    # at a fixed kinematic viscosity (fixed Re) the load scales with the density;
    # at a fixed viscosity it would not (Stokes drag stays as rho -> 0)
    s = presets.prc400()
    f = np.logspace(3, 6, 30)
    a = exact_frequency_response(s, f, loss_factor=0.01)
    for rho in (1e-6, 1e-9):
        fl = Fluid(name="rare", density=rho, viscosity=1.5e-5 * rho)
        b = exact_frequency_response(s.with_fluid(fl), f, loss_factor=0.01)
        assert np.max(np.abs(b / a - 1)) < 1e4 * rho


def test_static_response_is_the_vacuum_one():
    s = presets.prc400()
    w = s.with_fluid(water())
    assert exact_frequency_response(w, [0.0])[0] == exact_frequency_response(s, [0.0])[0]
