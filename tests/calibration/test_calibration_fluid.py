"""Calibration in a fluid (theory 16): an FRF of the exact fluid-loaded PDE (Sader's
load along the beam, theory 16.2) of a lever of known thickness, calibrated with
the fluid in the sensor, gives the thickness back to the tolerance of the vacuum
calibration tests; the same data calibrated as if in vacuum give a clearly wrong one."""

import json

import numpy as np
import pytest

from piezocantilever import presets
from piezocantilever.beam.fluid import Fluid, fluid_modes, vacuum, water
from piezocantilever.calibration import FRFData, calibrate
from piezocantilever.cli.main import main
from piezocantilever.models import exact_frequency_response

H = 3.3e-6
Q_INT = 120.0
NOMINAL = presets.prc400().with_fluid(water())  # nominal thickness 3.5 um
TRUE = NOMINAL.with_cantilever(thickness=H).with_piezoresistor(offset=0.8 * H / 2) \
    .with_damping(Q_INT)


def exact_frf(sensor, kind, rng, rel=0.01):
    """The exact PDE response per base acceleration, with 1 % log-normal noise in
    magnitude and phase, on a band that holds the (broad) fluid resonance."""
    fr = fluid_modes(sensor, 1).fluid_frequency_hz[0]
    f = np.unique(np.concatenate([np.geomspace(1e3, 6e4, 200),
                                  fr * (1 + np.linspace(-0.2, 0.2, 150))]))
    out = "voltage" if kind == "base-voltage" else "tip-deflection"
    g = exact_frequency_response(sensor, f, input="base-acceleration", output=out,
                                 loss_factor=1 / Q_INT)
    g = g * np.exp(rng.normal(0, rel, f.size) + 1j * rng.normal(0, rel, f.size))
    return FRFData(freq=f, response=g, kind=kind)


@pytest.mark.parametrize("kind, fit, tol", [
    # the vacuum tests' tolerances: 1e-3 with the piezoresistor's offset, 2e-3 for a
    # vibrometer FRF (tests/calibration/test_calibration.py)
    ("base-voltage", "thickness,offset,q1", 1e-3),
    ("base-tip", "thickness,gauge", 2e-3),
])
def test_exact_water_frf_gives_the_thickness_back(kind, fit, tol):
    data = exact_frf(TRUE, kind, np.random.default_rng(4))
    r = calibrate(NOMINAL, frf=data, fit=fit)
    th = r.parameter("thickness")
    assert th.value == pytest.approx(H, rel=tol)
    assert r.sigma["frf"] == pytest.approx(0.01, rel=0.15)  # the model fits to the noise
    # assumed in vacuum, the peak in water reads as a far thinner lever, and the
    # model cannot fit the broad, low-Q resonance at all
    dry = calibrate(NOMINAL.with_fluid(vacuum()), frf=data, fit=fit)
    assert abs(dry.parameter("thickness").value / H - 1) > 0.3
    assert dry.sigma["frf"] > 20 * r.sigma["frf"]


def test_glycerol_water_frf_on_another_lever():
    # a lever and liquid of no other test: 300 x 40 um, 2.5 um thick, in a 60 %
    # glycerol-water mixture (1153.8 kg/m^3, 10.8 mPa s at 20 C), Q below 2
    liquid = Fluid(name="glycerol-water", density=1153.8, viscosity=10.8e-3)
    nominal = presets.prc400().with_cantilever(length=300e-6, width=40e-6, thickness=2.8e-6) \
        .with_fluid(liquid)
    true = nominal.with_cantilever(thickness=2.5e-6).with_piezoresistor(offset=1.25e-6) \
        .with_damping(Q_INT)
    assert fluid_modes(true, 1).quality_factor[0] < 2
    data = exact_frf(true, "base-tip", np.random.default_rng(5))
    r = calibrate(nominal, frf=data, fit="thickness")
    assert r.parameter("thickness").value == pytest.approx(2.5e-6, rel=2e-3)


def test_cli_calibrates_in_the_fluid_of_the_flag(tmp_path, capsys):
    data = exact_frf(TRUE, "base-voltage", np.random.default_rng(6))
    path = tmp_path / "frf.csv"
    path.write_text("frequency,magnitude,phase\n" + "".join(
        f"{a:.10g},{abs(b):.8g},{np.degrees(np.angle(b)):.8g}\n"
        for a, b in zip(data.freq, data.response)))
    args = ["calibrate", "--preset", "prc400", "--frf", str(path), "--units", "phase=deg",
            "--fit", "thickness,offset", "--json"]
    assert main(args + ["--fluid", "water"]) == 0
    d = json.loads(capsys.readouterr().out)
    value = {p["name"]: p["value"] for p in d["parameters"]}["thickness"]
    assert value == pytest.approx(H, rel=1e-3)
    assert d["config"]["fluid"]["name"] == "water"
    assert main(args) == 0  # the preset's vacuum
    d = json.loads(capsys.readouterr().out)
    assert abs({p["name"]: p["value"] for p in d["parameters"]}["thickness"] / H - 1) > 0.3
