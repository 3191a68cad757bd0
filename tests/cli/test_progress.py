"""Progress bars: on a terminal's stderr during long work, silent under --json and
off a terminal (stdout always stays clean)."""

import os
import select
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _run_on_a_terminal(argv, cwd):
    """(status, stdout, what the terminal on stderr showed)."""
    import fcntl
    import struct
    import termios
    master, slave = os.openpty()
    # a terminal of 30 rows and 100 columns (a new pseudo-terminal has no size)
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 30, 100, 0, 0))
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"), COLUMNS="100")
    p = subprocess.Popen([sys.executable, "-m", "piezocantilever.cli.main", *argv], cwd=cwd,
                         env=env, stdout=subprocess.PIPE, stderr=slave, stdin=subprocess.DEVNULL)
    os.close(slave)
    shown = b""
    while True:
        ready, _, _ = select.select([master], [], [], 0.2)
        if ready:
            try:
                chunk = os.read(master, 65536)
            except OSError:
                break
            if not chunk:
                break
            shown += chunk
        elif p.poll() is not None:
            break
    out = p.stdout.read().decode()
    p.wait(timeout=120)
    os.close(master)
    return p.returncode, out, shown.decode(errors="replace")


STREAM = ["simulate", "--preset", "prc400", "--modes", "2", "--duration", "0.2", "--rate",
          "10e6", "--out", "o.npy"]


@pytest.mark.skipif(not hasattr(os, "openpty"), reason="needs a pseudo-terminal")
def test_a_streamed_simulation_shows_a_bar(tmp_path):
    status, out, shown = _run_on_a_terminal(STREAM, tmp_path)
    assert status == 0
    assert "simulate:" in shown and "sample/s" in shown and "%|" in shown


@pytest.mark.skipif(not hasattr(os, "openpty"), reason="needs a pseudo-terminal")
def test_json_silences_the_bar(tmp_path):
    status, out, shown = _run_on_a_terminal(STREAM + ["--json"], tmp_path)
    assert status == 0 and out.count("\n") == 1
    assert "%" not in shown


@pytest.mark.skipif(not hasattr(os, "openpty"), reason="needs a pseudo-terminal")
def test_reproduce_and_sweep_show_bars(tmp_path):
    _, _, shown = _run_on_a_terminal(["reproduce", "--out", "r", "--quick", "--only", "bode"],
                                     tmp_path)
    assert "reproduce" in shown and "study" in shown
    _, _, shown = _run_on_a_terminal(["sweep", "--preset", "prc400", "--vary",
                                      "thickness=2um:5um:200", "--vary",
                                      "end=50um:200um:400"], tmp_path)
    assert "sweep" in shown and "design" in shown


def test_off_a_terminal_nothing_but_the_files_written(tmp_path):
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    p = subprocess.run([sys.executable, "-m", "piezocantilever.cli.main", *STREAM], cwd=tmp_path,
                       env=env, capture_output=True, text=True, timeout=120)
    assert p.returncode == 0
    assert p.stderr.splitlines() == ["wrote o.npy"]


@pytest.mark.skipif(not hasattr(os, "openpty"), reason="needs a pseudo-terminal")
def test_design_and_calibrate_show_bars(tmp_path):
    status, _, shown = _run_on_a_terminal(["design", "--preset", "prc400", "--band", "1:1e3",
                                           "--starts", "2"], tmp_path)
    assert status == 0 and "design:" in shown and "start" in shown
    freqs = [f"{f:.6g}" for f in (20e3, 25e3, 28e3, 29e3, 30e3, 31e3, 32e3, 35e3, 40e3)]
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    subprocess.run([sys.executable, "-m", "piezocantilever.cli.main", "frf", "--preset",
                    "prc400", "--input", "base-acceleration", "--freq", *freqs, "--out",
                    "frf.csv"], cwd=tmp_path, env=env, check=True, capture_output=True)
    status, _, shown = _run_on_a_terminal(["calibrate", "--preset", "prc400", "--frf",
                                           "frf.csv", "--fit", "thickness,q1"], tmp_path)
    assert status == 0 and "calibrate:" in shown and "evaluation" in shown
    status, out, shown = _run_on_a_terminal(["calibrate", "--preset", "prc400", "--frf",
                                             "frf.csv", "--fit", "thickness,q1", "--json"],
                                            tmp_path)
    assert status == 0 and out.count("\n") == 1 and "evaluation" not in shown


@pytest.mark.skipif(not hasattr(os, "openpty"), reason="needs a pseudo-terminal")
def test_a_batch_shows_curves_per_second_and_the_time_left(tmp_path):
    import numpy as np
    d = tmp_path / "d"
    d.mkdir()
    a = np.concatenate([np.linspace(0, 4e-6, 100), np.linspace(4e-6, 0, 100)])
    f = 1e-9 * np.maximum(a - 2e-6, 0) / 1e-6
    for i in range(3):
        np.savetxt(d / f"c{i}.csv", np.column_stack([f, a]), delimiter=",",
                   header="force_n,base_position_m", comments="", fmt="%.17g")
    status, _, shown = _run_on_a_terminal(["characterize", "--data", "d", "--model", "spring",
                                           "--spring-constant", "0.02", "--out", "o"],
                                          tmp_path)
    assert status == 0
    assert "characterize:" in shown and "curve/s" in shown and "<" in shown  # rate, ETA
