"""The design sweep in a fluid (theory 16.3): each design's Sader resonance and
quality factor against the per-mode values of beam.fluid for the same Sensor,
one design against the exact fluid-loaded PDE's -90 degree crossing, and the
beam's share of the modal mass against quadrature and Rayleigh's limit."""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from piezocantilever import presets
from piezocantilever.beam.fluid import Fluid, air, fluid_modes, water
from piezocantilever.beam.modes import beam_mass_fraction, eigenvalues, mode_set
from piezocantilever.cli.main import main
from piezocantilever.design.sweep import evaluate, sweep
from piezocantilever.models import exact_frequency_response

BASE = presets.prc400().with_damping(200.0)

# designs that differ in what moves the fluid load: width, thickness, length,
# the beam's density, the tip mass (the beam's share of the modal mass)
DESIGNS = {
    "thickness": np.array([2.0e-6, 3.5e-6, 5.0e-6, 3.0e-6]),
    "width": np.array([50e-6, 30e-6, 80e-6, 45e-6]),
    "length": np.array([400e-6, 250e-6, 600e-6, 350e-6]),
    "tip_mass": np.array([0.0, 5e-12, 2e-10, 0.0]),
    "density": np.array([2330.0, 2330.0, 3100.0, 2000.0]),
}


def _sensor(base, d):
    p = {k: float(v[d]) for k, v in DESIGNS.items()}
    s = base.with_cantilever(length=p["length"], width=p["width"], thickness=p["thickness"],
                             tip_mass=p["tip_mass"]).with_material(density=p["density"])
    return s.with_piezoresistor(offset=p["thickness"] / 2)


FLUIDS = [water(), air(), Fluid(name="glycerol-water 60 %", density=1153.8,
                                viscosity=10.8e-3)]


@pytest.mark.parametrize("fluid", FLUIDS, ids=[f.name for f in FLUIDS])
def test_sweep_reports_sader_resonance_and_q_of_each_design(fluid):
    base = BASE.with_fluid(fluid)
    r = evaluate(base, DESIGNS, n_modes=3)
    assert r.fluid_frequencies_hz.shape == r.quality_factors.shape == (4, 3)
    for d in range(4):
        fm = fluid_modes(_sensor(base, d), 3)
        np.testing.assert_allclose(r.frequencies_hz[d], fm.frequency_hz, rtol=1e-12)
        np.testing.assert_allclose(r.fluid_frequencies_hz[d], fm.fluid_frequency_hz,
                                   rtol=1e-12)
        np.testing.assert_allclose(r.quality_factors[d], fm.quality_factor, rtol=1e-10)
        assert np.all(r.fluid_frequencies_hz[d] < r.frequencies_hz[d])
    assert r.quantity("fluid_f2_hz") is not None
    np.testing.assert_array_equal(r.quantity("quality_factor_3"), r.quality_factors[:, 2])


def test_sweep_resonance_is_the_exact_responses_minus_90_degree_crossing():
    # theory 16.3: the -90 degree crossing of the exact tip response lies at omega_R
    # within 0.5 %; design 1 (30 um wide, with a tip mass) in water
    base = BASE.with_fluid(water())
    r = evaluate(base, DESIGNS, n_modes=1)
    s = _sensor(base, 1)
    fr = float(r.fluid_frequencies_hz[1, 0])
    q = 1 / (2 * s.damping.zeta(1)[0])

    def real_part(f):
        return exact_frequency_response(s, [f], output="tip-deflection",
                                        loss_factor=1 / q)[0].real

    f90 = brentq(real_part, 0.8 * fr, 1.2 * fr, xtol=1e-9 * fr)
    assert abs(fr / f90 - 1) < 5e-3


def test_vacuum_sweep_has_no_fluid_columns_and_pieces_agree_in_fluid():
    r = evaluate(BASE, DESIGNS, n_modes=2)
    assert r.fluid_frequencies_hz is None and r.quality_factors is None
    assert not [n for n in r.quantity_names() if "fluid" in n or "quality" in n]
    base = BASE.with_fluid(water())
    vary = {"thickness": np.linspace(2e-6, 5e-6, 7), "tip_mass": [0.0, 1e-11, 1e-10]}
    whole = sweep(base, vary=vary, n_modes=2)
    pieces = sweep(base, vary=vary, n_modes=2, chunk_size=4)
    np.testing.assert_array_equal(whole.fluid_frequencies_hz, pieces.fluid_frequencies_hz)
    np.testing.assert_array_equal(whole.quality_factors, pieces.quality_factors)
    assert whole.grid("fluid_f1_hz").shape == (7, 3)


@pytest.mark.parametrize("mu", [0.0, 0.3, 2.0, 50.0, 5e3])
def test_beam_mass_fraction_is_the_beam_integral_of_the_mode_squared(mu):
    s = presets.prc400()
    s = s.with_cantilever(tip_mass=mu * s.beam_mass)
    ms = mode_set(s, 4)
    L = s.cantilever.length
    x, w = np.polynomial.legendre.leggauss(300)
    x, w = 0.5 * L * (x + 1), 0.5 * L * w
    quad = s.mass_per_length * (ms.shape(x) ** 2 @ w)
    got = beam_mass_fraction(eigenvalues(4, [mu]), np.array([mu]))[0]
    np.testing.assert_allclose(got, quad, rtol=1e-9)


def test_beam_mass_fraction_has_rayleighs_limit():
    # mu -> inf: mode 1 is the static tip-load shape, whose beam mass is 33/140 of
    # m L in units of the tip's (Rayleigh's effective mass), so mu f_1 -> 33/140
    mu = np.array([1e2, 1e4, 1e6])
    f = beam_mass_fraction(eigenvalues(2, mu), mu)[:, 0]
    np.testing.assert_allclose(mu * f, 33 / 140, rtol=2 / mu[0])
    assert beam_mass_fraction(eigenvalues(3, [0.0]), np.array([0.0])) == pytest.approx(1.0)


def test_cli_sweep_in_fluid_writes_fluid_columns(tmp_path, capsys):
    import json

    import pandas as pd
    out = tmp_path / "s.csv"
    assert main(["sweep", "--preset", "prc400", "--fluid", "water", "--vary",
                 "thickness=2um:5um:3", "--frequencies", "2", "--out", str(out),
                 "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    df = pd.read_csv(out)
    assert {"f1_hz", "fluid_f1_hz", "fluid_f2_hz", "quality_factor_1",
            "quality_factor_2"} <= set(df.columns)
    s = presets.prc400().with_fluid(water()).with_cantilever(thickness=5e-6).with_piezoresistor(
        offset=2.5e-6)
    fm = fluid_modes(s, 2)
    assert df["fluid_f1_hz"].iloc[-1] == pytest.approx(fm.fluid_frequency_hz[0], rel=1e-12)
    assert df["quality_factor_2"].iloc[-1] == pytest.approx(fm.quality_factor[1], rel=1e-10)
    assert summary["fluid_f1_hz"]["max"] == pytest.approx(df["fluid_f1_hz"].max(), rel=1e-15)
    assert summary["config"]["fluid"]["name"] == "water"
    assert math.isfinite(summary["quality_factor_1"]["min"])
