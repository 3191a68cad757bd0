"""The core subcommands: JSON shapes, agreement with the library, clean errors."""

import json
import subprocess
import sys

import numpy as np
import pytest

from piezocantilever import presets
from piezocantilever.cli.main import main
from piezocantilever.models import dpm


def run_json(capsys, *argv):
    assert main(list(argv)) == 0
    out = capsys.readouterr().out
    assert out.count("\n") == 1  # exactly one JSON object
    return json.loads(out)


def test_modes_json(capsys):
    d = run_json(capsys, "modes", "--preset", "prc400", "--modes", "6", "--json")
    assert d["lambda"][:4] == pytest.approx([1.8751041, 4.6940911, 7.8547574, 10.9955407],
                                            abs=1e-7)
    assert d["frequencies_hz"][0] == pytest.approx(30.1e3, rel=2e-3)
    assert len(d["frequencies_hz"]) == 6


def test_sensitivity_json(capsys):
    d = run_json(capsys, "sensitivity", "--preset", "prc400", "--model", "dpm", "--modes", "3",
                 "--form", "classical", "--json")
    assert d["sensitivity_v_per_n"] == pytest.approx(dpm(presets.prc400(), 3, form="classical").sensitivity())
    assert (d["model"], d["modes"], d["form"]) == ("dpm", 3, "classical")
    assert d["config"]["cantilever"]["length"] == pytest.approx(400e-6)
    default = run_json(capsys, "sensitivity", "--preset", "prc400", "--json")
    assert default["form"] == "static-correction"
    ex = run_json(capsys, "sensitivity", "--preset", "prc400", "--model", "exact", "--json")
    lp = run_json(capsys, "sensitivity", "--preset", "prc400", "--model", "lpm", "--json")
    assert lp["sensitivity_v_per_n"] / ex["sensitivity_v_per_n"] == pytest.approx(1.2, abs=1e-3)


def test_frf_json(capsys):
    d = run_json(capsys, "frf", "--preset", "prc400", "--model", "dpm", "--modes", "10",
                 "--input", "force", "--output", "voltage", "--freq", "1e3", "5e4", "2e5",
                 "--json")
    assert d["unit"] == "V/N" and d["frequency_hz"] == [1e3, 5e4, 2e5]
    g = np.array(d["real_v_per_n"]) + 1j * np.array(d["imag_v_per_n"])
    np.testing.assert_allclose(g, dpm(presets.prc400(), 10, form="static-correction")
                               .frequency_response([1e3, 5e4, 2e5]))
    e = run_json(capsys, "frf", "--preset", "prc400", "--model", "exact", "--input",
                 "base-acceleration", "--output", "tip-deflection", "--freq", "1e3", "--json")
    assert e["unit"] == "s^2"


def test_info_reports_zeros(capsys):
    d = run_json(capsys, "info", "--preset", "prc400", "--json")
    assert d["minimum_phase"] is False
    rhp = [z for z in d["zeros_over_omega1"] if z[0] > 0]
    assert rhp[0][0] == pytest.approx(6.08, abs=0.05)
    assert main(["info", "--preset", "prc400"]) == 0
    text = capsys.readouterr().out
    assert "not datasheet" in text and "right half plane" in text


def test_simulate_csv(tmp_path, capsys):
    out = tmp_path / "run.csv"
    assert main(["simulate", "--preset", "prc400", "--model", "dpm", "--modes", "4",
                 "--force", "step:100e-9", "--duration", "2e-3", "--rate", "1e6",
                 "--base", "sine:1e-9:2e3", "--out", str(out)]) == 0
    import pandas as pd
    cols = {k: v.to_numpy() for k, v in pd.read_csv(out).items()}
    assert set(cols) >= {"time_s", "voltage_v", "tip_deflection_m", "force_n", "base_position_m",
                         "base_acceleration_m_per_s2"}
    assert len(cols["time_s"]) == 2001
    np.testing.assert_allclose(cols["base_acceleration_m_per_s2"],
                               -(2 * np.pi * 2e3) ** 2 * cols["base_position_m"], rtol=1e-6,
                               atol=1e-12)


def test_simulate_force_from_csv(tmp_path):
    src = tmp_path / "f.csv"
    t = np.arange(101) * 1e-5
    src.write_text("time,f\n" + "\n".join(f"{a},{b}" for a, b in zip(t, 1e-7 * np.ones(101))))
    out = tmp_path / "o.csv"
    assert main(["simulate", "--preset", "prc400", "--force", f"{src}:f", "--duration", "1e-3",
                 "--rate", "1e5", "--out", str(out)]) == 0


def _exit_code(argv):
    """main()'s status; argparse's own usage errors exit through SystemExit(2)."""
    try:
        return main(argv)
    except SystemExit as exc:
        return exc.code


@pytest.mark.parametrize("argv, match", [
    (["modes", "--modes", "3"], "exactly one of CONFIG"),
    (["sensitivity", "--preset", "prc400", "--model", "dpm", "--modes", "0"], "must be >= 1"),
    (["modes", "--preset", "prc400", "--modes", "10000"], "more than 200"),
    (["frf", "--preset", "prc400", "--freq", "-5"], "must be > 0"),
    (["frf", "--preset", "prc400", "--freq", "0"], "must be > 0"),
    (["frf", "--preset", "prc400", "--loss-factor", "0.01", "--freq", "1e3"],
     "applies to --model exact only"),
    (["simulate", "--preset", "prc400", "--force", "boing:1", "--duration", "1e-3",
      "--rate", "1e6", "--out", "x.csv"], "unknown signal kind"),
    (["simulate", "--preset", "prc400", "--base", "step:1e-9", "--duration", "1e-3",
      "--rate", "1e6", "--out", "x.csv"], "impulsive"),
    (["simulate", "--preset", "prc400", "--model", "exact", "--duration", "1e-3",
      "--rate", "1e6", "--out", "x.csv"], "invalid choice"),
    # a figure format is checked before the record is read (which does not exist here)
    (["estimate-force", "--preset", "prc400", "--data", "missing.csv", "--out", "x.csv",
      "--plot", "f.xyz"], "--plot 'f.xyz': .xyz is not a figure format"),
])
def test_bad_input_exits_nonzero(argv, match, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert _exit_code(argv) == 2
    err = capsys.readouterr().err
    assert match in err and "Traceback" not in err
    assert not (tmp_path / "x.csv").exists()


def test_bad_config_file(tmp_path, capsys):
    cfg = tmp_path / "bad.toml"
    cfg.write_text('preset = "prc400"\n[cantilever]\nlength = "400 Pa"\n')
    assert main(["info", str(cfg)]) == 2
    err = capsys.readouterr().err
    assert "cantilever.length" in err and "400 Pa" in err


@pytest.mark.slow
def test_console_script_has_no_traceback(tmp_path):
    cfg = tmp_path / "bad.toml"
    cfg.write_text('preset = "prc400"\n[piezoresistor]\nend = "450 um"\n')
    p = subprocess.run([sys.executable, "-m", "piezocantilever.cli.main", "info", str(cfg)],
                       capture_output=True, text=True)
    assert p.returncode == 2
    assert "beyond the beam length" in p.stderr and "Traceback" not in p.stderr


@pytest.mark.parametrize("suffix", [".h5", ".npy"])
def test_simulate_streams_long_runs(tmp_path, suffix):
    from piezocantilever.io import Schema, Column, read_table
    out = tmp_path / f"run{suffix}"
    csv = tmp_path / "run.csv"
    common = ["simulate", "--preset", "prc400", "--modes", "3", "--force", "step:1e-7",
              "--base", "sine:1e-9:4e3", "--duration", "2e-3", "--rate", "1e6"]
    assert main(common + ["--out", str(out)]) == 0
    assert main(common + ["--out", str(csv)]) == 0
    schema = Schema("record", (Column("time", "s"), Column("voltage", "V")))
    ref, data = read_table(csv, schema), read_table(out, schema)
    np.testing.assert_allclose(data["voltage"], ref["voltage"], rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(data["time"], ref["time"], rtol=1e-12)


def test_output_files_follow_the_umask(tmp_path):
    import os
    out = tmp_path / "m.csv"
    old = os.umask(0o022)
    try:
        assert main(["simulate", "--preset", "prc400", "--duration", "1e-4", "--rate", "1e6",
                     "--out", str(out)]) == 0
    finally:
        os.umask(old)
    assert (out.stat().st_mode & 0o777) == 0o644
