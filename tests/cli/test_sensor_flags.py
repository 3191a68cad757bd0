"""simulate --noise/--seed, estimate-force's noise flags, and a short streamed run drawn."""

import json
import math

import numpy as np
import pandas as pd
import pytest

from piezocantilever.cli.main import main
from piezocantilever.readout.noise import BOLTZMANN

K = BOLTZMANN


def run_json(capsys, *argv):
    assert main([str(a) for a in argv]) == 0
    return json.loads(capsys.readouterr().out)


def test_simulate_noise_has_the_johnson_variance_and_follows_the_seed(tmp_path, capsys):
    """White Johnson noise of the 800 ohm bridge over the Nyquist band fs/2:
    var = 4 k_B T R fs / 2 (Nyquist 1928); the thermomechanical part of the
    prc400 at 300 K is far below it."""
    rate = 10e6
    paths = [tmp_path / f"r{i}.csv" for i in range(3)]
    for p, seed in zip(paths, (1, 1, 2)):
        run_json(capsys, "simulate", "--preset", "prc400", "--duration", "4 ms", "--rate",
                 "10 MHz", "--noise", "--seed", seed, "--out", p, "--json")
    v = [pd.read_csv(p)["voltage_v"].to_numpy() for p in paths]
    expected = math.sqrt(4 * K * 300 * 800 * rate / 2)
    assert np.std(v[0]) == pytest.approx(expected, rel=0.02)
    assert np.array_equal(v[0], v[1]) and not np.array_equal(v[0], v[2])


def test_simulate_noise_follows_the_config_s_temperature(tmp_path, capsys):
    cfg = tmp_path / "hot.toml"
    cfg.write_text('preset = "prc400"\n[noise]\ntemperature = "600 K"\n')
    run_json(capsys, "simulate", cfg, "--duration", "4 ms", "--rate", "10 MHz", "--noise",
             "--out", tmp_path / "r.csv", "--json")
    v = pd.read_csv(tmp_path / "r.csv")["voltage_v"].to_numpy()
    assert np.std(v) == pytest.approx(math.sqrt(4 * K * 600 * 800 * 5e6), rel=0.02)


def test_a_short_streamed_run_can_be_drawn(tmp_path, capsys):
    d = run_json(capsys, "simulate", "--preset", "prc400", "--duration", "1e-5", "--rate",
                 "1e7", "--out", tmp_path / "r.h5", "--plot", tmp_path / "r.png", "--json")
    assert d["samples"] == 101 and (tmp_path / "r.png").stat().st_size > 0
    import h5py
    with h5py.File(tmp_path / "r.h5") as f:
        assert f["time"].shape == (101,) and f["voltage"].attrs.get("unit", "V") == "V"


def test_estimate_force_assumes_the_config_s_noise_or_the_flags(tmp_path, capsys):
    cfg = tmp_path / "c.toml"
    cfg.write_text('preset = "prc400"\n[noise]\ntemperature = "400 K"\n'
                   'amplifier_voltage_noise = "3 nV/Hz^0.5"\n'
                   'base_displacement_noise = "1 pm/Hz^0.5"\n')
    run_json(capsys, "simulate", "--preset", "prc400", "--modes", "2", "--force", "step:1e-7",
             "--base", "sine:1 nm:20 kHz", "--duration", "1e-3", "--rate", "2e6",
             "--out", tmp_path / "r.csv", "--json")
    d = run_json(capsys, "estimate-force", cfg, "--data", tmp_path / "r.csv", "--modes", "2",
                 "--base-column", "position", "--json")
    # sqrt(4 k T R + e_n^2) for the gain-1 bridge; 1 pm/rtHz over fs/2 = 1 MHz per sample
    assert d["assumed_voltage_noise_density"] == pytest.approx(
        math.sqrt(4 * K * 400 * 800 + 9e-18), rel=1e-12)
    assert d["assumed_base_noise_std"] == pytest.approx(1e-12 * math.sqrt(1e6), rel=1e-12)
    d = run_json(capsys, "estimate-force", cfg, "--data", tmp_path / "r.csv", "--modes", "2",
                 "--voltage-noise-density", "10 nV/Hz^0.5", "--base-noise-std", "1e-10",
                 "--json")
    assert d["assumed_voltage_noise_density"] == pytest.approx(1e-8)
    assert d["assumed_base_noise_std"] == pytest.approx(1e-10)
    assert main(["estimate-force", str(cfg), "--data", str(tmp_path / "r.csv"), "--method",
                 "inverse", "--voltage-noise-density", "1e-8"]) == 2
    assert "--method inverse takes none" in capsys.readouterr().err


def test_characterize_names_what_it_wrote(tmp_path, capsys):
    out = tmp_path / "char"
    assert main(["characterize", "--preset", "prc400", "--sample", "kelvin-voigt:5:2e-4",
                 "--protocol", "sine:150 nN:1 kHz:250 nN", "--duration", "0.03", "--out",
                 str(out), "--json"]) == 0
    cap = capsys.readouterr()
    for name in ("probing.csv", "fit.csv", "identification.json", "force_indentation.png"):
        assert f"wrote {out / name}" in cap.err
    doc = json.loads(cap.out)
    notes = " ".join(doc.get("notes", []))
    inflation = doc["quality"]["uncertainty_inflation"]
    if "inflated by" in notes:  # the note states the factor the JSON carries
        assert f"inflated by {inflation:.3g}" in notes


def test_print_model_is_one_line():
    from piezocantilever import presets
    from piezocantilever.models import dpm
    m = dpm(presets.prc400(), 4)
    assert "\n" not in repr(m) and "DPM-4" in repr(m) and "8 states" in repr(m)
    assert "\n" not in repr(m.realization)
