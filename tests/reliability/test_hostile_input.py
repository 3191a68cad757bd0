"""Hostile command lines that once crashed, hung or gave a wrong result with exit 0:
each is now refused in one line (exit 2, no traceback) quickly, or answered right."""

import json
import os
import time
from pathlib import Path

import numpy as np
import pytest

from piezocantilever.cli.main import main

P = ["--preset", "prc400"]
SIM = ["simulate", *P, "--duration", "1e-4", "--rate", "1e6"]
LOOP = ["loop", *P, "--sample", "spring:5", "--trajectory", "step:1e-7"]
LONG = "x" * 10_000


def _files(tmp: Path) -> dict:
    (tmp / "f.txt").write_text("a file\n")
    (tmp / "adir").mkdir(exist_ok=True)
    (tmp / "latin1.csv").write_bytes("time,voltage\n0,1\n1e-6,2\n# caf\xe9\n".encode("latin-1"))
    (tmp / "binary.csv").write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00")
    (tmp / "nan.csv").write_text("time,voltage\n" + "".join(f"{k * 1e-6},nan\n"
                                                            for k in range(50)))
    (tmp / "const.csv").write_text("force,voltage\n" + "".join(f"{k * 1e-8},1e-3\n"
                                                               for k in range(5)))
    (tmp / "static.csv").write_text("force,voltage\n0,0\n1e-7,1.2e-4\n2e-7,2.4e-4\n")
    (tmp / "bad_noise.toml").write_text('preset = "prc400"\n[noise]\ntemperature = "300 m"\n')
    (tmp / "bomb.toml").write_text('preset = "prc400"\n[cantilever]\nlength = "9**9**9 um"\n')
    (tmp / "huge.toml").write_text('preset = "prc400"\n[cantilever]\nlength = "10**400 um"\n')
    (tmp / "digits.toml").write_text('preset = "prc400"\n[bridge]\nactive_arms = '
                                     + "9" * 400 + "\n")
    (tmp / "modes.toml").write_text('preset = "prc400"\n[noise]\nmodes = 1000000\n')
    return {"tmp": tmp}


# (argv, words the one-line message must hold); {t} is the test's folder
CASES = [
    # sizes: refused from the flags, before allocating
    (["modes", *P, "--modes", "10000"], ["--modes", "more than 200"]),
    (["sensitivity", *P, "--modes", "10000"], ["--modes", "more than 200"]),
    (["frf", *P, "--modes", "1000000000", "--freq", "1e3"], ["more than 200"]),
    (["noise", *P, "--band", "1:1e3", "--modes", "1000000000"], ["--modes"]),
    (["noise", "{t}/modes.toml", "--band", "1:1e3"], ["noise.modes"]),
    ([*LOOP, "--duration", "1e12"], ["--duration", "memory"]),
    ([*LOOP, "--duration", "1e4"], ["--duration", "memory"]),
    ([*LOOP, "--duration", "1e300"], ["--duration"]),
    ([*LOOP, "--duration", "0.01", "--plant-modes", "1000000"], ["--plant-modes", "more than"]),
    (["characterize", *P, "--sample", "spring:5", "--duration", "1e12", "--out", "{t}/c"],
     ["--duration"]),
    (["sweep", *P, "--vary", "thickness=2um:5um:1000000000"], ["--vary", "memory"]),
    (["sweep", *P, "--vary", "thickness=2um:5um:3", "--frequencies", "1e9"],
     ["--frequencies", "not a whole number"]),
    (["sweep", *P, "--vary", "thickness=2um:5um:99999", "--vary", "end=50um:100um:99999"],
     ["designs"]),
    (["estimate-force", *P, "--data", "{t}/nan.csv", "--modes", "500"], ["--modes", "more than"]),
    (["simulate", *P, "--out", "{t}/o.h5", "--duration", "1e300", "--rate", "1e6"],
     ["--duration", "samples"]),
    (["simulate", *P, "--out", "{t}/o.h5", "--duration", "1e12", "--rate", "1e6"],
     ["--duration"]),
    (["simulate", *P, "--duration", "100", "--rate", "1e7"], ["--duration", "memory"]),
    # operating-system refusals, named
    (["info", "{t}/adir"], ["is a folder"]),
    (["info", "/dev/null"], ["not a regular file"]),
    (["estimate-force", *P, "--data", "{t}/adir"], ["is a folder"]),
    (["estimate-force", *P, "--data", "/dev/null"], ["not a regular file"]),
    (["estimate-force", *P, "--data", "{t}/missing.csv"], ["does not exist"]),
    (["estimate-force", *P, "--data", "{t}/binary.csv"], ["binary.csv", "binary"]),
    (["estimate-force", *P, "--data", "{t}/latin1.csv"], ["latin1.csv", "UTF-8"]),
    ([*SIM, "--out", "{t}/f.txt/o.csv"], ["--out", "is a file"]),
    ([*SIM, "--out", "{t}/adir"], ["--out", "is a folder"]),
    ([*SIM, "--out", ""], ["--out is empty"]),
    ([*SIM, "--out", "{t}/" + "n" * 300 + ".csv"], ["--out", "longer than"]),
    (["reproduce", "--out", "{t}/f.txt/r"], ["--out", "is a file"]),
    ([*SIM, "--out", "/proc/o.csv"], ["--out /proc/o.csv"]),
    # unit strings: bounded, and never echoed whole
    (["info", "{t}/bomb.toml"], ["cantilever.length"]),
    (["info", "{t}/huge.toml"], ["cantilever.length"]),
    (["info", "{t}/digits.toml"], ["bridge.active_arms"]),
    (["noise", *P, "--band", "1:1e3", "--temperature", "9**9**9 K"], ["--temperature"]),
    (["noise", *P, "--band", "1:1e3", "--temperature", "(300 K"], ["--temperature"]),
    (["noise", *P, "--band", "1:1e3", "--temperature", "."], ["--temperature"]),
    (["noise", *P, "--band", "1:1e3", "--temperature", LONG], ["--temperature", "longer"]),
    (["noise", *P, "--band", "0/0:1"], ["--band"]),
    (["noise", *P, "--band", "1:1e300"], ["--band", "above mode"]),
    (["noise", "{t}/bad_noise.toml", "--band", "1:1e3"], ["noise.temperature"]),
    (["calibrate", *P, "--static", "{t}/static.csv", "--units", "force=9**9**9 nN"],
     ["force"]),
    (["calibrate", *P, "--static", "{t}/static.csv", "--units", "forec=nN"], ["'forec'"]),
    (["calibrate", *P, "--static", "{t}/static.csv", "--units", LONG], ["--units"]),
    (["sweep", *P, "--vary", "thickness=10**400 um"], ["--vary thickness"]),
    (["sweep", *P, "--vary", "thickness=" + LONG], ["--vary"]),
    (["design", *P, "--band", "1:1e3", "--constraint", "f1>=2**1024 Hz"], ["constraint f1"]),
    (["design", *P, "--band", "1:1e3", "--starts", "100000"], ["--starts"]),
    # wrong results with exit 0, now refused
    ([*LOOP, "--duration", "0.01", "--metrics-start", "5"], ["--metrics-start"]),
    ([*LOOP, "--duration", "0.01", "--metrics-start", "nan"], ["--metrics-start"]),
    (["estimate-force", *P, "--data", "{t}/nan.csv"], ["every voltage is NaN"]),
    (["frf", *P, "--model", "exact", "--freq", "1e300", "--json"], ["--freq", "1e+300"]),
    (["sweep", *P, "--vary", "thickness=3um,4um", "--scheduler", "tcp://127.0.0.1:1",
      "--chunk", "0"], ["--chunk"]),
]


@pytest.mark.parametrize("argv, words", CASES, ids=[" ".join(c[0])[:70] for c in CASES])
def test_refused_in_one_line(tmp_path, capsys, argv, words):
    t = _files(tmp_path)["tmp"]
    argv = [a.replace("{t}", str(t)) for a in argv]
    started = time.perf_counter()
    assert main(argv) == 2
    assert time.perf_counter() - started < 20
    captured = capsys.readouterr()
    assert captured.out == ""
    err = captured.err.strip().splitlines()
    assert err, "no message"
    line = err[-1]
    assert "Traceback" not in captured.err and len(line) < 600, line
    assert "np.float64(" not in line and ".part" not in line, line
    for w in words:
        assert w in line, line


def test_a_utf8_bom_is_accepted(tmp_path, capsys):
    cfg = tmp_path / "c.toml"
    cfg.write_bytes('\ufeffpreset = "prc400"\n'.encode("utf-8"))
    rec = tmp_path / "r.csv"
    t = np.arange(200) * 1e-6
    rec.write_bytes(("\ufefftime,voltage\n" + "".join(f"{a},{1.18e-4}\n" for a in t))
                    .encode("utf-8"))
    assert main(["estimate-force", str(cfg), "--data", str(rec), "--modes", "1",
                 "--json"]) == 0
    json.loads(capsys.readouterr().out)


def test_an_unreadable_file_is_named(tmp_path, capsys, monkeypatch):
    # root reads a mode-000 file, so the refusal is simulated at the read
    rec = tmp_path / "r.csv"
    rec.write_text("time,voltage\n0,0\n1e-6,0\n")
    real = Path.read_bytes

    def denied(self):
        if self == rec:
            raise PermissionError(13, "Permission denied", str(self))
        return real(self)
    monkeypatch.setattr(Path, "read_bytes", denied)
    assert main(["estimate-force", *P, "--data", str(rec)]) == 2
    err = capsys.readouterr().err
    assert "r.csv" in err and "Permission denied" in err and "Traceback" not in err


def test_a_missing_dask_names_the_extra(monkeypatch, capsys):
    import sys
    monkeypatch.setitem(sys.modules, "distributed", None)
    assert main(["sweep", *P, "--vary", "thickness=3um,4um", "--scheduler",
                 "tcp://127.0.0.1:1"]) == 2
    assert "piezocantilever[dask]" in capsys.readouterr().err


def test_constant_voltage_gives_strict_json_with_flags(tmp_path, capsys):
    _files(tmp_path)
    status = main(["calibrate", *P, "--static", str(tmp_path / "const.csv"), "--json"])
    out = capsys.readouterr()
    if status == 2:  # refused in one line: also an answer
        assert out.err.count("\n") == 1
        return
    doc = json.loads(out.out, parse_constant=lambda c: pytest.fail(f"{c} in JSON"))
    assert all(doc_path for doc_path in doc.get("non_finite", []))


def test_messages_quote_long_values_shortened(capsys):
    assert main(["noise", *P, "--band", "1:1e3", "--hooge-alpha", LONG]) == 2
    assert len(capsys.readouterr().err) < 600


def test_no_output_is_written_by_a_refused_run(tmp_path, capsys):
    out = tmp_path / "o.csv"
    assert main([*LOOP, "--duration", "1e12", "--out", str(out)]) == 2
    assert main(["sweep", *P, "--vary", "thickness=2um:5um:1000000000", "--out",
                 str(out)]) == 2
    assert list(tmp_path.iterdir()) == []


def test_json_never_holds_nan(tmp_path, capsys):
    # a run whose figures are not finite reports null with the key named
    from piezocantilever.cli.common import emit_json
    emit_json({"rms_error_n": float("nan"), "peak": [1.0, float("inf")]})
    doc = json.loads(capsys.readouterr().out, parse_constant=lambda c: pytest.fail(c))
    assert doc["rms_error_n"] is None and sorted(doc["non_finite"]) == ["peak[1]",
                                                                        "rms_error_n"]


@pytest.mark.slow
def test_stdin_is_not_read(tmp_path):
    # no command waits on a terminal: run with stdin closed
    import subprocess
    import sys
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[2] / "src"))
    p = subprocess.run([sys.executable, "-m", "piezocantilever.cli.main", "info", *P],
                       stdin=subprocess.DEVNULL, capture_output=True, text=True, env=env,
                       timeout=60)
    assert p.returncode == 0


@pytest.mark.parametrize("flag", ["--amplifier-voltage-noise", "--carrier-count", "--doping",
                                  "--temperature", "--base-acceleration-noise"])
def test_noise_flags_beyond_the_model_are_refused(flag, capsys):
    # found by the battery: 1e300 V/sqrt(Hz) overflowed inside the noise formulas
    assert main(["noise", *P, "--band", "1:1e3", flag, "1e300"]) == 2
    err = capsys.readouterr().err
    assert flag in err and "beyond what the model holds" in err and "Traceback" not in err


def test_estimator_work_is_bounded_before_running(tmp_path, capsys):
    # a recording just past the work budget at 40 modes is refused before it is estimated
    from piezocantilever.cli.estimate_force import MAX_WORK
    n = int(MAX_WORK / (2 * 40 + 2) ** 2) + 1000
    rec = tmp_path / "long.npy"
    assert main(["simulate", *P, "--modes", "1", "--duration", str(n * 1e-6), "--rate", "1e6",
                 "--out", str(rec)]) == 0
    capsys.readouterr()
    started = time.perf_counter()
    assert main(["estimate-force", *P, "--data", str(rec), "--modes", "40"]) == 2
    assert time.perf_counter() - started < 20
    assert "--modes 40" in capsys.readouterr().err
