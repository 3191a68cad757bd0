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


def test_custom_config_runs_through_the_cli():
    s = load_config(EXAMPLES / "custom_cantilever.toml")
    assert s.cantilever.length == pytest.approx(250e-6)
    assert s.bridge.active_arms == 2
    p = subprocess.run([sys.executable, "-m", "piezocantilever.cli.main", "info",
                        str(EXAMPLES / "custom_cantilever.toml")], capture_output=True,
                       text=True)
    assert p.returncode == 0, p.stderr
    assert "right half plane" in p.stdout
