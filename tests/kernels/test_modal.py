"""The compiled ZOH kernels against independent references: the plain
recursion of scipy.signal.lsim (interp=False, the exact ZOH), closed-form
geometric series, and the dense loop; chunked runs against one run."""

import numpy as np
import pytest
import scipy.signal

from piezocantilever import presets
from piezocantilever.kernels import COND_LIMIT, Simulator, modal_form
from piezocantilever.kernels.filters import balanced_eigenvectors
from piezocantilever.models import dpm, lpm
from piezocantilever.models.simulate import run_discrete, simulate_linear
from piezocantilever.models.statespace import LinearModel
from piezocantilever.errors import ParameterError

DT = 1e-7


def _inputs(n_in, n, seed=0):
    rng = np.random.default_rng(seed)
    scale = np.array([1e2, 1e-7, 1e-2, 1e3])[:n_in, None]
    return rng.standard_normal((n_in, n)) * scale


def _lsim(model, u, x0=None):
    t = np.arange(u.shape[1]) * DT
    _, y, x = scipy.signal.lsim(model.to_scipy(), u.T, t, X0=x0, interp=False)
    return np.atleast_2d(y.T).reshape(model.n_outputs, -1), x.T


def _rel(a, b):
    return np.max(np.abs(a - b)) / np.max(np.abs(b))


@pytest.mark.parametrize("n_modes", [2, 8])
@pytest.mark.parametrize("form", ["classical", "static-correction"])
def test_paper_model_voltage_matches_lsim_zoh(n_modes, form):
    """DPM-n with the paper's 4 inputs [S'', f, f', f''] and the voltage output."""
    model = dpm(presets.prc400(), n_modes, form=form).derivative_inputs.select(
        outputs=["voltage"])
    u = _inputs(4, 3000)
    y, _ = run_discrete(model.discretize(DT), u)
    y_ref, _ = _lsim(model, u)
    assert y.shape == (1, 3000)
    assert _rel(y, y_ref) < 1e-9


def test_all_outputs_states_and_initial_state_match_lsim():
    sensor = presets.prc400().with_cantilever(tip_mass=2e-11)
    model = dpm(sensor, 4, form="static-correction", points=[1e-4]).realization
    u = _inputs(2, 2000, seed=1)
    x0 = np.linspace(-1e-9, 1e-9, model.n_states) * np.r_[np.ones(4), 1e5 * np.ones(4)]
    res = simulate_linear(model, np.arange(2000) * DT, u, x0=x0, return_states=True)
    y_ref, x_ref = _lsim(model, u, x0=x0)
    for o in range(model.n_outputs):
        assert _rel(res.y[o], y_ref[o]) < 1e-9
    assert _rel(res.x, x_ref) < 1e-9


def test_lpm_matches_lsim():
    model = lpm(presets.prc400()).realization
    u = _inputs(2, 1500, seed=2)
    y, _ = run_discrete(model.discretize(DT), u)
    y_ref, _ = _lsim(model, u)
    assert _rel(y, y_ref) < 1e-9


def test_first_order_closed_form():
    """x[k+1] = a x[k] + 1, x[0] = 0: x[k] = (1 - a^k) / (1 - a)."""
    a = 0.9
    sim = Simulator(Ad=np.array([[a]]), Bd=np.array([[1.0]]), C=np.array([[1.0]]),
                    D=np.array([[0.0]]))
    y, _ = sim.run(np.ones((1, 50)))
    k = np.arange(50)
    np.testing.assert_allclose(y[0], (1 - a ** k) / (1 - a), rtol=1e-13)


def test_oscillator_closed_form():
    """A rotation by angle w, started at x0 = (1, 0): y[k] = cos(k w)."""
    w = 0.3
    Ad = np.array([[np.cos(w), -np.sin(w)], [np.sin(w), np.cos(w)]])
    sim = Simulator(Ad=Ad, Bd=np.zeros((2, 1)), C=np.array([[1.0, 0.0]]), D=np.zeros((1, 1)),
                    x0=[1.0, 0.0])
    assert sim.method == "modal"
    y, _ = sim.run(np.zeros((1, 200)))
    np.testing.assert_allclose(y[0], np.cos(w * np.arange(200)), atol=1e-13)


def test_nearly_coincident_modes_fall_back_to_dense():
    """A nearly defective pair (eigenvector condition ~ 1/eps) must not run
    modally; the dense loop then still equals lsim."""
    eps = 1e-9
    A = np.array([[-1e3, 1e3, 0.0], [0.0, -1e3 * (1 + eps), 1e3], [0.0, 0.0, -2e3]])
    B = np.array([[0.0], [1.0], [1.0]])
    C = np.array([[1.0, 0.5, 0.2]])
    D = np.zeros((1, 1))
    dm_Ad, dm_Bd = scipy.signal.cont2discrete((A, B, C, D), DT * 1e3, method="zoh")[:2]
    assert balanced_eigenvectors(dm_Ad)[2] > COND_LIMIT
    assert modal_form(dm_Ad, dm_Bd, C, D) is None
    sim = Simulator(Ad=dm_Ad, Bd=dm_Bd, C=C, D=D)
    assert sim.method == "dense"
    u = _inputs(1, 500, seed=3)
    y, _ = sim.run(u)
    t = np.arange(500) * DT * 1e3
    _, y_ref, _ = scipy.signal.lsim((A, B, C, D), u[0], t, interp=False)
    assert _rel(y[0], y_ref) < 1e-9


@pytest.mark.parametrize("outputs,states,method", [
    (["voltage"], False, "auto"),  # folded single-output loop
    (None, False, "auto"),  # several outputs
    (None, True, "auto"),  # with states
    (["voltage"], False, "dense"),
])
def test_chunks_are_bit_identical_to_one_run(outputs, states, method):
    model = dpm(presets.prc400(), 5, form="static-correction").derivative_inputs
    if outputs:
        model = model.select(outputs=outputs)
    dm = model.discretize(DT)
    u = _inputs(4, 5000, seed=4)
    y1, x1 = Simulator.from_discrete(dm, states=states, method=method).run(u)
    sim = Simulator.from_discrete(dm, states=states, method=method)
    parts = [sim.run(u[:, a:b]) for a, b in [(0, 1), (1, 700), (700, 701), (701, 5000)]]
    y2 = np.hstack([p[0] for p in parts])
    assert np.array_equal(y1, y2)
    if states:
        assert np.array_equal(x1, np.hstack([p[1] for p in parts]))
    assert sim.samples == 5000


def test_carried_state_is_the_recursion_state():
    model = dpm(presets.prc400(), 3).realization
    dm = model.discretize(DT)
    u = _inputs(2, 400, seed=5)
    sim = Simulator.from_discrete(dm)
    sim.run(u)
    x = np.zeros(model.n_states)
    for k in range(400):
        x = dm.Ad @ x + dm.Bd @ u[:, k]
    np.testing.assert_allclose(sim.state, x, rtol=1e-9, atol=1e-9 * np.max(np.abs(x)))


def test_mode_hidden_from_the_output_keeps_its_state():
    """An unobservable mode cannot be folded into the output; its state must
    still be carried (and the output is unaffected by it)."""
    sim = Simulator(Ad=np.diag([0.5, 0.25]), Bd=np.ones((2, 1)), C=np.array([[1.0, 0.0]]),
                    D=np.zeros((1, 1)))
    y, _ = sim.run(np.ones((1, 3)))
    np.testing.assert_allclose(y[0], [0.0, 1.0, 1.5], rtol=1e-15)
    np.testing.assert_allclose(sim.state, [1.75, 1.3125], rtol=1e-15)


def _sim(**kw):
    base = dict(Ad=np.eye(2) * 0.5, Bd=np.ones((2, 1)), C=np.ones((1, 2)), D=np.zeros((1, 1)))
    base.update(kw)
    return Simulator(**base)


@pytest.mark.parametrize("kw,match", [
    (dict(method="fast"), "method = 'fast' must be"),
    (dict(Bd=np.ones((3, 1))), "inconsistent discrete model shapes"),
    (dict(D=np.zeros((2, 1))), "inconsistent discrete model shapes"),
    (dict(x0=[1.0, 2.0, 3.0]), r"initial state has shape \(3,\), expected \(2,\)"),
    (dict(Ad=np.array([[1.0, 1.0], [0.0, 1.0]]), method="modal"), "no usable modal form"),
])
def test_bad_construction(kw, match):
    with pytest.raises(ParameterError, match=match):
        _sim(**kw)


@pytest.mark.parametrize("u,match", [
    (np.ones((2, 5)), r"inputs have shape \(2, 5\), expected \(1, n_samples\)"),
    (np.ones(5), r"inputs have shape \(5,\)"),
])
def test_bad_inputs(u, match):
    with pytest.raises(ParameterError, match=match):
        _sim().run(u)


def _mixed_inputs_model(n_in, n_modes=10, seed=5):
    """DPM-n of a heavy-tipped sensor whose two physical inputs are driven
    through n_in signals (B and D mixed by a fixed random matrix): a model
    with any number of inputs whose responses are those of a real beam."""
    rng = np.random.default_rng(seed)
    sensor = presets.prc400().with_cantilever(tip_mass=1e-11)
    m = dpm(sensor, n_modes, form="static-correction").realization
    mix = rng.standard_normal((2, n_in)) * np.array([[1.0], [1e-8]])
    names = tuple(f"u{j}" for j in range(n_in))
    return LinearModel(A=m.A, B=m.B @ mix, C=m.C, D=m.D @ mix, input_names=names,
                       output_names=m.output_names, state_names=m.state_names)


@pytest.mark.parametrize("n_in", [1, 3, 4, 5, 7])
def test_any_number_of_inputs_matches_lsim_zoh(n_in):
    """Inputs 3-4 and 5 and up take their own passes through the loop; each
    count, over two groups of modes and every output, is the exact ZOH."""
    model = _mixed_inputs_model(n_in)
    rng = np.random.default_rng(n_in)
    u = rng.standard_normal((n_in, 2500))
    res = simulate_linear(model, np.arange(2500) * DT, u)
    y_ref, _ = _lsim(model, u)
    for o in range(model.n_outputs):
        assert _rel(res.y[o], y_ref[o]) < 1e-9


@pytest.mark.parametrize("n_in", [4, 6])
def test_chunks_with_many_inputs_are_bit_identical(n_in):
    dm = _mixed_inputs_model(n_in).discretize(DT)
    u = np.random.default_rng(7).standard_normal((n_in, 3001))
    y1, _ = Simulator.from_discrete(dm).run(u)
    sim = Simulator.from_discrete(dm)
    parts = [sim.run(np.ascontiguousarray(u[:, a:b]))[0]
             for a, b in ((0, 1), (1, 700), (700, 2048), (2048, 3001))]
    assert np.array_equal(np.hstack(parts), y1)


@pytest.mark.parametrize("n_modes", [3, 8, 9, 17])
@pytest.mark.parametrize("outputs", [["voltage"], None])
def test_one_group_or_several_each_output_matches_lsim(n_modes, outputs):
    """Up to eight modes (one group) the first output is summed inside the
    recursion, beyond that after it; either way every output is the exact
    ZOH, and a chunked run gives the same bits."""
    sensor = presets.prc400().with_cantilever(tip_mass=5e-12)
    model = dpm(sensor, n_modes, form="static-correction", points=[2e-4]).realization
    if outputs:
        model = model.select(outputs=outputs)
    u = _inputs(2, 3001, seed=n_modes)
    res = simulate_linear(model, np.arange(3001) * DT, u)
    y_ref, _ = _lsim(model, u)
    for o in range(model.n_outputs):
        assert _rel(res.y[o], y_ref[o]) < 1e-9
    sim = Simulator.from_discrete(model.discretize(DT))
    parts = [sim.run(np.ascontiguousarray(u[:, a:b]))[0]
             for a, b in ((0, 1), (1, 129), (129, 1000), (1000, 3001))]
    assert np.array_equal(np.hstack(parts), res.y)


def test_the_real_modal_form_is_a_similarity_with_the_model_poles():
    """The one realisation: T W T^-1 = Ad with W block-diagonal, one 2x2
    rotation block per lightly damped mode, whose eigenvalues are the poles of
    Ad (numpy's eigvals, an independent factorisation); B and C transform
    with T, and the complex notation's mu are those poles."""
    from piezocantilever.kernels.filters import modal_realization
    from piezocantilever.kernels.modal import complex_notation
    dm = dpm(presets.prc400(), 4, form="static-correction").realization.discretize(DT)
    r = modal_realization(dm.Ad, dm.Bd, dm.C, dm.D)
    assert r is not None and r.condition < COND_LIMIT
    assert list(r.block_sizes()) == [2, 2, 2, 2]
    for a, b in ((r.T @ r.W @ r.Tinv, dm.Ad), (r.T @ r.B, dm.Bd), (r.C @ r.Tinv, dm.C)):
        assert np.linalg.norm(a - b) <= 1e-13 * np.linalg.norm(b)
    band = np.zeros_like(r.W, dtype=bool)
    for r0 in r.blocks:
        band[r0:r0 + 2, r0:r0 + 2] = True
    assert np.all(r.W[~band] == 0)
    poles = np.linalg.eigvals(dm.Ad)
    mu = complex_notation(r).mu
    for m in mu:  # each block's mu is a pole (conjugate of the one with Im > 0)
        assert np.min(np.abs(poles - m)) < 1e-12
    assert np.allclose(np.sort(np.abs(poles.imag))[::2], np.sort(np.abs(mu.imag)))
