"""Every number of an export is right, flagged or refused: the single-precision
criterion and the record's length reach the user (--strict), the Kalman
random walk holds the force through long dropouts in float32, the
controller's safe state (Python and C), the JSON carries every constant the
step uses, the C refuses -ffast-math, exact sample rate and literals, no
round-off coefficient multiplied, one Nyquist rule."""

import dataclasses
import json
import re
import warnings

import numpy as np
import pytest

from piezocantilever import presets
from piezocantilever.cli.main import main
from piezocantilever.control import Acquisition, Faults, Numerics, Spring, Stage, simulate_loop
from piezocantilever.export import design_estimator, export, generate, verify
from piezocantilever.export.c_host import CompileError
from piezocantilever.export.realization import ROUND_OFF
from piezocantilever.export.vectors import MAX_SAMPLES, TIME_CONSTANTS, record_length
from piezocantilever.models import dpm


def _run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


# ---------------------------------------------------------------------------
# single precision on a record long enough (item 9)

def test_record_spans_the_slowest_pole(est_design):
    d = est_design("inverse")
    info = record_length(d)
    m = info["slowest_pole_margin"]
    poles = np.abs(np.linalg.eigvals(d.constant("A_run").value))
    assert m == pytest.approx(1 - poles.max(), rel=1e-9)  # the slowest pole, from the matrix
    assert info["samples"] >= TIME_CONSTANTS / m and info["covers_slowest_pole"]


def test_a_record_too_short_is_said_and_strict_refuses(tmp_path, capsys):
    argv = ["export", "--preset", "prc400", "--rate", "1e9", "--precision", "single"]
    code, _, err = _run(capsys, *argv, "--strict", "--out", str(tmp_path / "s"))
    assert code == 2 and "--strict: single precision is not enough" in err
    assert not (tmp_path / "s").exists()
    code, _, err = _run(capsys, *argv, "--json", "--out", str(tmp_path / "p"))
    assert code == 0
    assert "warning: single precision is not enough" in err
    man = json.loads((tmp_path / "p" / "manifest.json").read_text())
    assert man["record"]["samples"] == MAX_SAMPLES and not man["record"]["covers_slowest_pole"]
    assert any("not enough" in w for w in man["warnings"])


def test_single_precision_at_1ghz_does_not_pass(cc, tmp_path, capsys):
    """The long record shows the error the criterion predicts (6.4e-3 of full
    scale); verify fails instead of passing on 4000 samples."""
    code, _, _ = _run(capsys, "export", "--preset", "prc400", "--rate", "1e9", "--precision",
                      "single", "--out", str(tmp_path / "p"))
    assert code == 0
    rep = verify(tmp_path / "p", batches=1, steps_per_batch=10)
    assert not rep.passed and rep.max_rel_error > 1e-4
    assert any("not established" in f for f in rep.failures)


# ---------------------------------------------------------------------------
# the Kalman random walk in float32 (item 10)

@pytest.mark.parametrize("length", [400e-6, 250e-6])
def test_float32_kalman_holds_the_force_through_a_million_missing_samples(run_c, length):
    sensor = presets.prc400()
    sensor = dataclasses.replace(sensor, cantilever=dataclasses.replace(sensor.cantilever,
                                                                         length=length))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        d = design_estimator(sensor, estimator="kalman", rate_hz=100e3)
    v_static = float(dpm(sensor, 8, form="static-correction").sensitivity()) * 100e-9
    n0, n1 = 4000, 1_000_000
    v = np.concatenate([np.full(n0, v_static), np.full(n1, np.nan)])
    b = np.zeros(n0 + n1)
    out = run_c(d, {"voltage_v": v, "base_position_m": b}, precision="single")[:, 0]
    held = out[n0 - 1]
    assert held == pytest.approx(100e-9, rel=1e-3)  # the estimate of the steady force
    assert np.max(np.abs(out[n0:] - held)) <= 1e-6 * held  # held: no drift, no growth


# ---------------------------------------------------------------------------
# the controller's safe state (item 11), C and Python

def _ctrl_inputs(n, fd=100e-9):
    cols = {"voltage_v": np.zeros(n), "stage_position_m": np.full(n, 2e-6),
            "desired_force_n": np.full(n, fd), "desired_force_rate_n_per_s": np.zeros(n),
            "desired_force_accel_n_per_s2": np.zeros(n)}
    return cols


@pytest.mark.parametrize("controller", ["mrcpe", "pi"])
@pytest.mark.parametrize("column", ["desired_force_n", "desired_force_rate_n_per_s",
                                    "desired_force_accel_n_per_s2"])
def test_c_non_finite_demand_holds_the_command_and_recovers(ctrl_design, run_c, controller,
                                                            column):
    d = ctrl_design(controller)
    n = 400
    cols = _ctrl_inputs(n)
    cols[column][100] = np.nan
    cols[column][101] = np.inf
    out = run_c(d, cols)
    u = out[:, 1]
    assert np.all(np.isfinite(u))
    assert u[100] == u[99] and u[101] == u[99]  # held
    ref = run_c(d, _ctrl_inputs(n))[:, 1]
    # the demand is lost for two periods only: the command keeps responding to it
    assert np.max(np.abs(u[200:] - ref[200:])) <= 0.05 * np.max(np.abs(ref))
    assert not np.allclose(u[300:], u[99])


def _loop(controller, faults):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return simulate_loop(presets.prc400(), sample=Spring(5.0), trajectory="step:1e-7",
                             duration=0.25, faults=faults, controller=controller)


@pytest.mark.parametrize("controller", ["mrcpe", "pi"])
@pytest.mark.parametrize("drop", [0.01, 0.1])
def test_python_position_dropout_keeps_the_force_near_the_setpoint(controller, drop):
    base = _loop(controller, None).signals
    r = _loop(controller, Faults(dropouts=((0.05, 0.05 + drop),), dropout_sensor="position"))
    s = r.signals
    k = int(0.04 * 100e3)  # after the approach transient
    peak_free = np.max(base["true_force"][k:])
    assert np.max(s["true_force"][k:]) <= max(1.1 * 1e-7, 1.02 * peak_free)
    assert r.events["safe_hold_steps"] == round(drop * 100e3)
    assert r.events["voltage_limit_steps"] == 0
    lo, hi = Stage().voltage_limits
    assert np.all((s["stage_command"] > lo) & (s["stage_command"] < hi))
    held = s["safe_hold"] > 0
    assert np.all(np.diff(s["stage_command"])[held[1:]] == 0.0)  # the command is held
    # after the dropout the force returns to the setpoint
    assert abs(np.mean(s["true_force"][-2000:]) - 1e-7) <= 2e-9


@pytest.mark.parametrize("law", ["mrcpe", "pi"])
def test_python_controller_period_holds_on_a_non_finite_demand(law):
    """The loop's controller period (kernels.controller): a NaN or infinite
    demand holds the command, leaves the integrals and observers untouched
    and says so; a finite one acts."""
    from piezocantilever.kernels import loop as kloop
    from piezocantilever.kernels.controller import controller_period
    from piezocantilever.kernels.observers import VSO
    obs = VSO(k0=1e4, k1=0.0, k2=1e7)
    ctrl = kloop.Controller(law=kloop.MRCPE if law == "mrcpe" else kloop.PI, slope=1e3,
                            gain=1e-3, boundary=1e-3, b_hat=1e3, damp=0.0, omega_sq=0.0,
                            kp=1e5, ki=1e8, integrator=0.0, position=obs, velocity=obs)
    act = kloop.Actuator(gain=1e-7, u_lo=-20.0, u_hi=120.0, travel_lo=0.0, travel_hi=1e-5,
                         bw_alpha_g=0.0, bw_beta=0.0, bw_gamma=0.0)
    ref = kloop.Reference(k_c=1.0, k_assumed=5.0, omega_i=100.0, surface=2e-6,
                          tol_track=1e-6, base_ref=2e-6)
    for bad in (np.nan, np.inf):
        for which in range(3):
            fd = [1e-7, 0.0, 0.0]
            fd[which] = bad
            cs = np.array([1e-9, 3.0, 2e-6, 0.0, 0.0])
            o1, o2 = np.array([2e-6, 0.0]), np.zeros(2)
            before = (cs.copy(), o1.copy(), o2.copy())
            u, frozen, clipped, held = controller_period(ctrl, act, ref, *fd, 1e-7, 2e-6,
                                                         False, 20.0, cs, o1, o2, 1e-5, 1.2,
                                                         False, 0.0)
            assert held and u == 20.0 and not frozen and not clipped
            assert all(np.array_equal(a, b) for a, b in zip((cs, o1, o2), before))
    cs = np.array([0.0, 3.0, 2e-6, 0.0, 0.0])
    u, _, _, held = controller_period(ctrl, act, ref, 1e-7, 0.0, 0.0, 0.0, 2e-6, False, 20.0,
                                      cs, np.array([2e-6, 0.0]), np.zeros(2), 1e-5, 1.2,
                                      False, 0.0)
    assert not held and np.isfinite(u) and u != 20.0 and cs[2] != 2e-6


def test_sil_position_dropout_keeps_the_force(cc, ctrl_design, tmp_path):
    from piezocantilever.export.sil import run_sil
    d = ctrl_design("mrcpe")
    export(d, out=tmp_path / "c", name="pc_loop", n_samples=400)
    res = run_sil(d, tmp_path / "c", trajectory="step:1e-7", duration=0.1,
                  faults=Faults(dropouts=((0.04, 0.05),), dropout_sensor="position"))
    a, b = res["results"]
    assert np.max(b.signals["true_force"][4000:]) <= 1.1e-7
    assert np.max(np.abs(b.signals["stage_command"] - a.signals["stage_command"])) <= 1e-9


# ---------------------------------------------------------------------------
# JSON carries every constant the C step uses (item 12)

def _modal_step(tri, c, d, x, u):
    y = d @ u + c @ x
    n = x.shape[0]
    for r in range(n):
        old = x[r]
        acc = tri[r, 1] * old + tri[r, 3] * u[0] + tri[r, 4] * u[1]
        if r > 0:
            acc += tri[r, 0] * prev
        if r < n - 1:
            acc += tri[r, 2] * x[r + 1]
        prev = old
        x[r] = acc
    return y


def _pi_from_json(doc, cols):
    """The PI controller with its Kalman estimator, from the JSON alone."""
    k = {n: np.array(v["data"], float) for n, v in doc["constants"].items()}
    g = {n: float(v) for n, v in k.items() if v.ndim == 0}
    x = np.zeros(int(doc["n_states"]))
    z, pred = 0.0, False
    a0 = g["INITIAL_POSITION"]
    a_hold, f_hat, z_int, u = a0, 0.0, 0.0, a0 / g["STAGE_GAIN"]
    integ = u
    out = []
    for vm, am, fd, fd1, fd2 in zip(*(cols[c] for c in
                                      ("voltage_v", "stage_position_m", "desired_force_n",
                                       "desired_force_rate_n_per_s",
                                       "desired_force_accel_n_per_s2"))):
        a_missing = not np.isfinite(am)
        am = a_hold if a_missing else am
        a_hold = am
        b = -(am - a0)
        if not a_missing:
            if np.isfinite(vm):
                if pred:
                    x, z, pred = x + k["PV"] * z, 0.0, False
                f_hat = _modal_step(k["TRI"], k["C"], k["D"], x, np.array([vm, b]))
            else:
                if not pred:
                    z = k["PW"] @ x
                    x, pred = x - k["PV"] * z, True
                f_hat = k["PC"] @ x + k["PD"] @ np.array([0.0, b]) + g["PCV"] * z
                x = k["PA"] @ x + k["PB"] @ np.array([0.0, b])
                z = z + g["PG"] * b
        if a_missing or not np.isfinite(fd):
            out.append(u)
            continue
        a_d = min(max(a0 + fd / g["K_ASSUMED"] + f_hat / g["K_C"] + z_int, g["TRAVEL_LO"]),
                  g["TRAVEL_HI"])
        clamp = a_d in (g["TRAVEL_LO"], g["TRAVEL_HI"])
        ferr = fd - f_hat
        sat = (u >= g["U_HI"] and ferr > 0) or (u <= g["U_LO"] and ferr < 0)
        if not (clamp or sat or abs(am - a_d) > g["TOL_TRACK"]):
            z_int += g["DT"] * g["OMEGA_I"] * ferr / g["K_ASSUMED"]
        e = a_d - am
        ui = integ + g["DT"] * g["KI"] * e
        u = g["KP"] * e + ui
        if not ((u > g["U_HI"] and e > 0) or (u < g["U_LO"] and e < 0)):
            integ = ui
        u = min(max(u, g["U_LO"]), g["U_HI"])
        out.append(u)
    return np.array(out)


def test_an_implementation_from_the_json_alone_reproduces_the_command(ctrl_design, tmp_path):
    d = ctrl_design("pi")
    r = export(d, out=tmp_path / "j", targets=("json",), n_samples=1500)
    doc = json.loads((r.out / "pc_force.json").read_text())
    comp = doc["constants"]["COMP"]
    k_a, k_c = doc["constants"]["K_ASSUMED"]["data"], doc["constants"]["K_C"]["data"]
    assert comp["data"] == pytest.approx(1 / k_a + 1 / k_c, rel=1e-15) and comp["unit"] == "m/N"
    u = _pi_from_json(doc, r.vectors)
    ref = r.vectors["stage_command_v"]
    assert np.max(np.abs(u - ref)) <= 1e-9 * np.max(np.abs(ref))


def test_mat_carries_the_compliance(ctrl_design, tmp_path):
    import scipy.io
    d = ctrl_design("mrcpe")
    r = export(d, out=tmp_path / "m", targets=("mat",), n_samples=400)
    mat = scipy.io.loadmat(r.out / "pc_force.mat")
    ka, kc = float(mat["K_ASSUMED"][0, 0]), float(mat["K_C"][0, 0])
    assert float(mat["COMP"][0, 0]) == pytest.approx(1 / ka + 1 / kc, rel=1e-15)


# ---------------------------------------------------------------------------
# fast-math, exact numbers, no round-off multiplied, refusal up front (item 13)

def test_fast_math_is_refused(est_design, run_c):
    d = est_design("kalman")
    cols = {"voltage_v": np.zeros(10), "base_position_m": np.zeros(10)}
    with pytest.raises(CompileError, match="-ffast-math"):
        run_c(d, cols, extra_flags=("-ffast-math",))


def test_sample_rate_and_sample_time_literals_are_exact(est_design, tmp_path):
    d = est_design("kalman")
    r = export(d, out=tmp_path / "e", targets=("c", "json"), n_samples=400, precision="single")
    assert r.manifest["sample_rate_hz"] == 100000.0
    doc = json.loads((r.out / "pc_force.json").read_text())
    assert doc["sample_rate_hz"] == 100000.0
    header = (r.out / "pc_force.h").read_text()
    assert re.search(r"#define PC_FORCE_SAMPLE_TIME_S 9\.99999975e-06f ", header)
    assert "#define PC_FORCE_SAMPLE_TIME_S 1e-05 " in generate(d, name="pc_force").header


@pytest.mark.parametrize("name", ["kalman", "inverse", "lpm", "observer"])
@pytest.mark.parametrize("base", ["position", "acceleration"])
def test_no_round_off_coefficient_is_multiplied(est_design, name, base):
    d = est_design(name, base)
    src = generate(d, name="pc_force").source
    for c in d.constants:
        v = np.atleast_2d(c.value)
        if c.name == "D" or v.size < 2:
            continue
        groups = [[0, 1, 2], [3], [4]] if c.name == "TRI" else (
            [[0], [1]] if v.shape[1] == 2 and c.name in ("B", "PB") else [list(range(v.shape[1]))])
        for g in groups:
            block = np.abs(v[:, g])
            tiny = (block > 0) & (block <= ROUND_OFF * block.max())
            assert not tiny.any(), (c.name, block[tiny])
    assert "4.76" not in src


def test_controller_without_sample_is_refused_before_the_design(capsys):
    code, _, err = _run(capsys, "export", "no-such-file.toml", "--controller", "mrcpe",
                        "--out", "never")
    assert code == 2 and "--controller needs --sample" in err


# ---------------------------------------------------------------------------
# one Nyquist rule (item 16)

def test_readme_export_and_loop_rate_share_the_nyquist_rule(tmp_path, capsys):
    code, _, err = _run(capsys, "export", "--preset", "prc400", "--estimator", "kalman",
                        "--modes", "4", "--rate", "100e3", "--target", "c", "--out",
                        str(tmp_path / "port"))
    assert code == 0 and "warning" not in err
    from piezocantilever.estimation import NyquistWarning
    with warnings.catch_warnings():
        warnings.simplefilter("error", NyquistWarning)
        simulate_loop(presets.prc400(), sample=Spring(5.0), trajectory="step:1e-7",
                      duration=0.002, numerics=Numerics(estimator_modes=4))
    # a first mode above Nyquist is said in both: at the loop user's line, and
    # in the export's warnings
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        simulate_loop(presets.prc400(), sample=Spring(5.0), trajectory="step:1e-7",
                      duration=0.002, acquisition=Acquisition(rate_hz=40e3))
    nyq = [w for w in rec if issubclass(w.category, NyquistWarning)]
    assert nyq and "including the first mode" in str(nyq[0].message)
    assert nyq[0].filename == __file__
    d = design_estimator(presets.prc400(), estimator="kalman", rate_hz=40e3)
    assert any("including the first mode" in w for w in d.info["warnings"])
