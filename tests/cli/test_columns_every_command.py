"""--columns on every command that reads a record or a signal file: the
loop's trajectory, simulate's force and base signals, characterize's
protocol, calibrate's files; headers such as ``t [ms]``, ``z [nm]`` read in
their units, and the refusals one line with exit status 2."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from piezocantilever.cli.main import main

PRESET = ["--preset", "prc400"]


def _csv(path, header, columns):
    with open(path, "w") as fh:
        fh.write(",".join(header) + "\n")
        np.savetxt(fh, np.column_stack(columns), delimiter=",", fmt="%.17g")
    return path


@pytest.fixture
def signal_file(tmp_path):
    """A 1 kHz sine of 50 nN and of 2 nm, time in ms: t [ms], F [nN], z (bare)."""
    t_ms = np.linspace(0.0, 5.0, 5001)
    return _csv(tmp_path / "sig.csv", ["t [ms]", "F [nN]", "z"],
                [t_ms, 50.0 * np.sin(2 * np.pi * t_ms), 2.0 * np.sin(2 * np.pi * t_ms)])


def test_simulate_reads_its_force_and_base_through_columns(tmp_path, signal_file, capsys):
    out = tmp_path / "run.csv"
    rc = main(["simulate", *PRESET, "--force", f"{signal_file}:load", "--base",
               f"{signal_file}:stage", "--duration", "4e-3", "--rate", "1e5",
               "--columns", "time=t [ms],load=F [nN],stage=z [nm]", "--out", str(out)])
    assert rc == 0, capsys.readouterr().err
    rec = pd.read_csv(out)
    t = rec["time_s"].to_numpy()
    # the file's values in SI units: 50 nN and 2 nm at 1 kHz (the record
    # samples the file's linear interpolant, 1 us apart)
    assert np.allclose(rec["force_n"], 50e-9 * np.sin(2 * np.pi * 1e3 * t), atol=2e-12)
    assert np.allclose(rec["base_position_m"], 2e-9 * np.sin(2 * np.pi * 1e3 * t), atol=1e-12)


def test_loop_reads_a_trajectory_in_ms_and_nn(tmp_path, capsys):
    # 0 until 1 ms, a ramp to 100 nN at 2 ms, then held
    traj = _csv(tmp_path / "traj.csv", ["t [ms]", "F [nN]"],
                [np.array([0.0, 1.0, 2.0, 6.0]), np.array([0.0, 0.0, 100.0, 100.0])])
    out = tmp_path / "loop.csv"
    rc = main(["loop", *PRESET, "--sample", "spring:5", "--trajectory", str(traj),
               "--duration", "0.005", "--columns", "time=t [ms],force=F [nN]",
               "--out", str(out)])
    assert rc == 0, capsys.readouterr().err
    rec = pd.read_csv(out)
    t, fd = rec["time_s"].to_numpy(), rec["desired_force_n"].to_numpy()
    expected = np.interp(t, [0.0, 1e-3, 2e-3, 6e-3], [0.0, 0.0, 1e-7, 1e-7])
    assert np.allclose(fd, expected, rtol=1e-9, atol=1e-20)


def test_characterize_reads_its_protocol_through_columns(tmp_path, capsys):
    traj = _csv(tmp_path / "p.csv", ["t [ms]", "F [nN]"],
                [np.array([0.0, 20.0]), np.array([50.0, 250.0])])
    rc = main(["characterize", *PRESET, "--sample", "spring:5", "--protocol", str(traj),
               "--duration", "0.02", "--columns", "time=t [ms],force=F [nN]",
               "--out", str(tmp_path / "o"), "--json"])
    assert rc == 0, capsys.readouterr().err
    probing = pd.read_csv(tmp_path / "o" / "probing.csv")
    assert probing["desired_force_n"].iloc[0] == pytest.approx(50e-9, rel=1e-12)
    assert probing["desired_force_n"].max() == pytest.approx(250e-9, rel=0.01)


def _run_error(capsys, argv):
    rc = main(argv)
    err = capsys.readouterr().err.strip()
    return rc, err


@pytest.mark.parametrize("argv, match", [
    # a name the file kind does not have
    (["loop", "--trajectory", "{traj}", "--columns", "time=t [ms],force=F [nN],voltage=x"],
     "--columns names 'voltage', which the files of this run do not have"),
    (["simulate", "--force", "{sig}:load", "--columns", "time=t [ms],force=F [nN]"],
     "--columns names 'force'"),
    # a unit of the wrong dimension, and no unit at all
    (["simulate", "--force", "{sig}:load", "--columns", "time=t [ms],load=z [nm]"],
     "dimension"),
    (["loop", "--trajectory", "{traj}", "--columns", "time=t [blorp],force=F [nN]"],
     "blorp"),
    # a header the file does not hold
    (["loop", "--trajectory", "{traj}", "--columns", "time=t [ms],force=G [nN]"],
     "G"),
    # --columns with nothing to map
    (["loop", "--trajectory", "step:1e-7", "--columns", "time=t [ms]"],
     "--columns is given, but this run reads no file"),
    (["simulate", "--force", "step:1e-7", "--columns", "time=t [ms]"],
     "--columns is given, but this run reads no file"),
    (["characterize", "--sample", "spring:5", "--protocol", "step:1e-7", "--columns",
      "time=t"], "--columns is given, but this run reads no file"),
])
def test_refusals_are_one_line_with_status_2(tmp_path, signal_file, capsys, argv, match):
    traj = _csv(tmp_path / "traj.csv", ["t [ms]", "F [nN]"],
                [np.array([0.0, 6.0]), np.array([0.0, 100.0])])
    argv = [a.format(traj=traj, sig=signal_file) for a in argv]
    common = {"loop": ["--sample", "spring:5", "--duration", "0.004"],
              "simulate": ["--duration", "4e-3", "--rate", "1e5"],
              "characterize": ["--duration", "0.01", "--out", str(tmp_path / "c")]}[argv[0]]
    rc, err = _run_error(capsys, [argv[0], *PRESET, *argv[1:], *common])
    assert rc == 2, err
    assert "\n" not in err and match in err, err
    assert not (tmp_path / "c").exists()  # nothing written half-way


def test_calibrate_refuses_a_name_none_of_its_files_has(tmp_path, capsys):
    static = _csv(tmp_path / "s.csv", ["F [nN]", "V [mV]"],
                  [np.array([0.0, 100.0, 200.0]), np.array([0.0, 118.3, 236.6])])
    rc, err = _run_error(capsys, ["calibrate", *PRESET, "--static", str(static), "--columns",
                                  "force=F [nN],voltage=V [mV],psd=P"])
    assert rc == 2 and "\n" not in err and "--columns names 'psd'" in err, err
    rc = main(["calibrate", *PRESET, "--static", str(static), "--columns",
               "force=F [nN],voltage=V [mV]", "--json"])
    assert rc == 0, capsys.readouterr().err


def _config_with_columns(tmp_path, table: str):
    from piezocantilever.config import write_config
    from piezocantilever import presets
    path = write_config(presets.prc400(), tmp_path / "lab.toml")
    path.write_text(path.read_text() + "\n[columns]\n" + table)
    return path


def test_a_config_s_columns_table_maps_every_command_s_files(tmp_path, signal_file, capsys):
    import json
    cfg = _config_with_columns(tmp_path, 'time = "t [ms]"\nforce = "F [nN]"\n'
                                         'load = "F [nN]"\nvoltage = "defl [mV]"\n')
    traj = _csv(tmp_path / "traj.csv", ["t [ms]", "F [nN]"],
                [np.array([0.0, 1.0, 2.0, 6.0]), np.array([0.0, 0.0, 100.0, 100.0])])
    out = tmp_path / "loop.csv"
    # no --columns: the config's table, each file taking the names it has
    doc = json.loads(_ok(capsys, ["loop", str(cfg), "--sample", "spring:5", "--trajectory",
                                  str(traj), "--duration", "0.005", "--out", str(out),
                                  "--json"]))
    assert doc["config"]["columns"]["force"] == "F [nN]"
    rec = pd.read_csv(out)
    expected = np.interp(rec["time_s"], [0.0, 1e-3, 2e-3, 6e-3], [0.0, 0.0, 1e-7, 1e-7])
    assert np.allclose(rec["desired_force_n"], expected, rtol=1e-9, atol=1e-20)
    run = tmp_path / "run.csv"
    _ok(capsys, ["simulate", str(cfg), "--force", f"{signal_file}:load", "--duration", "4e-3",
                 "--rate", "1e5", "--out", str(run)])
    t = pd.read_csv(run)["time_s"].to_numpy()
    assert np.allclose(pd.read_csv(run)["force_n"], 50e-9 * np.sin(2 * np.pi * 1e3 * t),
                       atol=2e-12)
    # a recording in ms and mV: estimate-force reads it through the same table
    t_ms = np.arange(400) * 1e-2
    rec_file = _csv(tmp_path / "rec.csv", ["t [ms]", "defl [mV]"],
                    [t_ms, 0.1 * np.ones_like(t_ms)])
    est = json.loads(_ok(capsys, ["estimate-force", str(cfg), "--data", str(rec_file),
                                  "--method", "inverse", "--json"]))
    assert est["config"]["columns"]["voltage"] == "defl [mV]"
    # a run that reads no file is not refused for the config's table
    _ok(capsys, ["loop", str(cfg), "--sample", "spring:5", "--trajectory", "step:1e-7",
                 "--duration", "0.004"])
    # the flag wins over the table
    rc, err = _run_error(capsys, ["loop", str(cfg), "--sample", "spring:5", "--trajectory",
                                  str(traj), "--duration", "0.004", "--columns",
                                  "time=t [ms],force=G [nN]"])
    assert rc == 2 and "G [nN]" in err


def test_a_columns_table_of_the_wrong_kind_is_refused(tmp_path, capsys):
    cfg = _config_with_columns(tmp_path, "time = 3\n")
    rc, err = _run_error(capsys, ["info", str(cfg)])
    assert rc == 2 and "[columns] must be a table of NAME = \"HEADER\"" in err


def _ok(capsys, argv) -> str:
    rc = main(argv)
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    return cap.out
