"""Self-heating fin (theory 16.6) against the fin equation's piecewise closed
form, solved here by matching the three segments, and the heat balance."""

import math

import numpy as np
import pytest

from piezocantilever import presets
from piezocantilever.beam.fluid import Fluid, air, water
from piezocantilever.readout.thermal import fin_temperature, self_heating


def _piecewise(sensor, x):
    """theta on [0, L1], [L1, L2], [L2, L] as A cosh(mx) + B sinh(mx) (+ q/(h P) on
    the resistor), six constants from theta(0) = 0, theta'(L) = 0 and continuity of
    theta and theta' at L1 and L2 (m = 0: A + B x, with -q x^2 / (2 k A) on the resistor)."""
    c, pr, br, mat = sensor.cantilever, sensor.piezoresistor, sensor.bridge, sensor.material
    L, L1, L2 = c.length, pr.start, pr.end
    kA = mat.thermal_conductivity * c.width * c.thickness
    hP = sensor.fluid.heat_transfer_coefficient * 2 * (c.width + c.thickness)
    q = br.active_arms * br.bias ** 2 / (4 * pr.resistance * (L2 - L1))
    m = math.sqrt(hP / kA)
    if m == 0:
        f = lambda y: np.array([1.0, y]); df = lambda y: np.array([0.0, 1.0])
        part = lambda y: -q * y ** 2 / (2 * kA); dpart = lambda y: -q * y / kA
    else:
        f = lambda y: np.array([np.cosh(m * y), np.sinh(m * y)])
        df = lambda y: m * np.array([np.sinh(m * y), np.cosh(m * y)])
        part = lambda y: q / hP; dpart = lambda y: 0.0
    M, r = np.zeros((6, 6)), np.zeros(6)
    M[0, 0:2] = f(0.0)
    M[1, 4:6] = df(L)
    for row, (y, left, right, sign) in enumerate(((L1, 0, 2, 1), (L2, 2, 4, -1))):
        M[2 + 2 * row, left:left + 2], M[2 + 2 * row, right:right + 2] = f(y), -f(y)
        M[3 + 2 * row, left:left + 2], M[3 + 2 * row, right:right + 2] = df(y), -df(y)
        r[2 + 2 * row] = sign * part(y)
        r[3 + 2 * row] = sign * dpart(y)
    k = np.linalg.solve(M, r)
    out = []
    for y in x:
        seg = 0 if y < L1 else (1 if y <= L2 else 2)
        out.append(f(y) @ k[2 * seg:2 * seg + 2] + (part(y) if seg == 1 else 0.0))
    return np.array(out)


def _sensors():
    s = presets.prc400()
    mid = s.with_piezoresistor(start=100e-6, end=250e-6)
    return [("vacuum", s), ("air", s.with_fluid(air())), ("water", s.with_fluid(water())),
            ("water, mid resistor", mid.with_fluid(water())), ("vacuum, mid resistor", mid),
            ("custom h", s.with_fluid(Fluid(name="gas", density=1.0, viscosity=2e-5,
                                            heat_transfer_coefficient=500.0))),
            # a lever and liquid of no other test: 250 x 35 x 1.8 um, a glycerol-water mix
            ("short lever, glycerol-water", s.with_cantilever(
                length=250e-6, width=35e-6, thickness=1.8e-6).with_piezoresistor(
                start=5e-6, end=80e-6, offset=0.9e-6).with_fluid(Fluid(
                    name="glycerol-water", density=1099.3, viscosity=3.72e-3,
                    heat_transfer_coefficient=2e4)))]


SENSORS = _sensors()


@pytest.mark.parametrize("label, sensor", SENSORS, ids=[x[0] for x in SENSORS])
def test_fin_matches_piecewise_closed_form(label, sensor):
    x = np.linspace(0, sensor.cantilever.length, 57)
    ref = _piecewise(sensor, x)
    np.testing.assert_allclose(fin_temperature(sensor, x), ref, rtol=1e-8,
                               atol=1e-8 * np.max(np.abs(ref)))


@pytest.mark.parametrize("label, sensor", SENSORS, ids=[x[0] for x in SENSORS])
def test_heat_balance(label, sensor):
    # all the resistor's heat leaves through the base and the surface
    c = sensor.cantilever
    kA = sensor.material.thermal_conductivity * c.width * c.thickness
    hP = sensor.fluid.heat_transfer_coefficient * 2 * (c.width + c.thickness)
    dx = 1e-9 * c.length
    base = kA * fin_temperature(sensor, [dx])[0] / dx
    g, w = np.polynomial.legendre.leggauss(80)
    xs = (g + 1) * c.length / 2
    surface = hP * float(fin_temperature(sensor, xs) @ w) * c.length / 2
    r = self_heating(sensor)
    assert base + surface == pytest.approx(r.power, rel=1e-5)


def test_reported_rises_and_offset():
    s = presets.prc400().with_fluid(water())
    r = self_heating(s, points=2001)
    assert r.max_rise >= np.max(r.rise) - 1e-12
    assert r.max_rise <= np.max(r.rise) * (1 + 1e-5)
    assert r.tip_rise < r.max_rise  # convection cools the unheated end
    br, pr = s.bridge, s.piezoresistor
    assert r.thermal_offset == pytest.approx(br.active_arms * br.bias / 4 * pr.tcr
                                             * r.mean_resistor_rise)
    # vacuum, resistor at the root: the rise grows up to L2 and stays flat to the tip
    v = self_heating(presets.prc400())
    assert v.tip_rise == pytest.approx(v.max_rise, rel=1e-12)
