"""The one recursion family of the linear estimators and the loop
(piezocantilever.kernels.filters): both forms against scipy's dlsim, the
choice of form by the condition limit, and the missing-sample rule."""

import numpy as np
import pytest
import scipy.signal

from piezocantilever import presets
from piezocantilever.estimation import make_estimator
from piezocantilever.kernels import filters

RNG = np.random.default_rng(5)


def _filter(poles):
    """A real stable filter with the given discrete poles, inputs [voltage,
    base], outputs two rows; block-diagonal then mixed by a random basis."""
    blocks = []
    for p in poles:
        if np.iscomplex(p):
            r, th = abs(p), np.angle(p)
            blocks.append(r * np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]]))
        else:
            blocks.append(np.array([[p.real]]))
    n = sum(b.shape[0] for b in blocks)
    W = np.zeros((n, n))
    i = 0
    for b in blocks:
        k = b.shape[0]
        W[i:i + k, i:i + k] = b
        i += k
    S = RNG.standard_normal((n, n)) + 3 * np.eye(n)
    A = S @ W @ np.linalg.inv(S)
    return A, RNG.standard_normal((n, 2)), RNG.standard_normal((2, n)), \
        RNG.standard_normal((2, 2))


def _atol(A, ref):
    """The tolerance against dlsim: both recursions round in the basis they run
    in, so their difference grows with the condition number of A's eigenvector
    matrix (the random mixing basis of :func:`_filter`), from 1e-12 of the
    largest output for a well-conditioned one."""
    return 1e-12 * max(1.0, np.linalg.cond(np.linalg.eig(A)[1])) * np.max(np.abs(ref))


def _dlsim(A, B, C, D, v, b):
    _, y, _ = scipy.signal.dlsim((A, B, C, D, 1.0), np.column_stack([v, b]))
    return y


POLES = [0.95 * np.exp(0.3j), 0.8 * np.exp(1.1j), 0.5, -0.3]


@pytest.mark.parametrize("form", ["auto", "dense"])
def test_both_forms_reproduce_dlsim(form):
    A, B, C, D = _filter(POLES)
    rec, T = filters.build(A, B, C, D, form=form)
    assert rec.form == (filters.MODAL if form == "auto" else filters.DENSE)
    assert (T is None) == (form == "dense")
    v, b = RNG.standard_normal(3000), RNG.standard_normal(3000)
    y = np.empty((3000, 2))
    filters.run(*rec, v, b, y)
    ref = _dlsim(A, B, C, D, v, b)
    np.testing.assert_allclose(y, ref, rtol=0, atol=_atol(A, ref))


def test_nearly_coincident_poles_run_dense():
    # a Jordan-like pair: the eigenvector matrix is singular to working
    # precision, above COND_LIMIT, so the dense form runs (docs/theory.md 10.4)
    A = np.array([[0.9, 1.0], [1e-14, 0.9]])
    lam, V, cond = filters.balanced_eigenvectors(A)
    assert cond > filters.COND_LIMIT
    rec, T = filters.build(A, np.ones((2, 2)), np.ones((1, 2)), np.zeros((1, 2)))
    assert rec.form == filters.DENSE and T is None
    v, b = RNG.standard_normal(500), RNG.standard_normal(500)
    y = np.empty((500, 1))
    filters.run(*rec, v, b, y)
    ref = _dlsim(A, np.ones((2, 2)), np.ones((1, 2)), np.zeros((1, 2)), v, b)
    np.testing.assert_allclose(y, ref, rtol=1e-12)


def test_a_chunked_run_gives_the_same_bits_as_one_run():
    A, B, C, D = _filter(POLES)
    v, b = RNG.standard_normal(1000), RNG.standard_normal(1000)
    one, _ = filters.build(A, B, C, D)
    y1 = np.empty((1000, 2))
    filters.run(*one, v, b, y1)
    two, _ = filters.build(A, B, C, D)
    y2 = np.empty((1000, 2))
    filters.run(*two, v[:317], b[:317], y2[:317])
    for k in range(317, 1000):  # and sample by sample, as a stream does
        assert filters.step(two, v[k], b[k]) == filters.STEPPED
        y2[k] = two.y
    np.testing.assert_array_equal(y1, y2)


def test_a_missing_sample_holds_the_output_and_the_state():
    # without a prediction step a NaN voltage or base is skipped: the record
    # with NaN gives, after it, what the record without that sample gives
    A, B, C, D = _filter(POLES)
    v, b = RNG.standard_normal(400), RNG.standard_normal(400)
    v[100] = np.nan
    b[250:253] = np.nan
    rec, _ = filters.build(A, B, C, D)
    y = np.empty((400, 2))
    filters.run(*rec, v, b, y)
    keep = np.isfinite(v) & np.isfinite(b)
    ref = _dlsim(A, B, C, D, v[keep], b[keep])
    np.testing.assert_allclose(y[keep], ref, rtol=0, atol=_atol(A, ref))
    np.testing.assert_array_equal(y[100], y[99])
    np.testing.assert_array_equal(y[252], y[249])


def test_a_missing_voltage_runs_the_prediction_step():
    A, B, C, D = _filter(POLES)
    PA, PB, PC, PD = _filter([0.9, 0.7 * np.exp(0.5j), 0.2, 0.1, -0.5])
    rec, T = filters.build(A, B, C, D, predictor=(PA, PB, PC, PD))
    v, b = RNG.standard_normal(200), RNG.standard_normal(200)
    v[120:125] = np.nan
    y = np.empty((200, 2))
    filters.run(*rec, v, b, y)
    # reference: the filter, then the predictor from the same (filter-coordinate)
    # state with the voltage input zero, then the filter again
    x = np.zeros(A.shape[0])
    ref = np.empty((200, 2))
    for k in range(200):
        if np.isnan(v[k]):
            u = np.array([0.0, b[k]])
            ref[k] = PC @ x + PD @ u
            x = PA @ x + PB @ u
        else:
            u = np.array([v[k], b[k]])
            ref[k] = C @ x + D @ u
            x = A @ x + B @ u
    np.testing.assert_allclose(y, ref, rtol=0, atol=1e-11 * np.max(np.abs(ref)))
    assert filters.step(rec, np.nan, 0.0) == filters.PREDICTED
    assert filters.step(rec, 0.0, np.nan) == filters.HELD


def test_kalman_streaming_batch_and_the_designed_filter_agree():
    est = make_estimator("kalman", presets.prc400(), dt=1e-5, bandwidth_hz=2e3,
                         warn_nyquist=False)
    f = est.discrete_filter()
    v = 1e-3 * RNG.standard_normal(2000)
    b = 1e-9 * RNG.standard_normal(2000)
    batch = est.update_many_all(v, b)
    est.reset()
    stream = np.array([[est.update(vk, bk)] for vk, bk in zip(v, b)])
    np.testing.assert_array_equal(batch[:, :1], stream)
    ref = _dlsim(f.Ad, f.Bd, f.C, f.D, v, b)
    for j in range(ref.shape[1]):
        np.testing.assert_allclose(batch[:, j], ref[:, j], rtol=0,
                                   atol=1e-9 * np.max(np.abs(ref[:, j])))


@pytest.mark.parametrize("form", ["auto", "dense"])
@pytest.mark.parametrize("poles", [POLES, [0.7], [0.9 * np.exp(0.4j)], [0.6, -0.2]])
@pytest.mark.parametrize("length", [0, 1, 2, 7, 400])
def test_the_batch_loop_steps_like_single_samples(form, poles, length):
    # run_outputs (the batch loop, first output only) against the per-sample step and
    # against dlsim, for 1- and 2-state filters (the modal loop's edge states) too; the
    # recursion keeps every output of the last sample, so a hold after it repeats them
    A, B, C, D = _filter(poles)
    v, b = RNG.standard_normal(length), RNG.standard_normal(length)
    batch, _ = filters.build(A, B, C, D, form=form)
    single, _ = filters.build(A, B, C, D, form=form)
    y1 = np.empty((length, 1))
    assert filters.run_outputs(*batch, v, b, y1) == filters.STEPPED
    y_step = np.empty((length, 2))
    for k in range(length):
        filters.step(single, v[k], b[k])
        y_step[k] = single.y
    np.testing.assert_array_equal(y1[:, 0], y_step[:, 0])
    np.testing.assert_array_equal(batch.x, single.x)
    np.testing.assert_array_equal(batch.y, single.y)
    if length:
        ref = _dlsim(A, B, C, D, v, b)
        np.testing.assert_allclose(y_step, ref, rtol=0, atol=_atol(A, ref))
        y_all = np.empty((length, 2))
        again, _ = filters.build(A, B, C, D, form=form)
        filters.run(*again, v, b, y_all)
        np.testing.assert_array_equal(y_all, y_step)
        held = np.empty((1, 2))
        assert filters.run(*batch, np.zeros(1), np.full(1, np.nan), held) == filters.HELD
        np.testing.assert_array_equal(held[0], y_step[-1])


@pytest.mark.parametrize("name", ["kalman", "inverse", "lpm"])
def test_update_many_force_matches_streaming_across_gaps(name):
    # the force-only batch path, with missing samples in one chunk and not in the next
    est = make_estimator(name, presets.prc400(), dt=1e-6, warn_nyquist=False)
    v = 1e-4 * RNG.standard_normal(3000)
    b = 1e-9 * RNG.standard_normal(3000)
    v[500:510] = np.nan
    b[1200] = np.nan
    f = np.concatenate([est.update_many(v[:1000], b[:1000]),
                        est.update_many(v[1000:], b[1000:])])
    y_last = est.recursion.y.copy()
    est.reset()
    stream = np.array([est.update(vk, bk) for vk, bk in zip(v, b)])
    np.testing.assert_array_equal(f, stream)
    np.testing.assert_array_equal(y_last, est.recursion.y)


@pytest.mark.parametrize("form", ["auto", "dense"])
@pytest.mark.parametrize("predictor", [False, True])
@pytest.mark.parametrize("pattern", ["first", "last", "alternate", "scattered"])
def test_the_batch_loop_follows_the_missing_sample_rule(form, predictor, pattern):
    # stretches of finite samples run the batch loop, the others the per-sample rule
    # (hold, or the prediction step): the same bits as stepping every sample, and
    # after the chunk the recursion holds every output of the last sample not held
    A, B, C, D = _filter(POLES)
    pred = (0.5 * A, B, C, D) if predictor else None
    m = 300
    v, b = RNG.standard_normal(m), RNG.standard_normal(m)
    if pattern == "first":
        v[0] = np.nan
        b[1] = np.nan
    elif pattern == "last":
        b[-1] = np.nan
        v[-2] = np.nan
    elif pattern == "alternate":
        v[::2] = np.nan
        b[1:40:3] = np.nan
    else:
        v[RNG.integers(0, m, 20)] = np.nan
        b[RNG.integers(0, m, 10)] = np.inf
    batch, _ = filters.build(A, B, C, D, form=form, predictor=pred)
    single, _ = filters.build(A, B, C, D, form=form, predictor=pred)
    y1 = np.empty((m, 1))
    status = filters.run_outputs(*batch, v, b, y1)
    y_step = np.empty((m, 2))
    for k in range(m):
        last = filters.step(single, v[k], b[k])
        y_step[k] = single.y
    assert status == last
    np.testing.assert_array_equal(y1[:, 0], y_step[:, 0])
    np.testing.assert_array_equal(batch.x, single.x)
    np.testing.assert_array_equal(batch.y, single.y)
