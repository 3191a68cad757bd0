"""Issue 24's acceptance on levers and liquids no other test uses (theory 16):
glycerol-water mixtures given by their density and viscosity (about 1099 kg/m^3,
3.7 mPa s at 40 % and 1154 kg/m^3, 10.8 mPa s at 60 % glycerol by mass, 20 C),
short and long levers, tip masses; checked against the exact fluid PDE."""

import math
import warnings

import numpy as np
import pytest
from scipy.optimize import brentq, minimize_scalar

from piezocantilever import presets
from piezocantilever.beam.fluid import Fluid, air, fluid_modes, water
from piezocantilever.estimation.kalman import KalmanEstimator
from piezocantilever.models import dpm, exact_frequency_response

G40 = Fluid(name="glycerol-water 40 %", density=1099.3, viscosity=3.72e-3)
G60 = Fluid(name="glycerol-water 60 %", density=1153.8, viscosity=10.8e-3)
_P = presets.prc400()
SHORT = _P.with_cantilever(length=250e-6, width=35e-6, thickness=1.8e-6).with_piezoresistor(
    start=0.0, end=80e-6, offset=0.9e-6).with_damping(250.0)
LONG = _P.with_cantilever(length=500e-6, width=100e-6, thickness=7e-6).with_piezoresistor(
    start=10e-6, end=150e-6, offset=3.5e-6).with_damping(400.0)
TINY = _P.with_cantilever(length=150e-6, width=20e-6, thickness=1e-6).with_piezoresistor(
    start=0.0, end=40e-6, offset=0.5e-6).with_damping(90.0)
MID = _P.with_cantilever(length=300e-6, width=60e-6, thickness=3e-6).with_damping(150.0)

CASES = {
    "short, m_t = 0.2 m L, 40 % glycerol": SHORT.with_cantilever(
        tip_mass=0.2 * SHORT.beam_mass).with_fluid(G40),
    "long, 40 % glycerol": LONG.with_fluid(G40),
    "long, 60 % glycerol": LONG.with_fluid(G60),
    "tiny, air at 320 K": TINY.with_fluid(air(320.0)),
    "mid, m_t = 3 m L, water at 305 K": MID.with_cantilever(
        tip_mass=3 * MID.beam_mass).with_fluid(water(305.0)),
}
IDS = list(CASES)


def _eta(sensor):
    return 1 / (2 * sensor.damping.zeta(1)[0])


@pytest.mark.parametrize("label", IDS)
def test_dpm8_within_2_percent_and_2_degrees_of_the_exact_pde(label):
    s = CASES[label]
    fr = fluid_modes(s, 1).fluid_frequency_hz[0]
    f = np.geomspace(0.2 * fr, 2 * fr, 100)
    for form in ("classical", "static-correction"):
        m = dpm(s, 8, form=form)
        assert np.all(np.linalg.eigvals(m.realization.A).real < 0)
        for out in ("voltage", "tip-deflection"):
            r = m.frequency_response(f, output=out) / exact_frequency_response(
                s, f, output=out, loss_factor=1 / _eta(s))
            assert np.max(np.abs(np.abs(r) - 1)) < 0.02, (form, out)
            assert np.max(np.abs(np.degrees(np.angle(r)))) < 2.0, (form, out)


@pytest.mark.parametrize("label", [k for k in IDS if "60 %" not in k and "short" not in k])
def test_reported_resonance_and_q_against_the_exact_response(label):
    # Q > 3 on these: the -90 degree crossing within 0.5 %, the half-power Q within 1/Q
    s = CASES[label]
    fm = fluid_modes(s, 3)
    fr, q = float(fm.fluid_frequency_hz[0]), float(fm.quality_factor[0])
    assert q > 3

    def h(f):
        return exact_frequency_response(s, [f], output="tip-deflection",
                                        loss_factor=1 / fm.intrinsic_quality_factor[0])[0]

    f90 = brentq(lambda f: h(f).real, 0.8 * fr, 1.2 * fr, xtol=1e-10 * fr)
    fp = minimize_scalar(lambda f: -abs(h(f)), bounds=(0.5 * fr, 1.5 * fr), method="bounded",
                         options=dict(xatol=1e-10 * fr)).x
    half = abs(h(fp)) ** 2 / 2
    f1 = brentq(lambda f: abs(h(f)) ** 2 - half, 0.3 * fp, fp)
    f2 = brentq(lambda f: abs(h(f)) ** 2 - half, fp, 2.5 * fp)
    assert abs(fr / f90 - 1) < 5e-3
    assert abs(fp / (f2 - f1) / q - 1) < 1 / q


@pytest.mark.parametrize("base_input", ["acceleration", "position"])
def test_kalman_in_glycerol_with_a_tip_mass_recovers_a_step(base_input):
    # designed in the liquid: the step's level to 0.5 %; designed for vacuum: off
    wet = CASES[IDS[0]]
    dry = wet.with_fluid(Fluid())
    dt, step = 1e-6, 10e-9
    t = np.arange(0, 1.2e-3, dt)
    f = step * (t >= 0.2e-3)
    v = dpm(wet, 10, form="static-correction").simulate(t, force=f)["voltage"]
    window = (t > 0.5e-3) & (t < 0.8e-3)
    out = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for key, design in (("wet", wet), ("dry", dry)):
            est = KalmanEstimator(design, dt=dt, n_modes=4, base_input=base_input,
                                  bandwidth_hz=20e3)
            fh = est.estimate(t=t, voltage=v, base=np.zeros_like(t)).force
            out[key] = np.max(np.abs(fh[window] - f[window])) / step
    assert out["wet"] < 5e-3
    assert out["dry"] > 5e-3


def test_sweep_in_60_percent_glycerol_matches_the_modes_of_each_design():
    from piezocantilever.design.sweep import sweep
    base = LONG.with_fluid(G60)
    r = sweep(base, vary={"thickness": [5e-6, 7e-6], "width": [60e-6, 100e-6]}, n_modes=2)
    for d in range(4):
        h, b = r.parameters["thickness"][d], r.parameters["width"][d]
        fm = fluid_modes(base.with_piezoresistor(offset=h / 2).with_cantilever(
            thickness=h, width=b), 2)
        np.testing.assert_allclose(r.fluid_frequencies_hz[d], fm.fluid_frequency_hz, rtol=1e-12)
        np.testing.assert_allclose(r.quality_factors[d], fm.quality_factor, rtol=1e-10)
    assert math.isfinite(r.quality_factors.min()) and r.quality_factors.min() < 3


def test_thermal_noise_of_the_short_lever_in_glycerol_obeys_equipartition():
    # theory 16.5: int_0^inf -(4 k T / omega) Im H df = k T / k for the causal fluid loss
    from scipy.integrate import trapezoid

    from piezocantilever.beam.modes import max_frequency_hz
    from piezocantilever.readout.noise import BOLTZMANN, thermomechanical_tip_psd
    s = CASES[IDS[0]]
    f = np.geomspace(1.0, 0.5 * max_frequency_hz(s), 40000)
    psd = thermomechanical_tip_psd(s, f, temperature=300.0)
    assert np.all(psd > 0)
    assert trapezoid(psd, f) == pytest.approx(BOLTZMANN * 300.0 / s.stiffness, rel=1e-2)
