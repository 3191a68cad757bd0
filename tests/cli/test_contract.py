"""One command line: one vocabulary of flags, strict snake_case JSON, CSV that
pandas loads as it is, and every file one command writes read by the next."""

import argparse
import json
import re

import numpy as np
import pandas as pd
import pytest

from piezocantilever.cli.main import build_parser, main
from piezocantilever.config import NOISE_KEYS

KEY = re.compile(r"^[a-z][a-z0-9_]*$")
# commands whose data is one file (or a table on stdout): --out, --plot, --json
DATA = ("modes", "frf", "simulate", "sweep", "estimate-force", "noise", "calibrate", "design",
        "loop")
FOLDERS = ("reproduce", "characterize", "export")  # --out is a folder, figures inside
SUMMARIES = ("info", "sensitivity")  # one summary: --json
TOOLS = ("warm-up",)  # on no cantilever: --json, no config
RETIRED = {"--n-modes", "--count", "--csv", "--carriers", "--estimator-modes",
           "--base-accel-noise", "--base-disp-noise", "--amp-voltage-noise",
           "--amp-current-noise", "--amp-voltage-corner", "--amp-current-corner"}


def _subparsers():
    parser = build_parser()
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return action.choices


def _flags(p):
    return {s for a in p._actions for s in a.option_strings if s.startswith("--")}


def test_every_command_is_classified():
    assert set(_subparsers()) == set(DATA) | set(FOLDERS) | set(SUMMARIES) | set(TOOLS)


@pytest.mark.parametrize("name", sorted(_subparsers()))
def test_one_vocabulary(name):
    p = _subparsers()[name]
    flags = _flags(p)
    assert not flags & RETIRED, flags & RETIRED
    for a in p._actions:  # no aliases: one long spelling per option
        assert len([s for s in a.option_strings if s.startswith("--")]) <= 1, a.option_strings
    wanted = {"--out", "--plot", "--json"} if name in DATA else (
        {"--out", "--json"} if name in FOLDERS else {"--json"})
    assert wanted <= flags, wanted - flags
    assert not p.allow_abbrev
    for a in p._actions:
        key = a.option_strings[0][2:].replace("-", "_") if a.option_strings else None
        if key in NOISE_KEYS:
            assert a.dest == key  # the flag of a [noise] key is spelled like the key
    if "--form" in flags:
        form = next(a for a in p._actions if "--form" in a.option_strings)
        assert form.default == "static-correction" and "classical" in form.help
    if "--modes" in flags:
        modes = next(a for a in p._actions if "--modes" in a.option_strings)
        if modes.dest in NOISE_KEYS:  # a [noise] key's flag: checked as the table's value
            assert main([name, "--preset", "prc400", "--band", "1:1e3", "--modes",
                         "1000000000"]) == 2
        else:
            with pytest.raises(argparse.ArgumentTypeError, match="more than"):
                modes.type("1000000000")


@pytest.mark.parametrize("name", ["noise", "design"])
def test_every_noise_key_has_its_flag(name):
    flags = _flags(_subparsers()[name])
    assert {"--" + k.replace("_", "-") for k in NOISE_KEYS} <= flags


@pytest.mark.parametrize("name, where", [("estimate-force", "--method"), ("loop", "--estimator"),
                                         ("simulate", "--form"), ("frf", "--form"),
                                         ("sensitivity", "--form")])
def test_help_states_the_default_form(name, where):
    a = next(a for a in _subparsers()[name]._actions if where in a.option_strings)
    assert "static-correction" in a.help


# -- JSON and CSV of every command ---------------------------------------------------------

def _strict(text: str):
    def refuse(c):
        raise ValueError(f"{c} is not JSON")
    return json.loads(text, parse_constant=refuse)


def _keys(obj, path=""):
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield k, f"{path}.{k}"
            yield from _keys(v, f"{path}.{k}")
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            yield from _keys(v, f"{path}[{i}]")


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Every command run once with --json (and its files), in one folder."""
    d = tmp_path_factory.mktemp("runs")
    P = ["--preset", "prc400"]
    freqs = [f"{f:.6g}" for f in np.geomspace(20e3, 40e3, 25)]
    argvs = {
        "info": ["info", *P],
        "modes": ["modes", *P, "--modes", "4", "--out", d / "modes.csv", "--plot", d / "m.png"],
        "sensitivity": ["sensitivity", *P],
        "frf": ["frf", *P, "--input", "base-acceleration", "--freq", *freqs, "--out",
                d / "frf.csv", "--plot", d / "frf.png"],
        "simulate": ["simulate", *P, "--modes", "3", "--force", "step:1e-7:2e-4", "--base",
                     "sine:2e-9:25e3", "--duration", "1e-3", "--rate", "2e6", "--out",
                     d / "run.csv", "--plot", d / "run.svg"],
        "estimate-force": ["estimate-force", *P, "--data", d / "run.csv", "--modes", "3",
                           "--out", d / "force.csv", "--plot", d / "force.pdf"],
        "noise": ["noise", *P, "--band", "1e3:1e5", "--out", d / "psd.csv",
                  "--plot", d / "psd.png"],
        "calibrate": ["calibrate", *P, "--frf", d / "frf.csv", "--out", d / "fitted.toml",
                      "--plot", d / "cal.png"],
        "design": ["design", *P, "--band", "1:10e3", "--starts", "1", "--constraint",
                   "f1>=20kHz", "--out", d / "designed.toml", "--plot", d / "design.png"],
        "loop": ["loop", *P, "--sample", "spring:5", "--trajectory", "step:1e-7:2e-3",
                 "--duration", "0.01", "--out", d / "loop.csv", "--plot", d / "loop.png"],
        "sweep": ["sweep", *P, "--vary", "thickness=2um:5um:5", "--vary", "end=50um:200um:4",
                  "--out", d / "sweep.csv", "--plot", d / "sweep.png"],
        "characterize": ["characterize", *P, "--sample", "spring:5", "--protocol",
                         "staircase:0:300e-9:3", "--duration", "0.03", "--out", d / "char"],
        "reproduce": ["reproduce", "--out", d / "results", "--quick", "--only", "fig6",
                      "convergence", "bode"],
        "warm-up": ["warm-up"],
    }
    return d, argvs


@pytest.fixture(scope="module")
def outputs(runs):
    import contextlib
    import io
    d, argvs = runs
    out = {}
    for name, argv in argvs.items():
        buf, err = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(err):
            status = main([str(a) for a in argv] + ["--json"])
        assert status == 0, (name, err.getvalue())
        out[name] = buf.getvalue()
    return out


@pytest.mark.parametrize("name", [n for n in sorted(_subparsers()) if n != "export"])
def test_json_is_strict_and_snake_case(outputs, name):
    text = outputs[name]
    assert text.count("\n") == 1 and text.endswith("}\n")
    doc = _strict(text)
    bad = [path for k, path in _keys(doc) if not KEY.match(k)]
    assert not bad, bad
    assert doc["version"]["package"]
    if name not in ("reproduce", "characterize", "warm-up"):  # characterize: its module adds it
        assert "cantilever" in doc["config"]


def test_summary_json_is_strict_and_snake_case(runs, outputs):
    d, _ = runs
    doc = _strict((d / "results" / "summary.json").read_text())
    assert not [path for k, path in _keys(doc) if not KEY.match(k)]


def test_every_csv_loads_with_plain_pandas(runs, outputs):
    d, _ = runs
    files = sorted(d.rglob("*.csv"))
    assert len(files) >= 12
    for f in files:
        assert not f.read_text().startswith("#"), f
        frame = pd.read_csv(f)
        assert len(frame) > 0 and all(KEY.match(c) for c in frame.columns), (f, frame.columns)
        for c in frame.columns:
            if frame[c].dtype == object:  # a label column: words, not coded numbers
                assert all(re.match(r"^[A-Za-z]", str(v)) for v in frame[c]), (f, c)


def test_figures_were_written(runs, outputs):
    d, _ = runs
    for name in ("m.png", "frf.png", "run.svg", "force.pdf", "psd.png", "cal.png",
                 "design.png", "loop.png", "sweep.png"):
        assert (d / name).stat().st_size > 500, name


# -- round trips -----------------------------------------------------------------------------

@pytest.mark.parametrize("suffix", [".csv", ".h5", ".npy"])
def test_simulate_then_estimate_force(tmp_path, capsys, suffix):
    rec = tmp_path / f"rec{suffix}"
    assert main(["simulate", "--preset", "prc400", "--force", "step:1e-7:2e-4", "--base",
                 "sine:2e-9:25e3", "--duration", "2e-3", "--rate", "2e6", "--out",
                 str(rec)]) == 0
    capsys.readouterr()
    assert main(["estimate-force", "--preset", "prc400", "--data", str(rec), "--modes", "3",
                 "--json"]) == 0
    d = _strict(capsys.readouterr().out)
    assert d["samples"] == 4001 and d["base_column"] == "base_acceleration"
    # one default form: the noiseless simulate -> estimate pair has no model bias
    assert d["final_force_n"] == pytest.approx(1e-7, rel=2e-4)


def test_frf_then_calibrate(tmp_path, capsys):
    frf = tmp_path / "frf.csv"
    freqs = [f"{f:.6g}" for f in np.geomspace(20e3, 40e3, 40)]
    cfg = tmp_path / "thin.toml"
    cfg.write_text('preset = "prc400"\n[cantilever]\nthickness = "3.4 um"\n')
    assert main(["frf", str(cfg), "--input", "base-acceleration", "--freq", *freqs,
                 "--out", str(frf)]) == 0
    assert main(["calibrate", "--preset", "prc400", "--frf", str(frf), "--fit",
                 "thickness,q1", "--json"]) == 0
    d = _strict(capsys.readouterr().out.splitlines()[-1])
    fitted = {p["name"]: p["value"] for p in d["parameters"]}
    assert fitted["thickness"] == pytest.approx(3.4e-6, rel=1e-3)


def test_noise_psd_then_calibrate_thermal(tmp_path, capsys):
    psd = tmp_path / "psd.csv"
    assert main(["noise", "--preset", "prc400", "--band", "5e3:1e5", "--out", str(psd)]) == 0
    assert main(["calibrate", "--preset", "prc400", "--thermal", str(psd), "--fit", "q1",
                 "--json"]) == 0
    d = _strict(capsys.readouterr().out.splitlines()[-1])
    assert d["parameters"][0]["name"] == "q1"


@pytest.fixture(scope="module")
def written_configs(tmp_path_factory):
    d = tmp_path_factory.mktemp("configs")
    src = d / "source.toml"
    src.write_text('preset = "prc400"\n[noise]\ntemperature = "310 K"\n'
                   'amplifier_voltage_noise = "4 nV/Hz^0.5"\n')
    frf = d / "frf.csv"
    freqs = [f"{f:.6g}" for f in np.geomspace(20e3, 40e3, 25)]
    assert main(["frf", "--preset", "prc400", "--input", "base-acceleration", "--freq", *freqs,
                 "--out", str(frf)]) == 0
    assert main(["calibrate", str(src), "--frf", str(frf), "--out", str(d / "fitted.toml")]) == 0
    assert main(["design", str(src), "--band", "1:10e3", "--starts", "1", "--out",
                 str(d / "designed.toml")]) == 0
    return d


@pytest.mark.parametrize("config", ["fitted.toml", "designed.toml"])
def test_written_configs_feed_every_command(written_configs, config, capsys, tmp_path):
    from piezocantilever.config import load_noise_table
    c = str(written_configs / config)
    # the [noise] table of the config they came from is kept
    assert load_noise_table(c)["temperature"] == "310 K"
    argvs = [["info", c], ["modes", c], ["sensitivity", c], ["frf", c, "--freq", "1e3"],
             ["simulate", c, "--duration", "1e-4", "--rate", "1e6", "--out",
              str(tmp_path / "r.csv")],
             ["estimate-force", c, "--data", str(tmp_path / "r.csv"), "--modes", "2"],
             ["noise", c, "--band", "1:1e3"],
             ["calibrate", c, "--frf", str(written_configs / "frf.csv"), "--fit", "q1"],
             ["design", c, "--band", "1:1e3", "--starts", "1"],
             ["loop", c, "--sample", "spring:5", "--trajectory", "step:1e-7", "--duration",
              "0.005"],
             ["sweep", c, "--vary", "thickness=3um,4um"]]
    for argv in argvs:
        assert main(argv + ["--json"]) == 0, argv
        _strict(capsys.readouterr().out)


def test_estimate_force_output_is_a_loop_trajectory_and_a_force_signal(tmp_path, capsys):
    rec, force = tmp_path / "rec.npy", tmp_path / "force.csv"
    assert main(["simulate", "--preset", "prc400", "--force", "step:1e-7:2e-4", "--duration",
                 "2e-2", "--rate", "1e5", "--out", str(rec)]) == 0
    assert main(["estimate-force", "--preset", "prc400", "--data", str(rec), "--modes", "1",
                 "--out", str(force)]) == 0
    assert main(["loop", "--preset", "prc400", "--sample", "spring:5", "--trajectory",
                 str(force), "--duration", "0.01", "--out", str(tmp_path / "l.csv")]) == 0
    assert main(["simulate", "--preset", "prc400", "--force", f"{force}:force", "--duration",
                 "1e-2", "--rate", "1e5", "--out", str(tmp_path / "again.csv")]) == 0


def test_loop_output_is_a_recording(tmp_path, capsys):
    loop = tmp_path / "loop.csv"
    assert main(["loop", "--preset", "prc400", "--sample", "spring:5", "--trajectory",
                 "step:1e-7:2e-3", "--duration", "0.01", "--out", str(loop)]) == 0
    capsys.readouterr()
    assert main(["estimate-force", "--preset", "prc400", "--data", str(loop), "--modes", "2",
                 "--json"]) == 0
    assert _strict(capsys.readouterr().out)["base_column"] == "base_position"


def test_loop_output_feeds_characterize(tmp_path, capsys):
    loop = tmp_path / "loop.csv"
    assert main(["loop", "--preset", "prc400", "--sample", "spring:5", "--trajectory",
                 "staircase:0:300e-9:3", "--duration", "0.03", "--out", str(loop)]) == 0
    assert main(["characterize", "--preset", "prc400", "--model", "spring", "--data",
                 str(loop), "--out", str(tmp_path / "c")]) == 0


@pytest.mark.parametrize("name", sorted(_subparsers()))
def test_a_named_command_builds_the_same_parser_alone(name):
    """The parser main builds for one named command (sparing the import of
    the others) defines that command exactly as the full parser does."""
    module = name.replace("-", "_")
    alone = build_parser(module)
    action = next(a for a in alone._actions if isinstance(a, argparse._SubParsersAction))
    assert list(action.choices) == [name]
    full = _subparsers()[name]
    assert [(a.option_strings, a.dest, a.default) for a in action.choices[name]._actions] == \
        [(a.option_strings, a.dest, a.default) for a in full._actions]


def test_unknown_command_is_a_usage_error(capsys):
    assert main(["estimate_force", "--help"]) == 2  # the command is spelt with a hyphen
    assert "invalid choice: 'estimate_force'" in capsys.readouterr().err
