"""Recorded data: the record reader's checks (one line naming file, row, column and rule),
units, missing voltages, the Nyquist warning, the simulate -> estimate-force chain."""

import json
import warnings

import numpy as np
import pytest

from piezocantilever.cli.main import main
from piezocantilever.estimation import NyquistWarning, make_estimator
from piezocantilever.errors import InputError
from piezocantilever.estimation.recorded import RECORDING, estimate_from_file, read_recording
from piezocantilever.io import Column, Schema, read_table, write_csv

DT = 1e-6


def _write(path, cols, header=None):
    write_csv(path, cols)
    return path


def _read(path, schema=RECORDING):
    return read_table(path, schema).columns


@pytest.fixture
def good(tmp_path, sensor, static_volts_per_newton):
    n = 2000
    t = np.arange(n) * DT
    F = np.where(t > 5e-4, 60e-9, 0.0)
    return _write(tmp_path / "run.csv", {"time": t, "voltage": static_volts_per_newton * F,
                                         "base_position": np.zeros(n)}), F


def test_units_are_converted(tmp_path, good, sensor):
    path, F = good
    cols = _read(path)
    mv = _write(tmp_path / "mv.csv", {"time": cols["time"] * 1e6, "voltage": cols["voltage"] * 1e3,
                                      "base_position": cols["base_position"] * 1e9})
    rec = read_recording(mv, units="time=us,voltage=mV,base_position=nm")
    np.testing.assert_allclose(rec.voltage, cols["voltage"], rtol=1e-9)
    assert rec.dt == pytest.approx(DT)
    _, res = estimate_from_file(mv, sensor, method="inverse",
                                units="time=us,voltage=mV,base_position=nm")
    assert res.force[-1] == pytest.approx(60e-9, rel=1e-4)


@pytest.mark.parametrize("cols,match", [
    ({"t": [0, 1e-6, 2e-6], "voltage": [0, 0, 0]}, r"missing column\(s\) time; the file has t"),
    ({"time": [0, 1e-6, 2e-6], "volts": [0, 0, 0]}, r"missing column\(s\) voltage;"),
    ({"time": [0, 2e-6, 1e-6], "voltage": [0, 0, 0]},
     r"data row 3 \(t = .*\) goes back in time; time must increase"),
    ({"time": [0, 1e-6, 3e-6, 4e-6], "voltage": [0, 0, 0, 0]},
     r"data row 3 follows a gap of .* \(1 sample missing\?\)"),
    ({"time": [0.0], "voltage": [0.0]}, r"has 1 data row; recording files need at least 2"),
    ({"time": [0, 1e-6, 2e-6], "voltage": [0, np.inf, 0]},
     r"data row 2, column 'voltage': an infinite voltage"),
    ({"time": [0, 1e-6, 2e-6], "voltage": [0, 0, 0], "base_position": [0, np.nan, 0]},
     r"data row 2, column 'base_position': the base is NaN or empty"),
])
def test_bad_files_are_refused(tmp_path, cols, match):
    p = _write(tmp_path / "bad.csv", {k: np.asarray(v, float) for k, v in cols.items()})
    with pytest.raises(InputError, match=match) as err:
        read_recording(p)
    assert "\n" not in str(err.value) and "bad.csv" in str(err.value)


def test_empty_file(tmp_path):
    p = tmp_path / "empty.csv"
    p.write_text("")
    with pytest.raises(ValueError, match="empty"):
        read_recording(p)


@pytest.mark.parametrize("units,match", [
    ("voltage=nm", r"dimension \[length\], expected V"),
    ("voltage", r"must read COLUMN=UNIT"),
    ("speed=nN", r"names 'speed', which recording files do not have"),
    ("base_acceleration=m/s^2", r"does not have"),
])
def test_bad_units(good, units, match):
    with pytest.raises(ValueError, match=match):
        read_recording(good[0], units=units)


def test_nan_rows_kalman_skips_others_refuse(tmp_path, good, sensor):
    cols = dict(_read(good[0]))
    cols["voltage"] = cols["voltage"].copy()
    cols["voltage"][[10, 11, 500]] = np.nan
    p = _write(tmp_path / "nan.csv", cols)
    rec, res = estimate_from_file(p, sensor, method="kalman")
    assert rec.nan_rows.tolist() == [11, 12, 501]  # 1-based data rows
    assert np.all(np.isfinite(res.force))
    with pytest.raises(InputError, match=r"data rows 11, 12, 501 hold no voltage"):
        estimate_from_file(p, sensor, method="inverse")


def test_nyquist_warning_names_the_numbers(sensor):
    with warnings.catch_warnings():
        warnings.simplefilter("error", NyquistWarning)
        with pytest.raises(NyquistWarning, match=r"including the first mode"):
            make_estimator("kalman", sensor, dt=4e-5, n_modes=2, bandwidth_hz=2e3)


def test_nyquist_rule_is_one_and_points_at_the_caller(sensor):
    """Only a first mode above Nyquist warns (a higher one is exact in the ZOH
    model), the same for every estimator and so for the loop and the export;
    the warning names this file, the user's call."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", NyquistWarning)
        for method in ("kalman", "inverse", "lpm", "observer"):
            make_estimator(method, sensor, dt=1e-5, n_modes=4,  # mode 2 above: silent
                           **({"voltage_bound": 1e-5} if method == "observer" else {}))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", NyquistWarning)
        make_estimator("kalman", sensor, dt=4e-5, n_modes=2, bandwidth_hz=2e3)
    assert [w.filename for w in caught] == [__file__]


def test_simulate_output_is_a_valid_input(tmp_path, capsys):
    run = tmp_path / "sim.csv"
    out = tmp_path / "force.csv"
    assert main(["simulate", "--preset", "prc400", "--force", "step:1e-7:2e-4",
                 "--base", "sine:2e-9:25e3", "--duration", "1e-3", "--rate", "1e6",
                 "--out", str(run)]) == 0
    capsys.readouterr()
    assert main(["estimate-force", "--preset", "prc400", "--data", str(run), "--method",
                 "kalman", "--out", str(out), "--plot", str(tmp_path / "f.png"), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["method"] == "kalman" and summary["samples"] == 1001
    sim = _read(run)
    table = read_table(out, Schema("force", (Column("time", "s"), Column("force", "N"),
                                             Column("force_std", "N"))))
    assert table.attrs["header"] == ["time_s", "force_n", "force_std_n"]
    assert np.max(np.abs(table["force"] - sim["force"])[-300:]) < 5e-9
    assert (tmp_path / "f.png").stat().st_size > 0


def test_cli_bad_input_exits_2(tmp_path, capsys):
    p = tmp_path / "bad.csv"
    p.write_text("time,volts\n0,0\n1e-6,0\n")
    assert main(["estimate-force", "--preset", "prc400", "--data", str(p), "--out",
                 str(tmp_path / "o.csv")]) == 2
    assert "missing column(s) voltage" in capsys.readouterr().err
    assert not (tmp_path / "o.csv").exists()
