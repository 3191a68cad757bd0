"""The examples run and agree with the physics they print."""

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

from piezocantilever.config import load_config

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def test_quickstart():
    spec = importlib.util.spec_from_file_location("quickstart", EXAMPLES / "quickstart.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    out = mod.main()
    assert out["final_voltage"] == pytest.approx(100e-9 * out["gain"], rel=2e-3)
    assert out["gain"] == pytest.approx(out["exact"], rel=1e-12)


@pytest.mark.slow
def test_custom_config_runs_through_the_cli():
    s = load_config(EXAMPLES / "custom_cantilever.toml")
    assert s.cantilever.length == pytest.approx(250e-6)
    assert s.bridge.active_arms == 2
    p = subprocess.run([sys.executable, "-m", "piezocantilever.cli.main", "info",
                        str(EXAMPLES / "custom_cantilever.toml")], capture_output=True,
                       text=True)
    assert p.returncode == 0, p.stderr
    assert "right half plane" in p.stdout


def test_estimate_and_control_example():
    import warnings
    spec = importlib.util.spec_from_file_location("estc", EXAMPLES / "estimate_and_control.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the Nyquist note on modes 3-4 at 1 MHz
        out = mod.main()
    assert out["kalman"] == pytest.approx(100e-9, rel=0.005)
    # the LPM reads V/f 20 % high (docs/theory.md section 5), so the force 1/1.2 low
    assert out["lpm"] == pytest.approx(100e-9 / 1.2, rel=0.01)
    assert out["tracking"] < 0.02
    assert out["stiffness"] == pytest.approx(5.0, rel=0.02)
    assert out["damping"] == pytest.approx(2e-4, rel=0.1)


def _load(name):
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_noise_budget_example():
    out = _load("noise_budget").main()
    # R = R_s legs (L2 - L1) / w of the preset's 133.33 um resistor
    assert out["resistance"] == pytest.approx(100 * 2 * 133.33e-6 / 5e-6, rel=1e-12)
    # the record's variance is the PSD's integral (one record: a few % of scatter)
    assert out["record_rms"] == pytest.approx(out["expected_rms"], rel=0.03)
    assert out["resolution"].mdf_dynamic > 0


def test_characterize_example():
    out = _load("characterize_sample").main()
    truth, ident = out["truth"], out["identification"]
    for name, value in (("stiffness", truth.stiffness), ("damping", truth.damping)):
        assert abs(ident.values[name] - value) < 5 * ident.uncertainties[name] + 0.01 * value
    assert out["from_arrays"].values["stiffness"] == pytest.approx(truth.stiffness, rel=0.02)


def test_export_example():
    out = _load("export_filter").main()
    assert {"pc_force.c", "pc_force.json", "pc_force.mat"} <= set(out["files"])
    assert [o["name"] for o in out["document"]["outputs"]] == ["force_estimate_n"]
