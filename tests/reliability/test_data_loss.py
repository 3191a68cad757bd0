"""No run destroys a file it was not asked to write: each case that once did,
run again, and the original bytes (or device, FIFO, link) checked to be intact."""

import os
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest

from piezocantilever.cli.main import main

ROOT = Path(__file__).resolve().parents[2]
P = ["--preset", "prc400"]
SIM = ["simulate", *P, "--duration", "1e-4", "--rate", "1e6"]


def _refused(argv, capsys, *match):
    capsys.readouterr()
    assert main([str(a) for a in argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    for m in match:
        assert m in err, err
    return err


@pytest.fixture
def recording(tmp_path):
    rec = tmp_path / "rec.csv"
    assert main([*SIM, "--force", "step:1e-7", "--out", str(rec)]) == 0
    return rec


def _intact(path: Path, before: bytes) -> None:
    assert path.is_file() and not path.is_symlink()
    assert path.read_bytes() == before


def test_estimate_force_output_equal_to_its_data(recording, capsys):
    before = recording.read_bytes()
    _refused(["estimate-force", *P, "--data", recording, "--out", recording], capsys,
             "also an input")
    _intact(recording, before)


def test_simulate_output_equal_to_its_config(tmp_path, capsys):
    cfg = tmp_path / "c.toml"
    cfg.write_text('preset = "prc400"\n')
    before = cfg.read_bytes()
    _refused(["simulate", cfg, "--duration", "1e-4", "--rate", "1e6", "--out", cfg], capsys,
             "must end in")
    _refused(["design", cfg, "--band", "1:1e3", "--out", cfg], capsys, "also an input")
    _intact(cfg, before)


def test_calibrate_output_equal_to_its_data(tmp_path, capsys):
    s = tmp_path / "s.toml"
    s.write_text("force,voltage\n0,0\n1e-7,1.2e-4\n2e-7,2.4e-4\n")
    before = s.read_bytes()
    _refused(["calibrate", *P, "--static", s, "--out", s], capsys, "also an input")
    _intact(s, before)


def test_simulate_output_equal_to_its_force_file(recording, capsys):
    before = recording.read_bytes()
    _refused([*SIM, "--force", f"{recording}:force", "--out", recording], capsys,
             "also an input")
    _intact(recording, before)


def test_npy_sidecar_of_the_data_is_an_input(tmp_path, capsys):
    rec = tmp_path / "rec.npy"
    assert main([*SIM, "--out", str(rec)]) == 0
    side = tmp_path / "rec.npy.json"
    before = side.read_bytes()
    other = tmp_path / "other.npy"
    os.link(side, tmp_path / "other.npy.json")  # the sidecar of the output is the input's
    _refused([*SIM, "--force", f"{rec}:force", "--out", other], capsys, "also an input")
    _intact(side, before)


@pytest.mark.parametrize("device", ["/dev/null", "/dev/full"])
def test_a_device_stays_a_device(device, capsys):
    if not os.path.exists(device):
        pytest.skip(f"no {device}")
    status = main([*SIM, "--out", device])
    err = capsys.readouterr().err
    assert status in (0, 2) and "Traceback" not in err
    if device == "/dev/full":
        assert status == 2 and "No space left" in err
    assert stat.S_ISCHR(os.stat(device).st_mode)


def test_a_fifo_is_refused_and_kept(tmp_path, capsys):
    fifo = tmp_path / "f.csv"
    os.mkfifo(fifo)
    _refused([*SIM, "--out", fifo], capsys, "FIFO")
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)


def test_a_fifo_as_input_is_named(tmp_path, capsys):
    fifo = tmp_path / "f.csv"
    os.mkfifo(fifo)
    _refused(["estimate-force", *P, "--data", fifo], capsys, "not a regular file")


def test_a_symlink_is_kept_and_its_target_written(tmp_path, capsys):
    target, link = tmp_path / "target.csv", tmp_path / "link.csv"
    target.write_text("old\n")
    link.symlink_to(target)
    assert main([*SIM, "--out", str(link)]) == 0
    assert link.is_symlink() and os.readlink(link) == str(target)
    assert target.read_text().startswith("time_s,")


def test_a_symlink_to_an_input_is_refused(recording, capsys):
    link = recording.with_name("link.csv")
    link.symlink_to(recording)
    before = recording.read_bytes()
    _refused(["estimate-force", *P, "--data", recording, "--out", link], capsys,
             "also an input")
    assert link.is_symlink()
    _intact(recording, before)


def test_a_read_only_file_is_refused(tmp_path, capsys):
    out = tmp_path / "o.csv"
    out.write_text("keep\n")
    out.chmod(0o444)
    _refused([*SIM, "--out", out], capsys, "read-only")
    _intact(out, b"keep\n")


@pytest.mark.parametrize("command", [
    SIM,
    ["loop", *P, "--sample", "spring:5", "--trajectory", "step:1e-7", "--duration", "0.005"],
    ["sweep", *P, "--vary", "thickness=3um,4um"],
    ["frf", *P, "--freq", "1e3"],
    ["noise", *P, "--band", "1:1e3"],
    ["modes", *P],
])
@pytest.mark.parametrize("plot, match", [("p.xyz", "not a figure format"),
                                         ("f.txt/p.png", "is a file, not a folder")])
def test_a_bad_plot_leaves_the_earlier_output(tmp_path, capsys, command, plot, match):
    out = tmp_path / "o.csv"
    out.write_text("earlier\n")
    (tmp_path / "f.txt").write_text("a file\n")
    _refused([*command, "--out", out, "--plot", tmp_path / plot], capsys, match)
    _intact(out, b"earlier\n")


def test_a_bad_plot_leaves_calibrate_output(tmp_path, capsys):
    s = tmp_path / "s.csv"
    s.write_text("force,voltage\n0,0\n1e-7,1.2e-4\n2e-7,2.4e-4\n")
    out = tmp_path / "o.toml"
    out.write_text("earlier\n")
    _refused(["calibrate", *P, "--static", s, "--out", out, "--plot", tmp_path / "p.xyz"],
             capsys, "not a figure format")
    _intact(out, b"earlier\n")


def test_a_failure_after_writing_leaves_every_output(tmp_path, capsys, monkeypatch):
    # the figure fails while being drawn, after the CSV was staged: neither appears
    out, png = tmp_path / "o.csv", tmp_path / "p.png"
    out.write_text("earlier\n")
    import piezocantilever.plotting as plotting

    def broken(fig, path):
        Path(path).write_bytes(b"half")
        raise OSError(28, "No space left on device")
    monkeypatch.setattr(plotting, "save_figure", broken)
    assert main([*SIM, "--out", str(out), "--plot", str(png)]) == 2
    _intact(out, b"earlier\n")
    assert not png.exists()
    assert not [p for p in tmp_path.iterdir() if ".part" in p.name]


def test_npy_output_keeps_the_users_json(tmp_path, capsys):
    user = tmp_path / "o.json"
    user.write_text('{"mine": true}\n')
    assert main([*SIM, "--out", str(tmp_path / "o.npy")]) == 0
    _intact(user, b'{"mine": true}\n')
    assert (tmp_path / "o.npy.json").is_file()


def test_a_read_only_sidecar_is_refused(tmp_path, capsys):
    side = tmp_path / "o.npy.json"
    side.write_text("keep\n")
    side.chmod(0o444)
    _refused([*SIM, "--out", tmp_path / "o.npy"], capsys, "read-only")
    _intact(side, b"keep\n")
    assert not (tmp_path / "o.npy").exists()


def test_a_stream_larger_than_the_disk_is_refused_up_front(tmp_path, capsys):
    started = time.perf_counter()
    _refused(["simulate", *P, "--out", tmp_path / "o.npy", "--duration", "1e4", "--rate",
              "1e7"], capsys, "--out", "free")
    _refused(["simulate", *P, "--out", tmp_path / "o.h5", "--duration", "1e6", "--rate",
              "1e7"], capsys, "--duration", "samples")
    _refused(["simulate", *P, "--out", tmp_path / "o.h5", "--duration", "1e300", "--rate",
              "1e7"], capsys, "--duration", "samples")
    assert time.perf_counter() - started < 30
    assert list(tmp_path.iterdir()) == []


def test_calibrate_and_design_keep_the_noise_table(tmp_path, capsys):
    from piezocantilever.config import load_noise_table
    cfg = tmp_path / "c.toml"
    cfg.write_text('preset = "prc400"\n[noise]\ntemperature = "310 K"\nhooge_alpha = 1e-6\n'
                   'carrier_count = 1e9\n')
    s = tmp_path / "s.csv"
    s.write_text("force,voltage\n0,0\n1e-7,1.2e-4\n2e-7,2.4e-4\n")
    assert main(["calibrate", str(cfg), "--static", str(s), "--out",
                 str(tmp_path / "fit.toml")]) == 0
    assert main(["design", str(cfg), "--band", "1:1e3", "--starts", "1", "--out",
                 str(tmp_path / "opt.toml")]) == 0
    for name in ("fit.toml", "opt.toml"):
        assert load_noise_table(tmp_path / name) == load_noise_table(cfg)


def test_characterize_failure_leaves_the_folder(tmp_path, capsys):
    ch = tmp_path / "ch"
    ch.mkdir()
    (ch / "fit.csv").write_text("earlier\n")
    (ch / "force_indentation.png").mkdir()  # the figure cannot be written
    main(["characterize", *P, "--sample", "spring:5", "--protocol", "staircase:0:3e-7:3",
          "--duration", "0.03", "--out", str(ch)])
    assert (ch / "fit.csv").read_bytes() == b"earlier\n"


def test_sigterm_leaves_no_staged_file(tmp_path):
    out = tmp_path / "results"
    out.mkdir()
    (out / "summary.json").write_text("earlier\n")
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    p = subprocess.Popen([sys.executable, "-m", "piezocantilever.cli.main", "reproduce",
                          "--out", str(out), "--quick", "--only", "fig6", "convergence"],
                         env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not any(".part" in q.name for q in out.iterdir()):
        time.sleep(0.05)
    p.send_signal(signal.SIGTERM)
    try:
        _, err = p.communicate(timeout=60)
    except subprocess.TimeoutExpired:  # a hang: fail, and leave no process behind
        p.kill()
        p.communicate()
        pytest.fail("the terminated run did not end within 60 s")
    assert p.returncode == 130 and "Traceback" not in err
    assert sorted(q.name for q in tmp_path.iterdir()) == ["results"]
    assert sorted(q.name for q in out.iterdir()) == ["summary.json"]
    assert (out / "summary.json").read_text() == "earlier\n"
