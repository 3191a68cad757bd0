"""The compiled loops of characterization against their definitions: the
power laws' closed forms, the profile as a weighted least-squares fit at
each trial contact point, the Huber M-estimate, the lever in series, and
the JPK reading against afmformats' own (docs/theory.md section 13)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import scipy.optimize

from piezocantilever.characterization.baseline import robust_lstsq
from piezocantilever.characterization.problem import SeriesProblem, TipProblem
from piezocantilever.contact import Cone, Hertz, Pyramid, SneddonSphere, Spring

AFM = Path(__file__).resolve().parents[1] / "data" / "afm"
LAWS = [Hertz(tip_radius=5e-6), Cone(half_angle=0.3), Pyramid(half_angle=0.3), Spring(),
        SneddonSphere(tip_radius=5e-6)]


@pytest.mark.parametrize("law, c, n", [
    (Hertz(tip_radius=5e-6), 4 / 3 * math.sqrt(5e-6), 1.5),  # Johnson, Contact Mechanics 4.2
    (Cone(half_angle=0.3), 2 / math.pi * math.tan(0.3), 2.0),  # Sneddon 1965
    (Pyramid(half_angle=0.3), 0.7453 * math.tan(0.3), 2.0),  # Bilodeau 1992
    (Spring(), 1.0, 1.0)])
def test_power_laws_are_their_closed_forms(law, c, n):
    assert law.power() == pytest.approx((c, n), rel=1e-15)
    d = np.array([-1e-7, 0.0, 1e-8, 3e-7, 2e-6])
    assert np.allclose(law.shape(d), c * np.maximum(d, 0.0) ** n, rtol=1e-14, atol=0)


def test_sneddon_sphere_is_no_power_law():
    assert SneddonSphere(tip_radius=5e-6).power() is None


def _data(law, seed=0, n=600):
    rng = np.random.default_rng(seed)
    x = np.sort(rng.uniform(0.0, 2e-6, n))
    f = 3e-9 + 2e3 * law.shape(x - 0.8e-6) * (1e-6 / float(law.shape(np.array([1e-6]))[0]))
    return x, f + rng.normal(0.0, 1e-10, n), rng.uniform(0.2, 1.0, n)


@pytest.mark.parametrize("law", LAWS, ids=lambda law: law.name)
@pytest.mark.parametrize("offset", [True, False])
def test_profile_is_the_weighted_least_squares_fit_at_each_trial(law, offset):
    x, f, w = _data(law)
    if not offset:
        f = f - 3e-9
    prob = TipProblem(law, x, f, offset, w=w)
    trials = np.array([1.3e-6, 0.5e-6, 0.8e-6, 0.79e-6, 1.0e-6])  # not in order
    sse, coef = prob.profile(trials)
    for j, x0 in enumerate(trials):
        cols = [law.shape(x - x0)] + ([np.ones_like(x)] if offset else [])
        A = np.column_stack(cols) * w[:, None]
        sc = np.linalg.norm(A, axis=0)  # columns of one size: lstsq's cut-off is relative
        ref = np.linalg.lstsq(A / sc, w * f, rcond=None)[0] / sc
        assert ref[0] > 0  # the law holds: no modulus is clipped at zero
        assert coef[j] == pytest.approx(ref, rel=1e-7)
        r = w * f - A @ ref
        assert sse[j] == pytest.approx(float(r @ r), rel=1e-6)


def test_huber_regression_is_the_huber_m_estimate():
    rng = np.random.default_rng(3)
    n = 2000
    X = np.column_stack([np.ones(n), rng.uniform(-1, 1, n), rng.uniform(0, 5, n)])
    y = X @ np.array([1.0, -2.0, 0.5]) + rng.standard_t(2, n) * 0.1
    scale = 0.1
    coef, cov = robust_lstsq(X, y, scale=scale)
    ref = scipy.optimize.least_squares(lambda b: X @ b - y, np.zeros(3), loss="huber",
                                       f_scale=1.345 * scale, xtol=1e-15, ftol=1e-15,
                                       gtol=1e-15).x
    assert coef == pytest.approx(ref, rel=1e-6, abs=1e-9)
    assert np.all(np.linalg.eigvalsh(cov) > 0)

    def objective(b):  # Huber's rho at t = 1.345 scale
        a, t = np.abs(y - X @ b), 1.345 * scale
        return float(np.sum(np.where(a <= t, 0.5 * a * a, t * a - 0.5 * t * t)))
    assert objective(coef) <= objective(ref) * (1 + 1e-12)
    # the covariance: the sandwich at the final Huber weights and residuals
    r = y - X @ coef
    w = np.minimum(1.0, 1.345 * scale / np.abs(r))
    A = (X * w[:, None]).T @ X
    Xr = X * (w * r)[:, None]
    sandwich = np.linalg.inv(A) @ (Xr.T @ Xr) @ np.linalg.inv(A) * n / (n - 3)
    assert cov == pytest.approx(sandwich, rel=1e-8)


@pytest.mark.parametrize("law", LAWS, ids=lambda law: law.name)
def test_the_lever_in_series_balances_the_law_and_the_lever(law):
    k = 0.05
    u = np.linspace(-1e-6, 3e-6, 400)
    prob = SeriesProblem(law, u, np.zeros_like(u), False, k)
    M, x0 = 2e3 * 1e-6 / float(law.shape(np.array([1e-6]))[0]) * 1e-3, 0.5e-6
    f_hat, d, dd_dM, dd_dx0, g, gp = prob.solve(M, x0)
    h = u - x0
    inside = h > 0
    # M g(d) = k (h - d): the law's force is the lever's
    assert np.allclose(f_hat[inside], k * (h - d)[inside], rtol=1e-10, atol=1e-24)
    assert np.allclose(f_hat, M * law.shape(np.maximum(d, 0.0)), rtol=1e-12, atol=0)
    assert np.array_equal(d[~inside], h[~inside])
    # the derivatives against central differences of fresh solves
    for j, (dM, dx) in enumerate([(1e-6 * M, 0.0), (0.0, 1e-12)]):
        hi = SeriesProblem(law, u, np.zeros_like(u), False, k).solve(M + dM, x0 + dx)[1]
        lo = SeriesProblem(law, u, np.zeros_like(u), False, k).solve(M - dM, x0 - dx)[1]
        num = (hi - lo) / (2 * (dM or dx))
        ana = dd_dM if j == 0 else dd_dx0
        sel = inside & (h > 1e-9)
        assert np.allclose(ana[sel], num[sel], rtol=1e-5, atol=1e-3 * np.max(np.abs(num)))


def test_jpk_files_read_as_afmformats_reads_them():
    afmformats = pytest.importorskip("afmformats")
    from piezocantilever.characterization import read_curves
    n = 0
    for path in sorted(AFM.glob("*.jpk-*")):
        theirs = afmformats.load_data(path)
        ours = read_curves(path)
        assert len(ours) == len(theirs)
        for raw, d in zip(ours, theirs):
            assert np.array_equal(raw.columns["force"], d["force"])
            assert np.array_equal(raw.columns["base_position"], -d["height (measured)"])
            assert raw.attrs["spring_constant"] == d.metadata["spring constant"]
            n += 1
    assert n >= 10


def test_jpk_segment_properties_and_metadata_are_afmformats_own():
    """Within the fast reading, every curve's segment properties and
    metadata are those afmformats' JPK reader computes with jprops."""
    pytest.importorskip("afmformats")
    from afmformats.formats.fmt_jpk.jpk_reader import JPKReader
    from piezocantilever.characterization import afm
    n = 0
    for path in sorted(AFM.glob("*.jpk-*")):
        reader = JPKReader(path)
        keys = [(i, s) for i in range(len(reader)) for s in reader.get_index_segment_numbers(i)]
        theirs = {k: (reader._get_index_segment_properties(*k), dict(reader.get_metadata(*k)))
                  for k in keys}
        with afm._fast_properties():
            fast = JPKReader(path)
            for k in keys:
                prop, md = theirs[k]
                assert fast._get_index_segment_properties(*k) == prop
                assert dict(fast.get_metadata(*k)) == md
                n += 1
            assert {c: list(fast.get_data(c, 0)) for c in ("force", "time", "segment")} == \
                {c: list(reader.get_data(c, 0)) for c in ("force", "time", "segment")}
    assert n >= 20


def test_small_inverse_is_numpys_and_the_pseudo_inverse_where_singular():
    from piezocantilever.characterization.baseline import inverse
    rng = np.random.default_rng(3)
    for p in range(1, 7):
        X = rng.standard_normal((50, p))
        A = X.T @ X
        assert np.allclose(inverse(A), np.linalg.inv(A), rtol=1e-10, atol=0)
        S = np.outer(X[0], X[0])  # rank one
        if p > 1:
            assert np.allclose(inverse(S), np.linalg.pinv(S), rtol=1e-8, atol=1e-12)


def test_hinge_is_the_constrained_least_squares_trial():
    """The hinge scan picks the trial that least squares picks among those
    with c > 0 and |b1| within the bound (numpy's lstsq at each trial)."""
    from piezocantilever.kernels import indentation
    rng = np.random.default_rng(5)
    for trial in range(6):
        n = 400
        a = np.sort(rng.uniform(0, 1e-6, n))
        f = 1e-9 + 2e-3 * (a - a[0]) + 5e3 * np.maximum(a - 6e-7, 0) ** 1.5 \
            + 2e-11 * rng.standard_normal(n)
        cand = np.unique(np.linspace(0, n - 3, 100).astype(int))
        max_slope = 0.01 if trial % 2 else 1e-3
        best = (np.inf, -1)
        for j, c in enumerate(cand):
            X = np.column_stack([np.ones(n), a - a[0], np.maximum(a - a[c], 0) ** 1.5])
            coef, *_ = np.linalg.lstsq(X, f, rcond=None)
            if coef[2] > 0 and abs(coef[1]) <= max_slope:
                sse = float(np.sum((f - X @ coef) ** 2))
                best = min(best, (sse, j))
        got = indentation.hinge_index(a, f, cand, max_slope)
        assert got == best[1]


@pytest.mark.parametrize("offset", [True, False])
def test_profile_search_finds_the_weighted_least_squares_contact_point(offset):
    """The compiled search's (M, x0[, b0]) is the weighted least-squares fit
    of the law: no lower squared residual than the least scipy finds over x0
    (each trial's M and b0 by numpy's lstsq), at the same contact point."""
    from scipy.optimize import minimize_scalar
    from piezocantilever.characterization.problem import TipProblem
    from piezocantilever.contact import Hertz
    law = Hertz(tip_radius=10e-6)
    rng = np.random.default_rng(11)
    for _ in range(4):
        n = int(rng.integers(200, 2000))
        x = np.sort(rng.uniform(0, 1e-6, n))
        x0_true = rng.uniform(3e-7, 6e-7)
        f = 2e3 * law.shape(x - x0_true) + (1e-10 if offset else 0) \
            + 3e-11 * rng.standard_normal(n)
        prob = TipProblem(law, x, f, offset)
        prob.w = np.minimum(np.abs(x - x0_true) / 1e-7, 1.0)

        def sse(x0):
            X = np.column_stack([law.shape(x - x0)] + ([np.ones(n)] if offset else []))
            coef, *_ = np.linalg.lstsq(X * prob.w[:, None], f * prob.w, rcond=None)
            return float(np.sum((prob.w * (f - X @ coef)) ** 2))
        ref = minimize_scalar(sse, bounds=(x0_true - 5e-8, x0_true + 5e-8), method="bounded",
                              options={"xatol": 1e-13})
        p, at_bound = prob.least(0.0, 1e-6, 200)
        assert not at_bound
        # within the search's resolution: far below the 1/n of one standard error
        assert sse(p[1]) <= ref.fun * (1 + 1e-5)
        assert abs(p[1] - ref.x) < 2e-10


@pytest.mark.parametrize("offset", [True, False])
def test_series_polish_reaches_the_least_squares_minimum(offset):
    """The compiled Levenberg-Marquardt steps on the lever in series end
    where scipy's least_squares ends on the same weighted residuals."""
    from scipy.optimize import least_squares
    from piezocantilever.characterization.problem import SeriesProblem, polish
    from piezocantilever.contact import Hertz
    rng = np.random.default_rng(2)
    law, k, n = Hertz(tip_radius=5e-6), 0.05, 800
    u = np.sort(rng.uniform(0, 2e-6, n))
    truth = np.array([3e3, 8e-7] + ([1e-10] if offset else []))
    f = SeriesProblem(law, u, np.zeros(n), offset, k).model(truth) \
        + 1e-11 * rng.standard_normal(n)
    prob = SeriesProblem(law, u, f, offset, k)
    prob.w = np.minimum(np.abs(u - 8e-7) / 2e-7, 1.0)
    start = truth * np.r_[1.3, 1.05, [0.5] * offset]
    p, at_bound = polish(prob, start, 0.0, 1.5e-6)
    ref = least_squares(lambda q: SeriesProblem(law, u, f, offset, k, w=prob.w).residual(q),
                        start, x_scale=np.abs(start), xtol=1e-14, ftol=1e-14, gtol=1e-14)
    assert not at_bound
    cost = float(np.sum(prob.residual(p) ** 2))
    assert cost <= 2 * ref.cost * (1 + 1e-9)  # least_squares' cost is half the sum
    # the same point, to a hundredth of a standard error (J^T J of the residuals;
    # the steps stop when the cost falls by less than 1e-10 of itself)
    J = prob.jac_residual(ref.x)
    sd = np.sqrt(np.diag(np.linalg.inv(J.T @ J)) * 2 * ref.cost / (n - p.size))
    assert np.all(np.abs(p - ref.x) <= 1e-2 * sd)


@pytest.mark.parametrize("phi", [0.0, 0.3, 0.9, 0.98, 0.995])
def test_autocorrelation_time_is_the_initial_positive_sequence_of_numpys_correlation(phi):
    """tau and rho_1 as numpy's full correlation gives them (lags past the
    directly summed ones included: phi = 0.995 stays positive for hundreds)."""
    from piezocantilever.characterization.problem import autocorr_time
    rng = np.random.default_rng(4)
    n = 3000
    e = rng.standard_normal(n)
    r = np.empty(n)
    r[0] = e[0]
    for i in range(1, n):
        r[i] = phi * r[i - 1] + e[i]
    x = r - r.mean()
    rho = np.correlate(x, x, "full")[n - 1:]
    rho = rho / rho[0]
    neg = np.flatnonzero(rho[1:] <= 0)
    K = int(neg[0]) if neg.size else n - 1
    tau_ref = 1.0 if rho[1] <= 2 / np.sqrt(n) else min(max(1 + 2 * rho[1:K + 1].sum(), 1), n / 10)
    tau, rho1 = autocorr_time(r)
    assert rho1 == pytest.approx(rho[1], rel=1e-9, abs=1e-12)
    assert tau == pytest.approx(tau_ref, rel=1e-9)
    if phi == 0.995:
        assert K > 64


def test_covariance_is_the_weighted_sandwich():
    """covariance(..., correlated=False) is A^-1 J^T W^4 J A^-1 s^2 with
    A = J^T W^2 J and s^2 the weighted residual variance, by numpy."""
    from piezocantilever.characterization.problem import SeriesProblem, TipProblem, covariance
    from piezocantilever.contact import Hertz
    rng = np.random.default_rng(8)
    law, n = Hertz(tip_radius=5e-6), 600
    x = np.sort(rng.uniform(0, 2e-6, n))
    w = np.minimum(np.abs(x - 8e-7) / 2e-7, 1.0)
    for prob, p in ((TipProblem(law, x, np.zeros(n), True, w=w), np.array([3e3, 8e-7, 1e-10])),
                    (SeriesProblem(law, x, np.zeros(n), False, 0.05, w=w),
                     np.array([3e3, 8e-7]))):
        prob.f = prob.model(p) + 1e-11 * rng.standard_normal(n)
        cv = covariance(prob, p, correlated=False)
        J, r = prob.jac_model(p), prob.f - prob.model(p)
        w2 = w ** 2
        A = J.T @ (J * w2[:, None])
        s2 = np.sum(w2 * r ** 2) / (np.sum(w2) - p.size)
        Ai = np.linalg.inv(A)
        ref = Ai @ ((J * w2[:, None] ** 2).T @ J) @ Ai * s2
        assert cv.cov == pytest.approx(ref, rel=1e-8)


def test_noise_level_is_the_mad_of_the_differences_by_numpy():
    from piezocantilever.characterization.baseline import noise_level
    rng = np.random.default_rng(9)
    for n in (3, 4, 5, 50, 51, 14000):
        for f in (rng.standard_normal(n).cumsum(), np.round(rng.standard_normal(n) * 3)):
            d = np.diff(f)
            mad = np.median(np.abs(d - np.median(d)))
            ref = 1.4826 * mad / np.sqrt(2) if mad > 0 else np.std(d) / np.sqrt(2)
            assert noise_level(f) == ref


def test_autocorrelation_time_of_a_slow_trend_takes_every_lag():
    """A residual that stays positively correlated past a quarter of its
    length (a slow bow) gets the same tau as numpy's full correlation."""
    from piezocantilever.characterization.problem import autocorr_time
    n = 2000
    t = np.linspace(0.0, 1.0, n)
    r = np.cos(np.pi * t) ** 3 + 1e-3 * np.random.default_rng(1).standard_normal(n)
    x = r - r.mean()
    rho = np.correlate(x, x, "full")[n - 1:]
    rho = rho / rho[0]
    K = int(np.flatnonzero(rho[1:] <= 0)[0])
    assert K > n // 4
    tau_ref = min(max(1 + 2 * rho[1:K + 1].sum(), 1), n / 10)
    assert autocorr_time(r)[0] == pytest.approx(tau_ref, rel=1e-9)


def test_block_means_are_numpys_means_of_each_block():
    from piezocantilever.kernels.regression import block_means
    rng = np.random.default_rng(0)
    for n in (1, 5, 7, 100, 1001):
        for m in (2, 3, 7, 50):
            v = rng.standard_normal(n)
            ref = [np.mean(v[i:i + m]) for i in range(0, n, m)]
            assert block_means(v, m) == pytest.approx(ref, rel=1e-13, abs=1e-15)
