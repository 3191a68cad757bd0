"""The public simulation path on models other than the preset: random stable
modal models and cantilevers with tip masses and resistors off the root,
1-4 inputs and 1-3 outputs, against scipy.signal.lsim(interp=False) (the
exact ZOH) and python-control's discrete forced response; separate inputs,
output selection, out= buffers, chunking, bad input, and simulate_many
against the one-record path."""

import numpy as np
import pytest
import scipy.signal
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from piezocantilever import ParameterError, presets
from piezocantilever.kernels import Simulator
from piezocantilever.models import LinearModel, dpm
from piezocantilever.models.many import simulate_many
from piezocantilever.models.simulate import simulate_linear

DT = 1e-7


def _random_model(rng, n_modes, n_in, n_out):
    """A stable real model of n_modes damped oscillators, random couplings."""
    omega = 2 * np.pi * np.sort(rng.uniform(1e4, 3e6, n_modes))
    zeta = rng.uniform(1e-3, 0.3, n_modes)
    n = 2 * n_modes
    A = np.zeros((n, n))
    A[:n_modes, n_modes:] = np.eye(n_modes)
    A[n_modes:, :n_modes] = -np.diag(omega ** 2)
    A[n_modes:, n_modes:] = -np.diag(2 * zeta * omega)
    B = np.zeros((n, n_in))
    B[n_modes:] = rng.standard_normal((n_modes, n_in)) * omega[:, None]
    C = rng.standard_normal((n_out, n)) * np.r_[omega, np.ones(n_modes)][None, :]
    D = rng.standard_normal((n_out, n_in))
    return LinearModel(A=A, B=B, C=C, D=D, input_names=tuple(f"u{j}" for j in range(n_in)),
                       output_names=tuple(f"y{o}" for o in range(n_out)),
                       state_names=tuple(f"x{i}" for i in range(n)))


def _lsim(model, t, u, x0=None):
    _, y, x = scipy.signal.lsim(model.to_scipy(), np.asarray(u).T, t, X0=x0, interp=False)
    return np.asarray(y).T.reshape(model.n_outputs, -1), np.asarray(x).T


def _rel(a, b):
    return np.max(np.abs(a - b), axis=-1) / np.max(np.abs(b), axis=-1)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2 ** 31), n_modes=st.integers(1, 12), n_in=st.integers(1, 5),
       n_out=st.integers(1, 3), n=st.integers(2, 700))
def test_random_models_match_lsim(seed, n_modes, n_in, n_out, n):
    rng = np.random.default_rng(seed)
    model = _random_model(rng, n_modes, n_in, n_out)
    t = np.arange(n) * DT
    u = rng.standard_normal((n_in, n))
    res = simulate_linear(model, t, list(u))
    y_ref, _ = _lsim(model, t, u)
    assert res.y.shape == (n_out, n)
    assert np.all(_rel(res.y, y_ref) < 1e-9)


@pytest.mark.parametrize("ratio,start,inputs,outputs,n_modes", [
    (0.0, 0.0, ["force"], ["voltage"], 2),
    (1.0, 0.3, ["base_acceleration", "force"], ["voltage", "tip_deflection"], 8),
    (3.0, 0.1, ["force"], ["tip_deflection", "voltage", "w@0.0002"], 16),
    (0.5, 0.5, ["base_acceleration"], ["voltage"], 5),
])
def test_cantilevers_other_than_the_preset_match_lsim(ratio, start, inputs, outputs, n_modes):
    base = presets.prc400()
    L = base.cantilever.length
    pr = base.piezoresistor
    s = base.with_cantilever(tip_mass=ratio * base.beam_mass).with_piezoresistor(
        start=start * L, end=start * L + (pr.end - pr.start))
    cm = dpm(s, n_modes, form="static-correction", points=[2e-4])
    rng = np.random.default_rng(7)
    n = 3000
    t = np.arange(n) * DT
    sig = {"base_acceleration": 10 * rng.standard_normal(n),
           "force": 1e-8 * rng.standard_normal(n)}
    res = cm.simulate(t, outputs=outputs, **{k: sig[k] for k in inputs})
    model = cm.realization.select(inputs=inputs, outputs=outputs)
    y_ref, _ = _lsim(model, t, np.vstack([sig[k] for k in inputs]))
    assert res.output_names == tuple(outputs)
    assert np.all(_rel(res.y, y_ref) < 1e-9)
    for k in ("base_acceleration", "force"):  # inputs left out read back as zero
        assert np.array_equal(res[k], sig[k] if k in inputs else np.zeros(n))


def test_matches_control_discrete_forced_response():
    control = pytest.importorskip("control")
    rng = np.random.default_rng(3)
    model = _random_model(rng, 4, 3, 2)
    t = np.arange(1500) * DT
    u = rng.standard_normal((3, 1500))
    sysd = control.c2d(control.ss(model.A, model.B, model.C, model.D), DT, method="zoh")
    y_ref = control.forced_response(sysd, t, u).outputs
    assert np.all(_rel(simulate_linear(model, t, u).y, y_ref) < 1e-9)


def test_separate_inputs_give_the_bits_of_a_stacked_array():
    rng = np.random.default_rng(4)
    model = _random_model(rng, 6, 3, 2)
    t = np.arange(2000) * DT
    u = rng.standard_normal((3, 2000))
    a = simulate_linear(model, t, u)
    b = simulate_linear(model, t, [u[0].copy(), u[1].copy(), u[2].copy()])
    assert np.array_equal(a.y, b.y)
    assert np.array_equal(b.u, u)


def test_separate_inputs_are_not_copied():
    model = dpm(presets.prc400(), 3).realization
    t = np.arange(100) * DT
    f = np.ones(100) * 1e-7
    a = np.zeros(100)
    res = simulate_linear(model, t, [a, f])
    assert res.inputs[0] is a and res.inputs[1] is f


def test_output_selection_agrees_with_lsim_and_the_full_run():
    rng = np.random.default_rng(5)
    model = _random_model(rng, 5, 2, 3)
    t = np.arange(1000) * DT
    u = rng.standard_normal((2, 1000))
    full = simulate_linear(model, t, u)
    part = simulate_linear(model, t, u, outputs=["y2", "y0"])
    assert part.output_names == ("y2", "y0")
    np.testing.assert_allclose(part.y, full.y[[2, 0]], rtol=1e-12,
                               atol=1e-12 * np.abs(full.y).max())


def test_out_buffer_is_filled_in_place():
    rng = np.random.default_rng(6)
    model = _random_model(rng, 3, 1, 2)
    t = np.arange(800) * DT
    u = rng.standard_normal((1, 800))
    buf = np.full((2 + model.n_states, 800), np.nan)
    res = simulate_linear(model, t, u, return_states=True, out=buf)
    assert np.shares_memory(res.y, buf) and np.shares_memory(res.x, buf)
    ref = simulate_linear(model, t, u, return_states=True)
    assert np.array_equal(buf[:2], ref.y) and np.array_equal(buf[2:], ref.x)
    y_ref, x_ref = _lsim(model, t, u)
    assert np.all(_rel(buf[:2], y_ref) < 1e-9)


@pytest.mark.parametrize("out", [np.zeros((1, 800)), np.zeros((2, 800), np.float32),
                                 np.zeros((800, 2)).T, [[0.0] * 800] * 2])
def test_bad_out_buffers_are_refused(out):
    model = _random_model(np.random.default_rng(0), 2, 1, 2)
    with pytest.raises(ParameterError, match="out .*expected a writeable C-ordered float64"):
        simulate_linear(model, np.arange(800) * DT, np.ones((1, 800)), out=out)


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 2 ** 31), cuts=st.lists(st.integers(0, 1500), max_size=5),
       n_in=st.integers(1, 6), states=st.booleans())
def test_chunks_give_the_bits_of_one_run(seed, cuts, n_in, states):
    rng = np.random.default_rng(seed)
    model = _random_model(rng, 9, n_in, 2)
    dm = model.discretize(DT)
    u = rng.standard_normal((n_in, 1500))
    y1, x1 = Simulator.from_discrete(dm, states=states).run(u)
    sim = Simulator.from_discrete(dm, states=states)
    edges = [0, *sorted(cuts), 1500]
    parts = [sim.run([r[a:b] for r in u]) for a, b in zip(edges[:-1], edges[1:])]
    assert np.array_equal(y1, np.hstack([p[0] for p in parts]))
    if states:
        assert np.array_equal(x1, np.hstack([p[1] for p in parts]))


def _one_line(exc):
    assert "\n" not in str(exc.value)


@pytest.mark.parametrize("make,match", [
    (lambda t, u: (t, [u[0], u[1][:-1]]), "expected 2 1-D arrays of one length"),
    (lambda t, u: (t, u[:, :-1]), "inputs have 999 samples, the time vector 1000"),
    (lambda t, u: (t, u[:1]), r"inputs have shape \(1, 1000\), expected \(2, n_samples\)"),
    (lambda t, u: (t, u[0]), r"inputs have shape \(1000,\)"),
    (lambda t, u: (np.r_[t[:500], t[500:] + 3e-8], u), "not uniformly sampled: step 499"),
    (lambda t, u: (t[::-1].copy(), u), "time must increase"),
    (lambda t, u: (np.where(np.arange(1000) == 300, np.nan, t), u),
     r"time vector holds non-finite values \(t\[300\] = nan s\)"),
    (lambda t, u: (t.reshape(2, 500), u), "time vector must be 1-D"),
])
def test_bad_time_and_input_shapes_are_refused(make, match):
    model = _random_model(np.random.default_rng(1), 2, 2, 1)
    t = np.arange(1000) * DT
    u = np.ones((2, 1000))
    with pytest.raises(ParameterError, match=match) as exc:
        simulate_linear(model, *make(t, u))
    _one_line(exc)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_input_is_named_with_its_sample(bad):
    model = _random_model(np.random.default_rng(1), 3, 2, 1)
    t = np.arange(1000) * DT
    u = np.ones((2, 1000))
    u[1, 777] = bad
    with pytest.raises(ParameterError, match=r"input 'u1' holds a non-finite value .* at "
                                             r"sample 777 \(t = ") as exc:
        simulate_linear(model, t, u)
    _one_line(exc)


@pytest.mark.parametrize("outputs,match", [("y0", "must be a list of output names"),
                                           (["nope"], "unknown output 'nope'"),
                                           ([], "selects no output")])
def test_bad_output_selection(outputs, match):
    model = _random_model(np.random.default_rng(1), 2, 1, 1)
    with pytest.raises(ParameterError, match=match):
        simulate_linear(model, np.arange(10) * DT, np.ones((1, 10)), outputs=outputs)


def test_cantilever_input_of_the_wrong_length():
    m = dpm(presets.prc400(), 2)
    with pytest.raises(ParameterError, match=r"force has shape \(9,\), expected \(10,\)"):
        m.simulate(np.arange(10) * DT, force=np.ones(9))


# -- simulate_many ---------------------------------------------------------------------

def test_many_records_equal_the_serial_loop_bit_for_bit():
    m = dpm(presets.prc400(), 4, form="static-correction")
    rng = np.random.default_rng(8)
    t = np.arange(3000) * DT
    u = np.stack([10 * rng.standard_normal((9, 3000)), 1e-8 * rng.standard_normal((9, 3000))],
                 axis=1)
    batch = simulate_many(m, t, u, outputs=["voltage", "tip_deflection"], workers=2,
                          records_per_task=2)
    serial = simulate_many(m, t, u, outputs=["voltage", "tip_deflection"], workers=1)
    assert batch.y.shape == (9, 2, 3000)
    assert np.array_equal(batch.y, serial.y)
    for i in range(9):
        one = m.simulate(t, base_acceleration=u[i, 0], force=u[i, 1],
                         outputs=["voltage", "tip_deflection"])
        assert np.array_equal(batch.y[i], one.y)
    y_ref, _ = _lsim(m.realization.select(outputs=["voltage", "tip_deflection"]), t, u[4])
    assert np.all(_rel(batch.y[4], y_ref) < 1e-9)
    assert np.array_equal(batch["tip_deflection"], batch.y[:, 1])


def test_many_sensors_each_their_own_model():
    base = presets.prc400()
    models = [dpm(base.with_cantilever(tip_mass=r * base.beam_mass), 3).realization
              for r in (0.0, 0.5, 1.0, 2.0, 3.0)]
    t = np.arange(2000) * DT
    f = 1e-7 * np.ones(2000)
    u = [[np.zeros(2000), f]] * len(models)
    out = np.empty((5, 1, 2000))
    batch = simulate_many(models, t, u, outputs=["voltage"], out=out)
    assert batch.y is out
    for i, m in enumerate(models):
        assert np.array_equal(out[i], simulate_linear(m, t, u[i], outputs=["voltage"]).y)
    assert batch.model_names == tuple(m.name for m in models)


@pytest.mark.parametrize("kw,match", [
    (dict(workers=0), "workers = 0 must be an integer >= 1"),
    (dict(records_per_task=0), "records_per_task = 0 must be"),
    (dict(out=np.zeros((2, 1, 50))), "out must be a writeable C-ordered float64 array"),
    (dict(scheduler=""), "must be an address"),
])
def test_many_bad_options(kw, match):
    if "scheduler" in kw:
        pytest.importorskip("distributed")
    m = dpm(presets.prc400(), 2)
    with pytest.raises(ParameterError, match=match):
        simulate_many(m, np.arange(50) * DT, np.ones((3, 2, 50)), outputs=["voltage"], **kw)


def test_many_non_finite_record_is_named():
    m = dpm(presets.prc400(), 2)
    u = np.ones((4, 2, 50)) * 1e-8
    u[2, 1, 33] = np.nan
    with pytest.raises(ParameterError, match=r"record 2: input 'force' holds a non-finite "
                                             r"value at sample 33"):
        simulate_many(m, np.arange(50) * DT, u, workers=2)


def test_many_models_and_records_must_match():
    m = dpm(presets.prc400(), 2)
    with pytest.raises(ParameterError, match="2 models for 3 records"):
        simulate_many([m, m], np.arange(50) * DT, np.ones((3, 2, 50)))


def test_many_on_a_dask_cluster_gives_the_same_bits(monkeypatch):
    distributed = pytest.importorskip("distributed")
    import os
    src = os.path.dirname(os.path.dirname(os.path.abspath(
        __import__("piezocantilever").__file__)))
    monkeypatch.setenv("PYTHONPATH", src + os.pathsep + os.environ.get("PYTHONPATH", ""))
    m = dpm(presets.prc400(), 3)
    rng = np.random.default_rng(9)
    t = np.arange(1000) * DT
    u = 1e-8 * rng.standard_normal((6, 2, 1000))
    local = simulate_many(m, t, u)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        remote = simulate_many(m, t, u, scheduler=cluster.scheduler_address,
                               records_per_task=2)
        with distributed.Client(cluster) as client:
            via_client = simulate_many(m, t, u, scheduler=client)
    assert np.array_equal(local.y, remote.y)
    assert np.array_equal(local.y, via_client.y)


@pytest.mark.parametrize("module", ["piezocantilever.models.simulate",
                                    "piezocantilever.kernels.modal"])
def test_docstring_examples(module):
    import doctest
    import importlib
    res = doctest.testmod(importlib.import_module(module), verbose=False)
    assert res.attempted > 0 and res.failed == 0
