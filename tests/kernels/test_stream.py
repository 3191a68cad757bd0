"""Streaming long runs to disk: the file holds exactly what one in-memory
run gives, in formats read directly by h5py and numpy; nothing half-written."""

import json

import h5py
import numpy as np
import pytest

from piezocantilever import presets
from piezocantilever.kernels import read_stream, signal_inputs, stream_simulation
from piezocantilever.models import dpm
from piezocantilever.models.simulate import run_discrete
from piezocantilever.errors import ParameterError
from piezocantilever.signals import parse_signal

DT = 1e-7
N = 10_007  # not a multiple of the chunk


@pytest.fixture(scope="module")
def model():
    return dpm(presets.prc400(), 4, form="static-correction").realization


@pytest.fixture(scope="module")
def inputs(model):
    force = parse_signal("chirp:1e-7:1e3:2e5", duration=N * DT)
    acc = parse_signal("sine:20:3e4", duration=N * DT)
    return signal_inputs(model, force=force, base_acceleration=acc)


@pytest.mark.parametrize("suffix", [".h5", ".npy"])
def test_stream_equals_one_run(tmp_path, model, inputs, suffix):
    path = tmp_path / f"run{suffix}"
    res = stream_simulation(model, dt=DT, n_samples=N, inputs=inputs, path=path,
                            chunk_size=1000)
    assert res.n_chunks == 11 and res.n_samples == N
    t = np.arange(N) * DT
    dm = model.discretize(DT)
    y_ref, x_ref = run_discrete(dm, inputs(t), return_states=True)
    data = read_stream(path)
    for i, name in enumerate(model.output_names):
        assert np.array_equal(data.columns[name], y_ref[i])
    assert data.dt == DT and data.t0 == 0.0
    np.testing.assert_array_equal(data.time(0, 3), [0.0, DT, 2 * DT])
    # the final state continues the run: state after the last sample
    x_next = dm.Ad @ x_ref[:, -1] + dm.Bd @ inputs(t)[:, -1]
    np.testing.assert_allclose(res.final_state, x_next, rtol=1e-9,
                               atol=1e-9 * np.max(np.abs(x_next)))


def test_files_are_readable_without_the_package(tmp_path, model, inputs):
    h5 = tmp_path / "a.h5"
    npy = tmp_path / "a.npy"
    stream_simulation(model, dt=DT, n_samples=500, inputs=inputs, path=h5,
                      outputs=["voltage"], chunk_size=64)
    stream_simulation(model, dt=DT, n_samples=500, inputs=inputs, path=npy,
                      outputs=["voltage"], chunk_size=64)
    with h5py.File(h5, "r") as f:
        v_h5 = f["voltage"][...]
        assert f["voltage"].attrs["unit"] == "V"
        assert f.attrs["dt"] == DT and f.attrs["n_samples"] == 500
    arr = np.load(npy, mmap_mode="r")
    assert arr.shape == (500,) and arr.dtype.names == ("voltage",)
    assert np.array_equal(arr["voltage"], v_h5)
    meta = json.loads((tmp_path / "a.json").read_text())
    assert meta["outputs"] == ["voltage"] and meta["units"] == ["V"]


def test_paper_inputs_take_the_force_derivatives(model):
    paper = dpm(presets.prc400(), 2, form="static-correction").derivative_inputs
    f = parse_signal("sine:1e-7:1e4", duration=1e-3)
    a = parse_signal("sine:5:2e4", duration=1e-3)
    t = np.linspace(0, 1e-4, 7)
    u = signal_inputs(paper, force=f, base_acceleration=a)(t)
    w = 2 * np.pi * 1e4
    np.testing.assert_allclose(u[1], 1e-7 * np.sin(w * t), atol=1e-22)
    np.testing.assert_allclose(u[2], 1e-7 * w * np.cos(w * t), rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(u[3], -1e-7 * w ** 2 * np.sin(w * t), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(u[0], 5 * np.sin(2 * np.pi * 2e4 * t), atol=1e-13)


def test_interrupted_run_leaves_no_file(tmp_path, model):
    calls = []

    def failing(t):
        calls.append(len(t))
        if len(calls) == 3:
            raise RuntimeError("acquisition stopped")
        return np.zeros((2, len(t)))

    for suffix in (".h5", ".npy"):
        path = tmp_path / f"x{suffix}"
        calls.clear()
        with pytest.raises(RuntimeError, match="acquisition stopped"):
            stream_simulation(model, dt=DT, n_samples=1000, inputs=failing, path=path,
                              chunk_size=100)
        assert not path.exists()
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("kw,match", [
    (dict(path="run.csv"), r"must end in \.h5, \.hdf5 or \.npy"),
    (dict(n_samples=0), "n_samples = 0 must be an integer >= 1"),
    (dict(chunk_size=0), "chunk_size = 0 must be an integer >= 1"),
    (dict(t0=float("nan")), "t0 = nan s must be finite"),
    (dict(inputs=lambda t: np.zeros((3, len(t)))), r"inputs\(t\) returned shape \(3, 10\)"),
    (dict(inputs=lambda t: np.full((2, len(t)), np.nan)), "non-finite value at sample 0"),
    (dict(outputs=["strain"]), "unknown output 'strain'"),
])
def test_bad_stream_arguments(tmp_path, model, kw, match):
    args = dict(dt=DT, n_samples=10, inputs=lambda t: np.zeros((2, len(t))),
                path=tmp_path / "r.h5")
    if "path" in kw:
        kw = dict(kw, path=tmp_path / kw["path"])
    args.update(kw)
    with pytest.raises(ParameterError, match=match):
        stream_simulation(model, **args)


def test_signal_for_unknown_input_is_refused():
    m = dpm(presets.prc400(), 1).realization
    from piezocantilever.models.statespace import LinearModel
    odd = LinearModel(A=m.A, B=m.B[:, :1], C=m.C, D=m.D[:, :1], input_names=("voltage_in",),
                      output_names=m.output_names, state_names=m.state_names)
    with pytest.raises(ParameterError, match="model input 'voltage_in' has no signal"):
        signal_inputs(odd)
