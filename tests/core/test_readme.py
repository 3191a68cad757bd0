"""The README as a test: every command and code block runs as written, and every
number it shows is what the code computes, at the precision it is printed."""

import json
import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
README = (ROOT / "README.md").read_text(encoding="utf-8")
SETUP = "python -m pip install"  # set-up commands: checked against .ci/run, not run
# the documentation build: the strict command is the one tests/docs/test_build.py runs
SPHINX = "sphinx-build "
# needs a C compiler: run where `cc` is installed, skipped (and said so) where it is not
COMPILES = "piezocantilever export --verify"


def _blocks():
    """(language, text) of each fenced code block, in order."""
    return re.findall(r"^```([a-z]*)\n(.*?)^```", README, re.S | re.M)


def _commands():
    """Every shell command of the README, in order (a line of a plain block)."""
    out = []
    for lang, text in _blocks():
        if lang == "":
            out += [ln.strip() for ln in text.splitlines() if ln.strip()]
    return out


def _prose() -> str:
    """The README without its code blocks and inline code."""
    text = re.sub(r"^```.*?^```", " ", README, flags=re.S | re.M)
    return re.sub(r"`[^`]*`", " ", text)


def _env():
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT / "src") + os.pathsep + env.get("PYTHONPATH", "")
    return env


def _run(command: str, cwd: Path) -> subprocess.CompletedProcess:
    argv = shlex.split(command)
    assert argv[0] == "piezocantilever", command
    p = subprocess.run([sys.executable, "-m", "piezocantilever.cli.main", *argv[1:]],
                       cwd=cwd, env=_env(), capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, f"{command}\n{p.stderr}"
    assert "Traceback" not in p.stderr
    return p


def test_ci_runs_the_readme_test_command():
    tests = [c for c in _commands() if "pytest" in c]
    assert len(tests) == 1
    ci = (ROOT / ".ci" / "run").read_text()
    assert tests[0] in ci.splitlines()[-1]


def test_the_setup_commands_are_the_only_ones_not_run():
    setup = [c for c in _commands() if c.startswith(SETUP)]
    assert len(setup) == 3
    assert all(c.startswith(("piezocantilever ", SETUP, SPHINX)) for c in _commands())


def test_the_docs_commands_are_the_build_the_docs_test_runs():
    import tomllib
    extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"][
        "optional-dependencies"]
    install = [c for c in _commands() if c.startswith(SETUP) and "[docs]" in c]
    assert install == ['python -m pip install -e ".[docs]"'] and "docs" in extras
    builds = [shlex.split(c) for c in _commands() if c.startswith(SPHINX)]
    assert len(builds) == 2
    plain, strict = builds
    # the same build, the second with every warning an error
    assert strict == plain[:1] + ["-W", "--keep-going"] + plain[1:]
    assert plain[-2:] == ["docs", "docs/_build/html"] and (ROOT / plain[-2] / "conf.py").exists()
    assert "`" + plain[-1] + "/index.html`" in README
    # which tests/docs/test_build.py reads from here and runs
    assert "sphinx-build -W" in (ROOT / "tests" / "docs" / "test_build.py").read_text()


# -- the numbers ------------------------------------------------------------------------

def _pct(x, d):
    return f"{100 * x:.{d}f}"


def _signed_pct(x, d):
    return f"{100 * x:+.{d}f}"


def _claims(ctx):
    """(pattern, the printed numbers recomputed) for every number in the prose."""
    s, info, cfg = ctx["summary"], ctx["info"], ctx["config"]
    f6 = s["fig6"]["errors_vs_exact"]
    est, noise, ctl = s["estimation"], s["noise"], s["control"]
    ch = s["characterize"]["worst_relative_error"]
    kal, inv = est["results"]["step"]["kalman"], est["results"]["step"]["inverse"]
    rhp = [z[0] for z in info["zeros_over_omega1"] if z[0] > 0]
    from piezocantilever.cli.info import ZERO_MODES
    from piezocantilever.limits import MAX_MODES
    from piezocantilever.studies import estimation
    from piezocantilever.control import tracking
    import tomllib
    py = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["requires-python"]
    slopes = s["fig6"]["slopes_v_per_n"]
    return [
        (r"Python (3\.10) or newer", [py.lstrip(">=")]),
        # the design's resistor end, which the README explains sits on its bound
        (r"on its lower bound, (\d+) um", [f"{ctx['designed_end_m'] * 1e6:.0f}"]),
        (r"PRC-(400)-class", ["400"]),  # the sensor family the preset stands for
        (r"PRC-(400)-like", ["400"]),
        (r"L = (\d+) um", [f"{cfg['cantilever']['length'] * 1e6:.0f}"]),
        (r"b = (\d+) um", [f"{cfg['cantilever']['width'] * 1e6:.0f}"]),
        (r"h = (\d+\.\d) um", [f"{cfg['cantilever']['thickness'] * 1e6:.1f}"]),
        (r"root to (\d+\.\d) um", [f"{cfg['piezoresistor']['end'] * 1e6:.1f}"]),
        (r"a (\d) V quarter", [f"{cfg['bridge']['bias']:.0f}"]),
        (r"at most (\d+)\)", [str(MAX_MODES)]),
        (r"exit status (\d)", [str(ctx["usage_status"])]),
        (r"LPM, DPM-(1)\.\.(4) \(classical\)", [str(min(ctx["fig6_orders"])),
                                                str(max(ctx["fig6_orders"]))]),
        (r"LPM, DPM-(1)\.\.(4) and the exact", [str(min(ctx["fig6_orders"])),
                                                str(max(ctx["fig6_orders"]))]),
        (r"exact (\d+\.\d) V/N", [f"{slopes['exact']:.1f}"]),
        (r"LPM ([+-]\d+\.\d) %, DPM-(1) ([+-]\d+\.\d\d) %, DPM-(2) ([+-]\d+\.\d\d) %, "
         r"DPM-(3) ([+-]\d+\.\d\d) %, DPM-(4) ([+-]\d+\.\d\d) %",
         [_signed_pct(f6["lpm"], 1), "1", _signed_pct(f6["dpm_1"], 2), "2",
          _signed_pct(f6["dpm_2"], 2), "3", _signed_pct(f6["dpm_3"], 2), "4",
          _signed_pct(f6["dpm_4"], 2)]),
        (r"classical (-\d\.\de-\d\d) at the largest",
         [f"{s['convergence']['static_error']['classical'][-1]:.1e}"]),
        (r"truth DPM-(\d+), estimators DPM-(\d)",
         [str(estimation.N_TRUTH), str(est["estimator_modes"])]),
        (r"static error (\d\.\d+) % / (\d\.\d+) %",
         [_pct(abs(kal["static_error_relative"]), 3), _pct(abs(inv["static_error_relative"]), 3)]),
        (r"step settled in (\d+) / (\d+) us",
         [f"{kal['settling_s'] * 1e6:.0f}", f"{inv['settling_s'] * 1e6:.0f}"]),
        (r"error (\d\.\d\d)x its noise floor", [f"{est['offline_chirp_ratio_to_floor']:.2f}"]),
        (r"lpm (-\d+\.\d) %", [_pct(est["lpm_static_error_relative"], 1)]),
        (r"a (-\d+\.\d) % under-estimate", [_pct(est["lpm_static_error_relative"], 1)]),
        (r"LPM's ([+-]\d+) % over", [_signed_pct(f6["lpm"], 0)]),
        (r"Johnson density (\d\.\d\d) nV", [f"{noise['johnson_density_v_per_rthz'] * 1e9:.2f}"]),
        (r"over (1) Hz-(10) kHz the minimum", ["1", "10"] if "mdf_1hz_10khz_n" in noise else []),
        (r"is (\d\.\d+) nN with the representative",
         [f"{noise['mdf_1hz_10khz_n']['dpm'] * 1e9:.3f}"]),
        (r"and (\d\.\d+) nN with Johnson", [f"{noise['mdf_johnson_only_1hz_10khz_n'] * 1e9:.3f}"]),
        (r"(\d\.\d\d) mW per arm", [f"{noise['power_per_arm_w'] * 1e3:.2f}"]),
        (r"MRC-PE\+DPM (\d\.\d\d) % RMS \(ramp\), (\d\.\d\d) % \(sine\)",
         [_pct(ctl["mrcpe_kalman_relative_rms"]["ramp"], 2),
          _pct(ctl["mrcpe_kalman_relative_rms"]["sine"], 2)]),
        (r"step settled in (\d\.\d) ms", [f"{ctl['mrcpe_kalman_step_settling_s'] * 1e3:.1f}"]),
        (r"PI (\d\.\d)x / (\d+)x worse", [f"{ctl['pi_over_mrcpe_rms']['ramp_kalman']:.1f}",
                                          f"{ctl['pi_over_mrcpe_rms']['sine_kalman']:.0f}"]),
        (r"force (\d\.\d\d)x the setpoint",
         [f"{ctl['lpm_final_true_over_desired']['step']:.2f}"]),
        (r"spring k within (\d\.\d\d) %", [_pct(ch["spring"], 2)]),
        (r"Kelvin-Voigt k within (\d\.\d\d) %", [_pct(ch["kelvin_voigt"], 2)]),
        (r"c within (\d\.\d\d) %", [_pct(ch["kelvin_voigt_damping"], 2)]),
        (r"Hertz E\* within (\d\.\d\d) %", [_pct(ch["hertz"], 2)]),
        (r"zeros at \+(\d+\.\d\d) and \+(\d+\.\d\d) omega_1",
         [f"{rhp[0]:.2f}", f"{rhp[1]:.2f}"]),
        (r"zeros of DPM-(\d+) in", [str(ZERO_MODES)]),
        (r"after a (\d+) ms settling window", [f"{tracking.SETTLE_WINDOW_S * 1e3:.0f}"]),
        (r"beyond (\d+) % RMS or (\d+) % peak error",
         [f"{100 * tracking.MAX_RMS_RELATIVE:.0f}", f"{100 * tracking.MAX_PEAK_RELATIVE:.0f}"]),
        *_fluid_claims(s["fluid"]),
    ]


def _fluid_claims(fl):
    from piezocantilever import presets
    from piezocantilever.studies import fluid
    m, k, heat = fl["media"], fl["kalman_step_water"], fl["self_heating"]
    bias = f"{presets.prc400().bridge.bias:g}"
    return [
        (r"fluid-loaded DPM-(\d+)", [str(fluid.N_MODEL)]),
        (r"a (\d+) nN step", [f"{fluid.STEP_N * 1e9:.0f}"]),
        (r"off (\d\.\d)-(\d\.\d) ms after", [f"{fluid.WINDOW[0] * 1e3:.1f}",
                                                f"{fluid.WINDOW[1] * 1e3:.1f}"]),
        (r"at (\d) V the largest", [bias]),
        (r"f1 in air (\d+\.\d\d) kHz \(Q (\d+\.\d)\), in water (\d+\.\d\d) kHz \(Q (\d\.\d\d)\)",
         [f"{m['air']['fluid_frequency_hz'][0] / 1e3:.2f}", f"{m['air']['quality_factor'][0]:.1f}",
          f"{m['water']['fluid_frequency_hz'][0] / 1e3:.2f}",
          f"{m['water']['quality_factor'][0]:.2f}"]),
        (r"DPM-8 within (\d\.\d\d) % and (\d\.\d\d) deg",
         [_pct(m["water"]["dpm8_max_magnitude_error"], 2),
          f"{m['water']['dpm8_max_phase_error_deg']:.2f}"]),
        (r"designed for water (\d\.\d\d\d) % off",
         [_pct(k["designed_for_water"]["max_error"], 3)]),
        (r"designed for vacuum (\d\.\d) %\;", [_pct(k["designed_for_vacuum"]["max_error"], 1)]),
        (r"(\d\.\d\d) K in vacuum, (\d\.\d\d) K in air, (\d\.\d\d\d) K in water",
         [f"{heat[medium][bias + '_v']['max_temperature_rise_k']:.{d}f}"
          for medium, d in (("vacuum", 2), ("air", 2), ("water", 3))]),
    ]


@pytest.fixture(scope="module")
def ran(tmp_path_factory):
    """Every README command run in order in one empty folder, and the Python block."""
    cwd = tmp_path_factory.mktemp("readme")
    outputs = {}
    for command in _commands():
        if command.startswith(SETUP):
            # the set-up line installs, then runs what follows the '&&' (reproduce) or
            # the tests themselves (not run from within them)
            rest = command.split("&&", 1)[-1].strip()
            if rest.startswith("piezocantilever"):
                outputs[rest] = _run(rest, cwd)
            continue
        if command.startswith(SPHINX):
            continue  # run by tests/docs/test_build.py
        if command.startswith(COMPILES) and shutil.which("cc") is None:
            continue  # test_the_export_verifies says why it is skipped
        outputs[command] = _run(command, cwd)
    return cwd, outputs


@pytest.mark.slow
def test_every_command_runs_and_reads_the_one_before(ran):
    cwd, outputs = ran
    for name in ("run.csv", "run.h5", "force.csv", "frf.csv", "fitted.toml", "psd.csv",
                 "loop.csv", "sweep.csv", "designed.toml", "results/summary.json",
                 "port/pc_force.c", "port/pc_force.h", "port/check.c",
                 "port/test_vectors.csv", "port/manifest.json"):
        assert (cwd / name).stat().st_size > 0, name
    est = json.loads(outputs[next(c for c in outputs if c.startswith(
        "piezocantilever estimate-force"))].stdout)
    assert est["final_force_n"] == pytest.approx(100e-9, rel=1e-3)


@pytest.mark.slow
def test_the_export_verifies(ran):
    if shutil.which("cc") is None:
        pytest.skip("no C compiler (cc) on this machine: the README's export --verify "
                    "compiles the exported C")
    _, outputs = ran
    report = json.loads(outputs[next(c for c in outputs if c.startswith(COMPILES))].stdout)
    assert report["passed"] and report["check_c"]["ran"]
    assert report["max_rel_error"] <= report["tolerance"] and report["ns_per_step"] > 0


def test_the_python_block_runs():
    code = [text for lang, text in _blocks() if lang == "python"]
    assert len(code) == 1
    namespace = {}
    exec(compile(code[0], "README.md", "exec"), namespace)
    assert namespace["m"].sensitivity() == pytest.approx(
        namespace["exact_frequency_response"](namespace["s"], [0.0])[0].real, rel=1e-12)


@pytest.mark.slow
def test_every_number_is_computed(ran):
    from piezocantilever.cli.main import main
    from piezocantilever.cli.info import summary
    from piezocantilever.config import load_config, sensor_to_dict
    from piezocantilever import presets
    cwd, _ = ran
    sensor = presets.prc400()
    ctx = {"summary": json.loads((cwd / "results" / "summary.json").read_text()),
           "info": json.loads(json.dumps(summary(sensor), default=lambda o: o.tolist())),
           "config": sensor_to_dict(sensor), "usage_status": main(["info"]),
           "designed_end_m": load_config(cwd / "designed.toml").piezoresistor.end,
           "fig6_orders": [int(k.split("_")[1]) for k in json.loads(
               (cwd / "results" / "summary.json").read_text())["fig6"]["errors_vs_exact"]
               if k.startswith("dpm_")]}
    prose = _prose()
    covered = []
    for pattern, printed in _claims(ctx):
        matches = list(re.finditer(pattern, prose))
        assert matches, f"the README no longer says {pattern!r}"
        for m in matches:
            assert list(m.groups()) == printed, (pattern, m.groups(), printed)
            covered.append((m.start(), m.end()))
    stray = [m for m in re.finditer(r"\d+(?:\.\d+)?(?:e[-+]?\d+)?", prose)
             if not any(a <= m.start() < b for a, b in covered)]
    context = [prose[max(0, m.start() - 30):m.end() + 10] for m in stray]
    assert not stray, f"numbers no test recomputes: {context}"


def test_the_install_command_brings_pandas():
    """The README's install names the `frame` extra, which pyproject declares as pandas
    (the file contract's pandas.read_csv and every to_frame())."""
    import tomllib
    extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"][
        "optional-dependencies"]
    install = next(c for c in _commands() if c.startswith(SETUP) and "reproduce" in c)
    named = re.findall(r'"\.\[([a-z,]+)\]"', install)
    assert named == ["frame"], install
    assert any(d.startswith("pandas") for d in extras["frame"])
