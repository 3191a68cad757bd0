"""The loop and characterize commands."""

import json

import numpy as np
import pytest

from piezocantilever.cli.main import main
from piezocantilever.io import write_csv


def read_csv(path):
    """Every column of a CSV the CLI wrote, as float arrays."""
    import pandas as pd
    return {k: v.to_numpy(dtype=float) for k, v in pd.read_csv(path).items()}


def test_loop_command_writes_csv_and_json(tmp_path, capsys):
    out = tmp_path / "loop.csv"
    rc = main(["loop", "--preset", "prc400", "--sample", "spring:5", "--trajectory",
               "ramp:0:200e-9:0.02", "--controller", "mrcpe", "--estimator", "kalman",
               "--duration", "0.03", "--out", str(out), "--plot", str(tmp_path / "l.png"),
               "--json"])
    assert rc == 0
    summary = json.loads(capsys.readouterr().out)
    for key in ("rms_error_n", "max_error_n", "settling_time_s", "saturated", "controller",
                "estimator"):
        assert key in summary
    assert summary["controller"] == "mrcpe" and summary["estimator"] == "kalman"
    assert summary["saturated"] is False
    cols = read_csv(out)
    for name in ("time_s", "desired_force_n", "true_force_n", "estimated_force_n",
                 "base_position_m", "base_measured_m", "stage_command_v", "tip_deflection_m"):
        assert name in cols and np.all(np.isfinite(cols[name]))
    assert cols["true_force_n"][-1] == pytest.approx(200e-9, rel=0.05)
    assert (tmp_path / "l.png").stat().st_size > 0


def test_loop_step_reports_settling(tmp_path, capsys):
    rc = main(["loop", "--preset", "prc400", "--sample", "spring:5", "--trajectory",
               "step:1e-7:0.002", "--duration", "0.03", "--controller", "pi",
               "--out", str(tmp_path / "s.csv"), "--json"])
    assert rc == 0
    s = json.loads(capsys.readouterr().out)
    assert s["controller"] == "pi"
    assert "settling_time_s" in s


def test_characterize_command_and_csv_path(tmp_path, capsys):
    rc = main(["characterize", "--preset", "prc400", "--sample", "spring:5", "--protocol",
               "staircase:0:500e-9:5", "--duration", "0.05", "--out", str(tmp_path / "c"),
               "--json"])
    assert rc == 0
    s = json.loads(capsys.readouterr().out)
    assert abs(s["relative_errors"]["stiffness"]) < 0.02
    for f in ("fit.csv", "identification.json", "force_indentation.png", "probing.csv"):
        assert (tmp_path / "c" / f).is_file()
    rec = read_csv(tmp_path / "c" / "probing.csv")
    write_csv(tmp_path / "rec.csv", {"time": rec["time_s"], "voltage": rec["voltage_measured_v"],
                                     "base_position": rec["base_measured_m"]})
    rc = main(["characterize", "--preset", "prc400", "--model", "spring", "--baseline",
               "offset", "--force-estimate", "dynamic", "--data", str(tmp_path / "rec.csv"),
               "--out", str(tmp_path / "d"), "--json"])
    assert rc == 0
    s2 = json.loads(capsys.readouterr().out)
    # the CSV holds the record to 12 digits: the two fits agree far inside the
    # stated uncertainty (the contact search's grid may pick a neighbouring
    # candidate on a last-digit change, a shift well below one standard error)
    assert abs(s2["values"]["stiffness"] - s["values"]["stiffness"]) \
        < 0.1 * s["uncertainties"]["stiffness"]


@pytest.mark.parametrize("argv, match", [
    (["loop", "--preset", "prc400", "--sample", "rubber:1", "--trajectory", "step:1e-7",
      "--duration", "0.01", "--out", "x.csv"], "unknown sample kind"),
    (["loop", "--preset", "prc400", "--sample", "spring:5", "--trajectory", "step",
      "--duration", "0.01", "--out", "x.csv"], "step takes"),
    (["loop", "--preset", "prc400", "--sample", "spring:5", "--trajectory", "step:1e-7",
      "--duration", "0.01", "--rate", "10", "--out", "x.csv"], "rate_hz"),
    (["characterize", "--preset", "prc400", "--model", "spring", "--data",
      "missing.csv", "--out", "d"], "neither a file, a folder nor a pattern"),
])
def test_bad_input_exits_2_with_one_line(argv, match, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert match in err and "Traceback" not in err


@pytest.mark.parametrize("argv, match", [
    (["--protocol", "staircase:0:5e-7"], "--protocol"),
    (["--protocol", "wobble:1"], "--protocol"),
    (["--sample", "spring:-5"], "stiffness"),
])
def test_characterize_refusal_is_one_line_naming_the_flag(argv, match, capsys, tmp_path):
    base = ["characterize", "--preset", "prc400", "--sample", "spring:5", "--duration", "0.02",
            "--out", str(tmp_path / "c")]
    assert main(base + argv) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and match in lines[0], captured.err
    assert "--trajectory" not in captured.err and captured.out == ""
    assert not (tmp_path / "c").exists()


def test_characterize_text_and_json_carry_the_true_values_and_the_config(tmp_path, capsys):
    argv = ["characterize", "--preset", "prc400", "--sample", "spring:5", "--protocol",
            "staircase:0:3e-7:3", "--duration", "0.02", "--out", str(tmp_path / "c")]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "{" not in text
    assert "  true stiffness = 5 N/m" in text.splitlines()
    assert main(argv + ["--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["config"]["characterize"]["protocol"] == "staircase:0:3e-7:3"
    assert "cantilever" in doc["config"]
    # every CSV written loads with plain pandas, units in the column names
    import pandas as pd
    probing = pd.read_csv(tmp_path / "c" / "probing.csv")
    assert "voltage_measured_v" in probing.columns
    fit = pd.read_csv(tmp_path / "c" / "fit.csv")
    assert {"indentation_m", "force_n"} <= set(fit.columns)
