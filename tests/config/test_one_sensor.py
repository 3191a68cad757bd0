"""One config, one sensor: every command and the Python API read the same
resistance, noise and medium from a config whose [noise] table gives the
resistor's geometry (issue: a config read as 2000 ohm by some commands and
800 ohm by others), and a config from scratch needs only geometry and material."""

import json
import math

import numpy as np
import pytest

from piezocantilever.cli.main import main
from piezocantilever.config import (ConfigError, load_config, load_description,
                                    load_noise_model, load_readout)
from piezocantilever.readout.noise import BOLTZMANN

# geometry and material only, plus the resistor's cross-section: L_r = 50 um,
# R = R_s legs L_r / w = 100 ohm x 2 x 50 um / 5 um = 2000 ohm
SCRATCH = """
[cantilever]
length = "300 um"
width = "40 um"
thickness = "2 um"
[material]
youngs_modulus = "169 GPa"
density = "2330 kg/m^3"
poisson_ratio = 0.064
[piezoresistor]
start = "0 um"
end = "50 um"
"""
GEOMETRY = """[noise]
sheet_resistance = "100 ohm"
resistor_width = "5 um"
junction_depth = "0.3 um"
legs = 2
temperature = "310 K"
"""
R_EXPECTED = 100.0 * 2 * 50e-6 / 5e-6


@pytest.fixture
def config(tmp_path):
    p = tmp_path / "own.toml"
    p.write_text(SCRATCH + GEOMETRY)
    return p


def run_json(capsys, *argv):
    assert main([str(a) for a in argv]) == 0
    return json.loads(capsys.readouterr().out)


def commands(d, cfg):
    freqs = [f"{f:.6g}" for f in np.geomspace(20e3, 40e3, 9)]
    return {
        "info": ["info", cfg],
        "sensitivity": ["sensitivity", cfg],
        "modes": ["modes", cfg, "--modes", "3"],
        "frf": ["frf", cfg, "--freq", *freqs],
        "sweep": ["sweep", cfg, "--vary", "thickness=2um:3um:2"],
        "noise": ["noise", cfg, "--band", "1:1e4"],
        "simulate": ["simulate", cfg, "--modes", "2", "--force", "step:1e-7", "--duration",
                     "2e-4", "--rate", "4e6", "--out", d / "run.csv"],
        "estimate-force": ["estimate-force", cfg, "--data", d / "run.csv", "--modes", "2"],
        "loop": ["loop", cfg, "--sample", "spring:5", "--trajectory", "step:1e-7:2e-3",
                 "--duration", "0.004"],
        "export": ["export", cfg, "--estimator", "kalman", "--modes", "2", "--rate", "1e6",
                   "--target", "json", "--out", d / "port"],
        "calibrate": ["calibrate", cfg, "--frf", d / "frf.csv"],
        "design": ["design", cfg, "--band", "1:1e4", "--starts", "1"],
        "characterize": ["characterize", cfg, "--data", d / "curve.csv", "--model", "spring",
                         "--baseline", "offset", "--force-estimate", "quasi-static",
                         "--out", d / "char"],
    }


def _write_curve(path, config) -> float:
    """A small synthetic force curve on the config's sensor: a 5 N/m spring
    touched 100 nm into a 400 nm approach, the lever in series, read through
    the static sensitivity, with a little white noise; returns k_s."""
    from piezocantilever.io import write_csv
    from piezocantilever.readout import static_sensitivity
    sensor = load_config(config)
    k_s, k = 5.0, sensor.stiffness
    t = np.arange(2000) * 1e-5
    a = 400e-9 * t / t[-1]
    f = np.maximum(a - 100e-9, 0.0) / (1 / k_s + 1 / k)
    v = static_sensitivity(sensor) * f + np.random.default_rng(0).normal(0, 1e-6, t.size)
    write_csv(path, {"time": t, "voltage": v, "base_position": a},
              {"time": "s", "voltage": "V", "base_position": "m"})
    return k_s


def test_every_command_reads_the_same_sensor(config, tmp_path, capsys):
    assert main(["frf", str(config), "--input", "base-acceleration", "--out",
                 str(tmp_path / "frf.csv"), "--freq",
                 *[f"{f:.6g}" for f in np.geomspace(20e3, 60e3, 25)]]) == 0
    capsys.readouterr()
    k_s = _write_curve(tmp_path / "curve.csv", config)
    seen, out = {}, {}
    for name, argv in commands(tmp_path, config).items():
        out[name] = run_json(capsys, *argv, "--json")
        c = out[name]["config"]
        seen[name] = (c["piezoresistor"]["resistance"], c["noise"], c["fluid"]["name"])
    # the design starts from the same resistor, the characterization reads the
    # curve through the same sensor
    assert out["design"]["nominal"]["resistance"] == pytest.approx(R_EXPECTED, rel=1e-12)
    assert out["characterize"]["values"]["stiffness"] == pytest.approx(k_s, rel=0.01)
    # the Python API, through every entry point
    api = {"load_config": load_config(config).piezoresistor.resistance,
           "load_readout": load_readout(config).sensor.piezoresistor.resistance,
           "load_description": load_description(config).sensor.piezoresistor.resistance}
    for name, (r, noise, medium) in seen.items():
        assert r == pytest.approx(R_EXPECTED, rel=1e-12), name
        assert noise == seen["info"][1], name
        assert noise["temperature"] == 310.0 and noise["legs"] == 2, name
        assert medium == "vacuum", name
    for name, r in api.items():
        assert r == pytest.approx(R_EXPECTED, rel=1e-12), name
    assert load_noise_model(config).temperature == 310.0


def test_the_johnson_noise_every_command_uses_is_that_of_the_geometry(config, capsys):
    """info's and noise's Johnson noise, and the Kalman filter's assumption, are
    sqrt(4 k_B T R) of the geometry's R (Nyquist 1928) at the config's 310 K."""
    expected = math.sqrt(4 * BOLTZMANN * 310.0 * R_EXPECTED)
    info = run_json(capsys, "info", config, "--json")
    assert info["johnson_noise_v_per_rthz"] == pytest.approx(expected, rel=1e-12)
    noise = run_json(capsys, "noise", config, "--band", "1:1e4", "--json")
    assert noise["rms_v"]["johnson"] == pytest.approx(expected * math.sqrt(1e4 - 1), rel=1e-9)


def test_a_config_from_scratch_needs_only_geometry_and_material(tmp_path, capsys):
    p = tmp_path / "scratch.toml"
    p.write_text(SCRATCH)
    assert main(["info", str(p)]) == 0
    lines = capsys.readouterr().out.splitlines()
    defaulted = [line for line in lines if line.startswith("defaulted")]
    assert len(defaulted) == 1
    for key in ("tip_mass", "pi_longitudinal", "pi_transverse", "resistance", "bias",
                "active_arms", "gain", "quality_factor", "temperature"):
        assert key in defaulted[0]


def test_every_missing_key_in_one_message(tmp_path):
    p = tmp_path / "bare.toml"
    p.write_text('[cantilever]\nlength = "300 um"\n')
    with pytest.raises(ConfigError) as info:
        load_config(p)
    msg = str(info.value)
    assert "\n" not in msg
    for key in ("cantilever.width", "cantilever.thickness", "material.youngs_modulus",
                "material.density", "material.poisson_ratio", "piezoresistor.start",
                "piezoresistor.end"):
        assert key in msg


def test_a_resistance_given_twice_inconsistently_is_refused_naming_both(tmp_path):
    p = tmp_path / "twice.toml"
    p.write_text(SCRATCH + 'resistance = "800 ohm"\n' + GEOMETRY)
    with pytest.raises(ConfigError, match=r"piezoresistor.resistance = 800 ohm disagrees.*"
                                          r"noise.sheet_resistance.*2 kohm"):
        load_config(p)
    same = tmp_path / "same.toml"
    same.write_text(SCRATCH + 'resistance = "2000 ohm"\n' + GEOMETRY)
    assert load_config(same).piezoresistor.resistance == pytest.approx(R_EXPECTED)


def test_a_preset_s_resistance_gives_way_to_a_geometry(tmp_path):
    p = tmp_path / "p.toml"
    p.write_text('preset = "prc400"\n' + GEOMETRY)
    # the preset's resistor is 133.33 um long
    assert load_config(p).piezoresistor.resistance == pytest.approx(
        100.0 * 2 * 133.33e-6 / 5e-6)


def test_a_written_config_with_a_geometry_reads_back_the_same(config, tmp_path):
    from piezocantilever.config import load_noise_table, write_config
    d = load_description(config)
    out = write_config(d.sensor, tmp_path / "back.toml", noise=load_noise_table(config))
    back = load_description(out)
    assert back.sensor == d.sensor and back.noise == d.noise
