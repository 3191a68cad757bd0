"""Property-based battery: for arbitrary input, exactly one of two outcomes.

Either a result (exit 0, or a returned value), or a refusal: exit status 2 with
a one-line message on stderr and no traceback (a project error from a parser).
The generators mix well-formed values, near misses and hostile strings; the
runs are bounded (derandomized, so CI sees the same examples every time).
"""

import contextlib
import io
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from piezocantilever.cli.main import main
from piezocantilever.errors import PiezocantileverError

ROOT = Path(__file__).resolve().parents[2]
SETTINGS = dict(deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])

HOSTILE = ["", " ", ".", "-", "+", "e", "nan", "NaN", "inf", "-inf", "1e300", "-1e300",
           "1e-300", "0", "-0", "-1", "1e400", "10**400 um", "9**9**9 um", "(300 K",
           "300 K)", "1 um", "2 ms", "1 kHz", "300 K", "1e-6 N", "5 N/m", "x" * 300, "\x00",
           "é", "1,2", "1:2", "1:2:3", "::", "0x10", "1_000", "\uff11\uff12", "nan um",
           "1e9", "1000000000", "3", "10", "1e-3", "0.5", "2e-6", "100e-9", "sqrt(Hz)",
           "1/0", "0/0", "m**(1/2)", "((((((((m))))))))", "1 um um", "1 parsec", "-5 um"]
NUMBERS = st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr),
                    st.integers(-10 ** 25, 10 ** 25).map(str))
VALUE = st.one_of(st.sampled_from(HOSTILE), NUMBERS, st.text(max_size=24))
KINDS = ["step", "ramp", "sine", "chirp", "staircase", "triangle", "pulse", "zero", "spring",
         "kelvin-voigt", "hertz", "boing", ""]
SPEC = st.one_of(
    st.builds(lambda k, xs: ":".join([k, *xs]), st.sampled_from(KINDS),
              st.lists(st.one_of(st.sampled_from(HOSTILE[:30]), NUMBERS), max_size=4)),
    st.text(max_size=30))


def _run(argv):
    """main(argv) with its stdout and stderr; an escaping exception fails the test."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = main(argv)
    return status, out.getvalue(), err.getvalue()


def _one_of_two(status, err, argv):
    assert status in (0, 2), (argv, status, err[-2000:])
    assert "Traceback" not in err, (argv, err[-2000:])
    if status == 2:
        lines = err.splitlines()
        assert len(lines) == 1 and lines[0].startswith("piezocantilever"), (argv, err)
        assert len(lines[0]) < 700, (argv, lines[0][:200])


# -- parsers --------------------------------------------------------------------------------

@settings(max_examples=300, **SETTINGS)
@given(value=VALUE, unit=st.sampled_from(["m", "Hz", "K", "", "V/Hz^0.5", "N/m", "s"]))
def test_quantity_parser(value, unit):
    from piezocantilever.units import parse_quantity
    try:
        v = parse_quantity(value, unit, where="x", bare="si")
    except PiezocantileverError as exc:
        assert len(str(exc)) < 400
    else:
        assert v == v and abs(v) != float("inf")


@settings(max_examples=300, **SETTINGS)
@given(spec=SPEC, duration=st.sampled_from([None, 1e-3, 0.1, 1.0]))
def test_signal_specs(spec, duration):
    from piezocantilever.signals import parse_signal
    import numpy as np
    try:
        sig = parse_signal(spec, duration=duration, name="--force")
    except PiezocantileverError:
        return
    with np.errstate(all="ignore"):
        sig(np.linspace(0, 1e-3, 5))


@settings(max_examples=300, **SETTINGS)
@given(spec=SPEC)
def test_sample_specs(spec):
    from piezocantilever.control import parse_sample
    try:
        parse_sample(spec)
    except PiezocantileverError:
        pass


NAMES = st.sampled_from(["thickness", "end", "length", "bias", "tip_mass", "colour", ""])


@settings(max_examples=300, **SETTINGS)
@given(text=st.one_of(
    st.builds(lambda n, a, b, c: f"{n}={a}:{b}:{c}", NAMES, VALUE, VALUE, VALUE),
    st.builds(lambda n, xs: f"{n}=" + ",".join(xs), NAMES, st.lists(VALUE, max_size=4)),
    st.text(max_size=40)))
def test_vary_specs(text):
    from piezocantilever.design.sweep import parse_vary, vary_count
    try:
        if vary_count(text) > 10 ** 6:  # the command refuses such grids before building
            return
        name, values = parse_vary(text)
    except PiezocantileverError:
        return
    assert len(values) >= 1 and np.all(np.isfinite(values))


@pytest.mark.slow
@settings(max_examples=300, **SETTINGS)
@given(text=st.one_of(
    st.builds(lambda q, op, v: f"{q}{op}{v}",
              st.sampled_from(["f1", "power", "stiffness", "resistance", "colour", ""]),
              st.sampled_from([">=", "<=", "=", ">", ""]), VALUE),
    st.text(max_size=40)))
def test_constraint_specs(text):
    from piezocantilever.design.optimize import parse_constraint
    try:
        parse_constraint(text)
    except PiezocantileverError:
        pass


@settings(max_examples=300, **SETTINGS)
@given(text=st.one_of(st.builds(lambda a, b: f"{a}:{b}", VALUE, VALUE), st.text(max_size=40)))
def test_band_specs(text):
    import argparse
    from piezocantilever.cli.noise import parse_band
    try:
        lo, hi = parse_band(text)
    except argparse.ArgumentTypeError as exc:
        assert len(str(exc)) < 400
    else:
        assert 0 < lo < hi < float("inf")


@pytest.mark.slow
@settings(max_examples=300, **SETTINGS)
@given(text=st.one_of(
    st.builds(lambda xs: ",".join(xs), st.lists(st.builds(
        lambda n, u: f"{n}={u}", st.sampled_from(["force", "voltage", "frequency", "forec", ""]),
        st.one_of(st.sampled_from(["nN", "mV", "kHz", "9**9**9 nN", "m", "", "(("]),
                  st.text(max_size=10))), max_size=4)),
    st.text(max_size=60)))
def test_units_option(text, tmp_path_factory):
    from piezocantilever.calibration import read_static
    d = tmp_path_factory.mktemp("units")
    f = d / "s.csv"
    f.write_text("force,voltage\n0,0\n1e-7,1.2e-4\n2e-7,2.4e-4\n")
    from piezocantilever.io import parse_units_option
    try:
        units = parse_units_option(text)
        read_static(f, units={k: v for k, v in units.items()})
    except PiezocantileverError as exc:
        assert len(str(exc)) < 600


TOML_VALUE = st.one_of(st.sampled_from(HOSTILE), st.integers(-10 ** 30, 10 ** 30),
                       st.floats(allow_nan=True), st.booleans(),
                       st.lists(st.floats(0.1, 1e4), max_size=3))
TABLES = {"cantilever": ["length", "width", "thickness", "tip_mass"],
          "material": ["youngs_modulus", "density", "poisson_ratio"],
          "piezoresistor": ["start", "end", "offset", "resistance", "stress_state"],
          "bridge": ["bias", "active_arms", "gain"], "damping": ["quality_factor"],
          "noise": ["temperature", "hooge_alpha", "carrier_count", "legs", "modes"],
          "colour": ["red"]}


@pytest.mark.slow
@settings(max_examples=300, **SETTINGS)
@given(doc=st.dictionaries(st.sampled_from(list(TABLES)), st.dictionaries(
    st.sampled_from(sorted({k for ks in TABLES.values() for k in ks})), TOML_VALUE,
    max_size=3), max_size=3), preset=st.booleans())
def test_config_loader(doc, preset):
    import tomli_w
    from piezocantilever.config import load_config_text
    data = ({"preset": "prc400"} if preset else {}) | doc
    try:
        text = tomli_w.dumps(data)
    except (TypeError, ValueError):  # not representable as TOML (NaN is, infinity is)
        return
    try:
        load_config_text(text)
    except PiezocantileverError as exc:
        assert len(str(exc)) < 600


@settings(max_examples=200, **SETTINGS)
@given(text=st.text(max_size=200))
def test_config_text(text):
    from piezocantilever.config import load_config_text
    try:
        load_config_text(text)
    except PiezocantileverError:
        pass


@settings(max_examples=150, **SETTINGS)
@given(rows=st.lists(st.lists(st.one_of(VALUE, st.just("")), min_size=1, max_size=4),
                     max_size=6),
       header=st.lists(st.sampled_from(["time", "voltage", "force", "time_s", "voltage_v",
                                        "base_position", "voltage [mV]", "", "x"]),
                       min_size=1, max_size=4))
def test_recordings_and_trajectories(rows, header, tmp_path_factory):
    from piezocantilever.cli._data import read_recording, read_trajectory
    d = tmp_path_factory.mktemp("rec")
    f = d / "r.csv"
    f.write_text("\n".join(",".join(r) for r in [header, *rows]) + "\n", encoding="utf-8",
                 errors="surrogatepass")
    for reader in (read_recording, read_trajectory):
        try:
            reader(f)
        except PiezocantileverError as exc:
            assert len(str(exc)) < 800


# -- the command line -----------------------------------------------------------------------

CHEAP = {  # command -> (fixed arguments, flags that take a generated value)
    "info": ([], []),
    "modes": ([], ["--modes"]),
    "sensitivity": ([], ["--modes", "--model", "--form"]),
    "frf": (["--freq", "1e3"], ["--modes", "--model", "--input", "--loss-factor", "--freq"]),
    "noise": (["--band", "1:1e3"], ["--band", "--temperature", "--hooge-alpha",
                                    "--carrier-count", "--modes", "--legs",
                                    "--amplifier-voltage-noise", "--doping",
                                    "--resistor-width", "--junction-depth"]),
    "simulate": (["--duration", "1e-4", "--rate", "1e6"],
                 ["--duration", "--rate", "--force", "--base", "--modes", "--model"]),
    "sweep": (["--vary", "thickness=3um,4um"],
              ["--vary", "--frequencies", "--quantity", "--chunk"]),
    "loop": (["--sample", "spring:5", "--trajectory", "step:1e-7", "--duration", "2e-3"],
             ["--sample", "--trajectory", "--duration", "--rate", "--metrics-start",
              "--noise-scale", "--surface", "--dropout", "--seed", "--modes",
              "--plant-modes", "--assumed-stiffness"]),
    "estimate-force": (["--data", "{data}/rec.csv"], ["--data", "--method", "--modes",
                                                      "--units", "--base-column",
                                                      "--bandwidth"]),
    "calibrate": (["--static", "{data}/static.csv"], ["--fit", "--units", "--modes",
                                                      "--temperature", "--frf"]),
}
# values a user would give, so that a third of the runs get past the parser
GOOD = {"--modes": ["1", "2", "4"], "--plant-modes": ["4", "8"], "--duration": ["1e-4", "2 ms"],
        "--rate": ["1e6", "100 kHz"], "--temperature": ["300", "310 K"],
        "--hooge-alpha": ["1e-5"], "--carrier-count": ["1e9"], "--legs": ["2"],
        "--band": ["1:1e3", "10 Hz:1 kHz"], "--freq": ["1e3", "50 kHz"],
        "--loss-factor": ["0.01"], "--force": ["step:1e-7", "sine:1e-8:1e4"],
        "--base": ["sine:1e-9:1e3"], "--vary": ["end=50um,100um", "thickness=2um:4um:3"],
        "--frequencies": ["2"], "--quantity": ["stiffness", "f1_hz"], "--chunk": ["1"],
        "--metrics-start": ["1e-3"], "--noise-scale": ["0", "2"], "--surface": ["1e-6"],
        "--dropout": ["1e-3:1.5e-3"], "--seed": ["3"], "--assumed-stiffness": ["4"],
        "--sample": ["spring:2", "kelvin-voigt:5:1e-4"], "--trajectory": ["ramp:0:1e-7:1e-3"],
        "--method": ["kalman", "inverse", "lpm", "offline", "observer"], "--units": ["voltage=mV"],
        "--base-column": ["none", "auto", "position"], "--bandwidth": ["1e4"],
        "--fit": ["offset", "gauge", "offset,thickness"], "--data": ["{data}/rec.csv"],
        "--frf": ["{data}/static.csv"], "--amplifier-voltage-noise": ["4 nV/Hz^0.5"],
        "--doping": ["1e19 cm^-3"], "--resistor-width": ["10 um"],
        "--junction-depth": ["0.3 um"], "--model": ["dpm", "lpm"], "--form": ["classical"],
        "--input": ["base-acceleration"]}
CHOICES = {"--model": ["dpm", "lpm", "exact", "fem"], "--form": ["classical", "x"],
           "--input": ["force", "base-acceleration", "y"]}


@st.composite
def command_lines(draw):
    name = draw(st.sampled_from(sorted(CHEAP)))
    fixed, flags = CHEAP[name]
    argv = [name, "--preset", "prc400", *fixed]
    for flag in draw(st.lists(st.sampled_from(flags), max_size=3, unique=True)) if flags else []:
        if flag in GOOD and draw(st.integers(0, 2)) == 0:
            value = draw(st.sampled_from(GOOD[flag]))
        elif flag in CHOICES and draw(st.booleans()):
            value = draw(st.sampled_from(CHOICES[flag]))
        elif flag in ("--force", "--base", "--sample", "--trajectory"):
            value = draw(SPEC)
        else:
            value = draw(VALUE)
        argv += [flag, value]
    if draw(st.booleans()):
        argv.append("--json")
    return argv


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    import numpy as np
    d = tmp_path_factory.mktemp("data")
    t = np.arange(300) * 1e-6
    (d / "rec.csv").write_text("time,voltage,base_position\n" + "".join(
        f"{a},{1.18e-4 * (a > 1e-4)},{1e-9 * np.sin(6e3 * a)}\n" for a in t))
    (d / "static.csv").write_text("force,voltage\n0,0\n1e-7,1.2e-4\n2e-7,2.4e-4\n")
    return d


def _placed(argv, data):
    return [a.replace("\x00", "").replace("{data}", str(data)) for a in argv]


@settings(max_examples=300, **SETTINGS)
@given(argv=command_lines())
def test_command_line_in_process(argv, data):
    argv = _placed(argv, data)
    status, out, err = _run(argv)
    _one_of_two(status, err, argv)
    if status == 0 and "--json" in argv:
        import json
        json.loads(out, parse_constant=lambda c: pytest.fail(f"{c} in JSON of {argv}"))


@pytest.mark.slow
@settings(max_examples=20, **SETTINGS)
@given(argv=command_lines())
def test_command_line_as_a_process(argv, data):
    argv = _placed(argv, data)
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    p = subprocess.run([sys.executable, "-m", "piezocantilever.cli.main", *argv], env=env,
                       capture_output=True, text=True, timeout=120, stdin=subprocess.DEVNULL)
    _one_of_two(p.returncode, p.stderr, argv)
