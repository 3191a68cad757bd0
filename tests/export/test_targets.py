"""JSON and MAT targets: strict JSON with the version and the configuration;
the matrices reloaded and run with numpy (a plain loop, and scipy.signal.dlsim
on the filter as designed) reproduce the estimator's output; the CSV loads
with plain pandas and round-trips its doubles."""

import json

import numpy as np
import pytest
import scipy.io
import scipy.signal

import piezocantilever
from piezocantilever.config import sensor_from_dict, sensor_to_dict
from piezocantilever.export import export


def _strict(text):
    def bad(c):
        raise ValueError(f"non-strict JSON constant {c}")
    return json.loads(text, parse_constant=bad)


def _plain_loop(A, B, C, D, U):
    """y[k] = C x[k] + D u[k], x[k+1] = A x[k] + B u[k], with numpy matrices."""
    x = np.zeros(A.shape[0])
    y = np.empty((U.shape[0], C.shape[0]))
    for k, u in enumerate(U):
        y[k] = C @ x + D @ u
        x = A @ x + B @ u
    return y


def _no_nan_record(d, n=1200):
    t = np.arange(n) * d.dt
    rng = np.random.default_rng(1)
    v = 1e-4 * np.sin(2 * np.pi * 2e3 * t) + 1e-6 * rng.standard_normal(n)
    b = 1e-8 * np.sin(2 * np.pi * 1e3 * t)
    est = d.estimator_object
    est.reset()
    y = np.array([est.update(a, c) for a, c in zip(v, b)])
    est.reset()
    return np.column_stack([v, b]), y


@pytest.mark.parametrize("name", ["kalman", "inverse", "lpm"])
def test_json_round_trip_runs_with_numpy(est_design, tmp_path, name):
    d = est_design(name, "position")
    r = export(d, out=tmp_path / "j", targets=("json",), name="pc_force", n_samples=400,
               source="preset prc400")
    doc = _strict((r.out / "pc_force.json").read_text())
    assert doc["piezocantilever_version"] == piezocantilever.__version__
    assert doc["configuration"]["sensor"] == json.loads(json.dumps(sensor_to_dict(d.sensor)))
    # the same sensor reads back (the default resistor offset h/2 written out)
    back = sensor_from_dict(doc["configuration"]["sensor"])
    assert sensor_to_dict(back) == sensor_to_dict(d.sensor)
    assert doc["sample_rate_hz"] == pytest.approx(100e3)
    assert {"force", "base", "voltage", "missing_samples"} <= set(doc["hold_assumptions"])
    for entry in list(doc["constants"].values()) + list(doc["matrices"].values()):
        assert list(np.shape(entry["data"])) == entry["shape"] and entry["unit"]
    m = {k: np.array(v["data"], float) for k, v in doc["matrices"].items()}
    U, ref = _no_nan_record(d)
    scale = np.max(np.abs(ref))
    # the recursion the step runs ...
    y = _plain_loop(m["A_run"], m["B_run"], m["C_run"], m["D_run"], U)[:, 0]
    assert np.max(np.abs(y - ref)) <= 1e-9 * scale
    # ... and the filter as designed, in its own coordinates, through scipy
    sys = (m["A_filter"], m["B_filter"], m["C_filter"][[0]], m["D_filter"][[0]], d.dt)
    _, yd, _ = scipy.signal.dlsim(sys, U)
    assert np.max(np.abs(yd[:, 0] - ref)) <= 1e-9 * scale
    assert not (r.out / "pc_force.c").exists() and (r.out / "test_vectors.csv").exists()


def test_mat_round_trip_runs_with_numpy(est_design, tmp_path):
    d = est_design("kalman", "acceleration")
    r = export(d, out=tmp_path / "m", targets=("mat",), name="pc_force", n_samples=400)
    mat = scipy.io.loadmat(r.out / "pc_force.mat")
    U, ref = _no_nan_record(d)
    U[:, 1] *= 1e4  # an acceleration input
    est = d.estimator_object
    est.reset()
    ref = np.array([est.update(a, c) for a, c in U])
    est.reset()
    y = _plain_loop(mat["A_run"], mat["B_run"], mat["C_run"], mat["D_run"], U)[:, 0]
    assert np.max(np.abs(y - ref)) <= 1e-9 * np.max(np.abs(ref))
    assert str(mat["units"]["TRI"][0, 0][0]).startswith("1, 1, 1")
    assert float(mat["sample_time_s"][0, 0]) == d.dt
    doc = _strict(str(mat["document_json"][0]))
    assert doc["kind"] == "estimator" and doc["realization"] == "modal"


def test_controller_json_carries_every_gain(ctrl_design, tmp_path):
    d = ctrl_design("mrcpe")
    r = export(d, out=tmp_path / "c", targets=("json", "c"), name="pc_loop", n_samples=300)
    doc = _strict((r.out / "pc_loop.json").read_text())
    names = set(doc["constants"])
    # the estimator's own recursion (real modal form here) and its prediction step
    assert d.form == "modal"
    assert {"TRI", "C", "D", "PA", "K_C", "K_ASSUMED", "OMEGA_I", "TOL_TRACK", "U_LO",
            "U_HI", "SLOPE", "GAIN", "BOUNDARY", "B_HAT", "K0_POS", "K1_VEL"} <= names
    assert doc["constants"]["U_HI"]["unit"] == "V" and doc["constants"]["U_HI"]["data"] == 120
    assert doc["controller"] == "mrcpe" and doc["inputs"][4]["unit"] == "N/s^2"
    man = _strict((r.out / "manifest.json").read_text())
    assert man["targets"] == ["json", "c"] and man["kind"] == "controller"


def test_vectors_load_with_plain_pandas_and_round_trip(est_design, tmp_path):
    pd = pytest.importorskip("pandas")
    d = est_design("observer", "position")
    r = export(d, out=tmp_path / "v", name="pc_force", n_samples=500)
    path = r.out / "test_vectors.csv"
    assert not path.read_text().startswith("#")
    df = pd.read_csv(path)
    assert list(df.columns) == ["time_s", "voltage_v", "base_position_m", "force_estimate_n"]
    assert df["voltage_v"].isna().sum() > 0
    from piezocantilever.export.vectors import estimator_record
    cols = estimator_record(d, n=500)
    np.testing.assert_array_equal(df["force_estimate_n"].to_numpy(), cols["force_estimate_n"])
    np.testing.assert_array_equal(df["voltage_v"].to_numpy(), cols["voltage_v"])
