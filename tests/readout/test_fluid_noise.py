"""Thermomechanical noise in a fluid (theory 16.5): the fluctuation-dissipation
PSD -(4 k_B T / omega) Im H of the exact response obeys equipartition, and the
modal budget with the exact Gamma agrees with it."""

import numpy as np
import pytest
from scipy.integrate import trapezoid

from piezocantilever import presets
from piezocantilever.beam.fluid import Fluid, air, fluid_modes, water
from piezocantilever.beam.modes import max_frequency_hz
from piezocantilever.readout.noise import (BOLTZMANN, thermomechanical_psd,
                                           thermomechanical_tip_psd)

T = 300.0


@pytest.mark.parametrize("fluid", [water(), air(), Fluid(name="oil", density=900.0,
                                                          viscosity=5e-3)],
                         ids=["water", "air", "oil"])
def test_equipartition_of_the_exact_fluid_psd(fluid):
    # Kramers-Kronig: int_0^inf -(4 k T / omega) Im H df = k T H(0) = k T / k, for a
    # causal, passive H (the fluid loss; no hysteretic loss, which is not causal)
    s = presets.prc400().with_fluid(fluid)
    f = np.geomspace(1.0, 0.5 * max_frequency_hz(s), 40000)
    psd = thermomechanical_tip_psd(s, f, temperature=T)
    assert np.all(psd > 0)
    variance = trapezoid(psd, f)
    assert variance == pytest.approx(BOLTZMANN * T / s.stiffness, rel=1e-2)


def test_modal_budget_agrees_with_exact_fdt():
    s = presets.prc400().with_fluid(water()).with_damping(1e7)
    fr = fluid_modes(s, 1).fluid_frequency_hz[0]
    f = np.geomspace(0.2 * fr, 3 * fr, 100)
    exact = thermomechanical_tip_psd(s, f, temperature=T, loss_factor=1e-7)
    modal = thermomechanical_psd(s, f, temperature=T, n_modes=8, output="tip-deflection")
    np.testing.assert_allclose(modal, exact, rtol=1e-2)


def test_fluid_lowers_and_broadens_the_thermal_peak():
    s = presets.prc400()
    f = np.geomspace(1e3, 60e3, 400)
    vac = thermomechanical_psd(s, f, temperature=T, output="voltage")
    wet = thermomechanical_psd(s.with_fluid(water()), f, temperature=T, output="voltage")
    assert f[np.argmax(wet)] < 0.5 * f[np.argmax(vac)]
    assert wet.max() < vac.max()
