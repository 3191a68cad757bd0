"""The calibrate command: CSV files in, fitted config out, clean errors."""

import json

import numpy as np
import pytest

from piezocantilever import presets
from piezocantilever.beam.modes import mode_set
from piezocantilever.cli.main import main
from piezocantilever.config import load_config
from piezocantilever.models.cantilever import modal_coefficients
from piezocantilever.readout import static_sensitivity


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("cal")
    rng = np.random.default_rng(3)
    h = 3.3e-6
    ts = (presets.prc400().with_cantilever(thickness=h)
          .with_piezoresistor(offset=0.8 * h / 2).with_damping(120.0))
    F = np.linspace(0, 200e-9, 25)
    sens = float(static_sensitivity(ts))
    V = sens * F + 3e-4 + rng.normal(0, 2e-6, F.size)
    (d / "forces.csv").write_text("force [nN],voltage [mV]\n" + "".join(
        f"{a * 1e9:.6g},{b * 1e3:.9g}\n" for a, b in zip(F, V)))
    f1 = mode_set(ts, 1).frequencies_hz[0]
    f = np.unique(np.concatenate([np.geomspace(1e3, 6e4, 200),
                                  f1 * (1 + np.linspace(-0.03, 0.03, 150))]))
    g = modal_coefficients(ts, 6).transfer(f, input="base-acceleration")
    g = g * np.exp(rng.normal(0, .01, f.size) + 1j * rng.normal(0, .01, f.size))
    (d / "frf.csv").write_text("frequency,magnitude,phase\n" + "".join(
        f"{a:.10g},{abs(b):.8g},{np.degrees(np.angle(b)):.8g}\n" for a, b in zip(f, g)))
    return d


def test_calibrate_writes_a_config(capsys, files):
    out = files / "fitted.toml"
    rc = main(["calibrate", "--preset", "prc400", "--static", str(files / "forces.csv"),
               "--frf", str(files / "frf.csv"), "--units", "phase=deg", "--fit",
               "thickness,offset,q1", "--out", str(out), "--plot", str(files / "fit.png"),
               "--json"])
    assert rc == 0
    d = json.loads(capsys.readouterr().out)
    p = {q["name"]: q for q in d["parameters"]}
    assert p["thickness"]["value"] == pytest.approx(3.3e-6, rel=1e-3)
    assert abs(p["thickness"]["value"] - 3.3e-6) < 5 * p["thickness"]["std"]
    assert abs(p["q1"]["value"] - 120) < 5 * p["q1"]["std"]
    s = load_config(out)
    assert s.cantilever.thickness == pytest.approx(p["thickness"]["value"])
    assert s.damping.zeta(1)[0] == pytest.approx(1 / (2 * p["q1"]["value"]))
    assert "thickness" in out.read_text().splitlines()[1]
    # values not fitted are written as read: the shortest text of the float
    assert "length = 0.0004\n" in out.read_text()
    assert (files / "fit.png").stat().st_size > 0


def test_calibrate_reports_unidentifiable(capsys, files):
    rc = main(["calibrate", "--preset", "prc400", "--static", str(files / "forces.csv"),
               "--fit", "thickness,offset"])
    assert rc == 0
    text = capsys.readouterr().out
    line = [ln for ln in text.splitlines() if ln.startswith("offset")][0]
    assert "not identifiable" in line and "confounded with thickness" in line


@pytest.mark.parametrize("argv, match", [
    ([], "at least one of --static"),
    (["--static", "missing.csv"], "does not exist"),
    (["--static", "FILE", "--units", "force"], "COLUMN=UNIT"),
    (["--static", "FILE", "--fit", "colour"], "cannot fit"),
])
def test_calibrate_errors(capsys, files, argv, match):
    argv = [str(files / "forces.csv") if a == "FILE" else a for a in argv]
    assert main(["calibrate", "--preset", "prc400", *argv]) == 2
    err = capsys.readouterr().err
    assert match in err and "Traceback" not in err


def test_a_fitted_config_keeps_the_readout_noise(capsys, files, tmp_path):
    from piezocantilever.config import load_noise_model, load_noise_table
    from piezocantilever.readout.noise import hooge_psd
    src = tmp_path / "source.toml"
    src.write_text('preset = "prc400"\n[noise]\nhooge_alpha = 2e-6\ncarrier_count = 3e9\n'
                   'temperature = "310 K"\n')
    out = tmp_path / "fitted.toml"
    assert main(["calibrate", str(src), "--frf", str(files / "frf.csv"), "--units",
                 "phase=deg", "--fit", "thickness,q1", "--out", str(out)]) == 0
    capsys.readouterr()
    table = load_noise_table(out)
    assert table["hooge_alpha"] == 2e-6 and table["temperature"] == "310 K"
    nm = load_noise_model(out)
    assert (nm.hooge_alpha, nm.carrier_count, nm.temperature) == (2e-6, 3e9, 310.0)
    # Hooge (1969) in a quarter bridge: one active arm of the 2 V, unit-gain bridge
    # moves the output by V_b dR / (4 R), so S = (V_b / 4)^2 alpha / (N f)
    f = np.array([1.0, 10.0, 1e3])
    expected = (2.0 / 4) ** 2 * 2e-6 / (3e9 * f)
    np.testing.assert_allclose(hooge_psd(load_config(out), nm, f), expected, rtol=1e-12)


@pytest.mark.parametrize("source, output", [("force", "voltage"), ("force", "tip-deflection"),
                                            ("base-acceleration", "voltage"),
                                            ("base-acceleration", "tip-deflection")])
def test_every_frf_the_project_writes_calibrates(tmp_path, capsys, source, output):
    """The FRF of a beam 3 % thicker than the nominal one, as frf --out writes it,
    gives that thickness back (the fit's own data: the model is exact for them)."""
    truth = tmp_path / "truth.toml"
    truth.write_text('preset = "prc400"\n[cantilever]\nthickness = "3.605 um"\n')
    freqs = [f"{f:.6g}" for f in np.geomspace(20e3, 45e3, 41)]
    assert main(["frf", str(truth), "--input", source, "--output", output, "--freq", *freqs,
                 "--out", str(tmp_path / "g.csv")]) == 0
    capsys.readouterr()
    assert main(["calibrate", "--preset", "prc400", "--frf", str(tmp_path / "g.csv"), "--fit",
                 "thickness,q1", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    h = next(p for p in d["parameters"] if p["name"] == "thickness")
    assert h["value"] == pytest.approx(3.605e-6, rel=1e-6)


def test_an_frf_of_unknown_columns_is_refused_naming_the_columns_as_written(tmp_path, capsys):
    p = tmp_path / "g.csv"
    p.write_text("frequency_hz,gain\n1,2\n2,3\n3,4\n")
    assert main(["calibrate", "--preset", "prc400", "--frf", str(p)]) == 2
    err = capsys.readouterr().err
    for name in ("real_v_per_n", "magnitude_v_s2_per_m", "phase_rad", "real_s2",
                 "real_m_per_n"):
        assert name in err
