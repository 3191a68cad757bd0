"""Compiled loops of small least-squares problems (docs/theory.md section
13.7): Cholesky solves and inverses of a few parameters, the thin products
and covariance sandwiches of a fit's Jacobian, the lag products of an
autocorrelation, and the Huber regression of a baseline with its drag scan.

No kernel uses ``fastmath``: every sum runs in the order written here.
"""

from __future__ import annotations

import math

import numpy as np

from .jit import kernel

__all__ = ["solve_spd", "spd_inverse", "block_means", "cross", "weighted_sandwich", "lag_products", "huber_irls",
           "drag_losses"]


@kernel(inline=True)
def _cholesky(A, floor):  # pragma: no cover - compiled
    """(L, True): the lower Cholesky factor of a small symmetric ``A``; (L,
    False) when a pivot is not above ``floor`` times its diagonal entry."""
    p = A.shape[0]
    L = np.zeros((p, p))
    for i in range(p):
        for j in range(i + 1):
            s = A[i, j]
            for q in range(j):
                s -= L[i, q] * L[j, q]
            if i == j:
                if not s > floor * abs(A[i, i]):
                    return L, False
                L[i, i] = math.sqrt(s)
            else:
                L[i, j] = s / L[j, j]
    return L, True


@kernel(inline=True)
def _cholesky_solve(L, b):  # pragma: no cover - compiled
    """x with L L^T x = b, by the two triangular solves."""
    p = b.size
    x = b.copy()
    for i in range(p):
        for q in range(i):
            x[i] -= L[i, q] * x[q]
        x[i] /= L[i, i]
    for i in range(p - 1, -1, -1):
        for q in range(i + 1, p):
            x[i] -= L[q, i] * x[q]
        x[i] /= L[i, i]
    return x


@kernel(inline=True)
def solve_spd(A, b):  # pragma: no cover - compiled
    """x with A x = b for a small symmetric positive definite A (Cholesky);
    False when A is not positive definite."""
    L, ok = _cholesky(A, 0.0)
    if not ok:
        return b * np.nan, False
    return _cholesky_solve(L, b), True


@kernel(entry=True)
def spd_inverse(A):  # pragma: no cover - compiled
    """The inverse of a small symmetric positive definite ``A`` (p, p) by
    its Cholesky factor: (inverse, True), or (NaN, False) when a pivot
    falls below 1e-12 of its diagonal entry (singular or nearly so: the
    caller then takes the pseudo-inverse)."""
    p = A.shape[0]
    L, ok = _cholesky(A, 1e-12)
    if not ok:
        return A * np.nan, False
    out = np.zeros((p, p))
    for c in range(p):
        e = np.zeros(p)
        e[c] = 1.0
        out[:, c] = _cholesky_solve(L, e)
    return out, True


@kernel(entry=True)
def cross(J, K):  # pragma: no cover - compiled
    """J^T K for ``J`` (n, p) and ``K`` (n, q), summed over the rows in order
    (no BLAS threads for these thin products); shape (p, q)."""
    n, p = J.shape
    q = K.shape[1]
    out = np.zeros((p, q))
    for i in range(n):
        for a in range(p):
            ja = J[i, a]
            for b in range(q):
                out[a, b] += ja * K[i, b]
    return out


@kernel(entry=True)
def weighted_sandwich(J, w, r):  # pragma: no cover - compiled
    """The pieces of a weighted least-squares covariance in one pass over
    the samples: A = J^T W^2 J and B = (W^2 J)^T (W^2 J) for the Jacobian
    ``J`` (n, p) and weights ``w`` (n,), (p, p) each, and the weighted sums
    sum w^2 r^2 and sum w^2 of the residuals ``r`` (n,)."""
    n, p = J.shape
    A = np.zeros((p, p))
    B = np.zeros((p, p))
    s_rr = s_w = 0.0
    for i in range(n):
        w2 = w[i] * w[i]
        s_rr += w2 * r[i] * r[i]
        s_w += w2
        for a in range(p):
            ja = J[i, a]
            for b in range(a + 1):
                jj = ja * J[i, b] * w2
                A[a, b] += jj
                B[a, b] += jj * w2
    for a in range(p):
        for b in range(a):
            A[b, a], B[b, a] = A[a, b], B[a, b]
    return A, B, s_rr, s_w


@kernel(entry=True)
def lag_products(x, max_lag):  # pragma: no cover - compiled
    """sum_i x_i x_{i+l} for the lags l = 0 .. ``max_lag`` (< x.size), each
    summed over i in order; the lags are the inner loop (independent
    sums)."""
    n = x.size
    out = np.zeros(max_lag + 1)
    for i in range(n):
        xi = x[i]
        top = min(max_lag, n - 1 - i)
        for lag in range(top + 1):
            out[lag] += xi * x[i + lag]
    return out


@kernel(inline=True)
def _accumulate(G, rhs, XsT, y, i, wi):  # pragma: no cover - compiled
    """G += wi x_i x_i^T (lower triangle), rhs += wi x_i y_i."""
    p = rhs.size
    yi = y[i]
    for a in range(p):
        xa = XsT[a, i] * wi
        if xa == 0.0:  # indicator columns: most rows hold zeros
            continue
        rhs[a] += xa * yi
        for b in range(a + 1):
            G[a, b] += xa * XsT[b, i]


@kernel(entry=True)
def huber_irls(XsT, y, scale, tuning, iterations, sandwich):  # pragma: no cover - compiled
    """Huber regression of ``y`` (n,) on the rows of ``XsT`` (p, n): the
    minimum of sum rho(r_i), rho(r) = r^2 / 2 for |r| <= t and t |r| - t^2 / 2
    beyond, t = ``tuning`` s (docs/theory.md section 13.7): by Newton's
    method at the given ``scale`` s (:func:`_huber_newton`), or, when it is 0,
    by iteratively reweighted least squares with s the 1.4826 MAD of each
    pass's residuals (:func:`_irls`); at most ``iterations`` passes, a ridge
    of 1e-12 of the trace. Returns (coef (p,), weights w = min(1, t / |r|)
    (n,), solved (False: singular, coef NaN), A, B): with ``sandwich``
    A = sum w x x^T and B = sum (w r)^2 x x^T at the end (p, p), else zeros."""
    p, n = XsT.shape
    G = np.zeros((p, p))
    rhs = np.zeros(p)
    for i in range(n):
        _accumulate(G, rhs, XsT, y, i, 1.0)
    solved = False
    if scale > 0.0:
        coef, w, solved, r = _huber_newton(XsT, y, tuning * scale, iterations, G, rhs)
    if not solved:
        coef, w, solved, r = _irls(XsT, y, scale, tuning, iterations, G, rhs)
    A = np.zeros((p, p))
    B = np.zeros((p, p))
    if sandwich and solved:
        for i in range(n):
            wi, wr = w[i], w[i] * r[i]
            wr2 = wr * wr
            for a in range(p):
                xa = XsT[a, i]
                for b in range(a + 1):
                    xx = xa * XsT[b, i]
                    A[a, b] += wi * xx
                    B[a, b] += wr2 * xx
        for a in range(p):
            for b in range(a):
                A[b, a], B[b, a] = A[a, b], B[a, b]
    return coef, w, solved, A, B


@kernel(inline=True)
def _ridged(G):  # pragma: no cover - compiled
    """The symmetric matrix of the lower triangle ``G`` with a ridge of
    1e-12 of its trace."""
    p = G.shape[0]
    A = G.copy()
    tr = 0.0
    for a in range(p):
        tr += A[a, a]
    for a in range(p):
        for b in range(a):
            A[b, a] = A[a, b]
        A[a, a] += 1e-12 * tr
    return A


@kernel(inline=True)
def _residuals(XsT, y, c, r):  # pragma: no cover - compiled
    """The residuals y - c XsT of ``c`` into ``r``, along contiguous rows."""
    p, n = XsT.shape
    r[:] = y
    for a in range(p):
        ca = c[a]
        xa = XsT[a]
        for i in range(n):
            r[i] -= ca * xa[i]


@kernel(inline=True)
def _huber_residuals(XsT, y, c, t, r):  # pragma: no cover - compiled
    """The residuals of ``c`` into ``r`` and the Huber objective sum
    rho(r_i) at threshold ``t``."""
    _residuals(XsT, y, c, r)
    total = 0.0
    for i in range(r.size):
        ar = abs(r[i])
        total += 0.5 * ar * ar if ar <= t else t * ar - 0.5 * t * t
    return total


@kernel(inline=True)
def _huber_newton(XsT, y, t, iterations, G, rhs):  # pragma: no cover - compiled
    """:func:`huber_irls` at the fixed threshold ``t`` by Newton's method on
    the Huber objective from the least squares fit of the normal equations
    ``G`` (lower triangle) and ``rhs`` (docs/theory.md section 13.7: H d =
    sum psi(r_i) x_i, psi(r) = r clipped to [-t, t], the step halved until
    the objective does not rise). Returns (coef, weights, solved, residuals);
    not solved when a step's equations are singular."""
    p, n = XsT.shape
    r = np.empty(n)
    w = np.ones(n)
    c, ok = solve_spd(_ridged(G), rhs)
    if not ok:
        return c, w, False, r
    obj = _huber_residuals(XsT, y, c, t, r)
    # H: the normal equations of the rows within t, updated by the rows
    # that cross t (all rows within at the start: H = G)
    H = G.copy()
    inside = np.ones(n, np.bool_)
    full = False
    r_trial = np.empty(n)
    for _ in range(iterations):
        g, same = _newton_system(XsT, y, r, t, inside, H)
        if same and full:
            break
        d, ok = solve_spd(_ridged(H), g)
        if not ok:
            return c, w, False, r
        trial, obj_trial, full = _halved_step(XsT, y, c, d, t, obj, r_trial)
        if trial is None:
            break
        small = True
        for a in range(p):
            if not abs(trial[a] - c[a]) <= 1e-14 * abs(trial[a]):
                small = False
        c, obj = trial, obj_trial
        r[:] = r_trial
        if small:
            break
    for i in range(n):
        ar = abs(r[i])
        w[i] = 1.0 if ar <= t else 1.0 / max(ar / t, 1e-300)
    return c, w, True, r


@kernel(inline=True)
def _newton_system(XsT, y, r, t, inside, H):  # pragma: no cover - compiled
    """The Newton step's right side g = sum psi(r_i) x_i (p,) and whether
    the set of residuals within ``t`` is ``inside`` (updated in place, with
    ``H`` by the rows that cross)."""
    p, n = XsT.shape
    g = np.zeros(p)
    scratch = np.zeros(p)
    same = True
    for i in range(n):
        ri = r[i]
        within = abs(ri) <= t
        if within != inside[i]:
            same = False
            inside[i] = within
            _accumulate(H, scratch, XsT, y, i, 1.0 if within else -1.0)
        psi = ri if within else (t if ri > 0.0 else -t)
        for a in range(p):
            g[a] += XsT[a, i] * psi
    return g, same


@kernel(inline=True)
def _halved_step(XsT, y, c, d, t, obj, r_trial):  # pragma: no cover - compiled
    """(c + s d, its objective, s == 1) for the first s of 1, 1/2, 1/4, ...
    (40 halvings) at which the Huber objective does not rise above ``obj``
    (residuals into ``r_trial``); (None, obj, False) when none does."""
    step = 1.0
    for _ in range(40):
        trial = c + step * d
        obj_trial = _huber_residuals(XsT, y, trial, t, r_trial)
        if obj_trial <= obj:
            return trial, obj_trial, step == 1.0
        step *= 0.5
    return None, obj, False


@kernel(inline=True)
def _irls(XsT, y, scale, tuning, iterations, G, rhs):  # pragma: no cover - compiled
    """:func:`huber_irls` from the unweighted normal equations ``G`` (lower
    triangle) and ``rhs``, updated in place; returns its (coef, weights,
    solved) and the residuals of coef (n,)."""
    p, n = XsT.shape
    w = np.ones(n)
    coef = np.zeros(p)
    r = np.empty(n)
    for _ in range(iterations):
        c, ok = solve_spd(_ridged(G), rhs)
        if not ok:
            return c, w, False, r
        _residuals(XsT, y, c, r)
        s = scale
        if not scale > 0.0:
            s = 1.4826 * np.median(np.abs(r - np.median(r)))
        if not s > 0.0:
            coef = c
            break
        same = True
        ts = tuning * s
        for i in range(n):
            # |r| <= ts is u = |r| / ts <= 1 (rounding keeps the order), so
            # the division is left to the rows past it
            ar = abs(r[i])
            wi = 1.0 if ar <= ts else 1.0 / max(ar / ts, 1e-300)
            if wi != w[i]:
                same = False
                _accumulate(G, rhs, XsT, y, i, wi - w[i])
                w[i] = wi
        done = same
        if not done:
            done = True
            for a in range(p):
                if not abs(c[a] - coef[a]) <= 1e-8 * abs(c[a]):
                    done = False
        coef = c
        if done:
            break
    return coef, w, True, r


@kernel(entry=True)
def drag_losses(X, y, on_app, h, span, h_effs, scale, tuning, iterations,
                clip):  # pragma: no cover - compiled
    """The loss of the Huber fit of ``y`` (n,) on the columns of ``X`` (n, p)
    with two drag columns span / (h + h_eff), on the approach (``on_app``)
    and on the retract, for each h_eff of ``h_effs`` (k,)
    (:func:`huber_irls` with ``iterations`` passes, the columns scaled to
    unit root mean square): sum min(r^2, clip^2) (r^2 when ``clip`` is 0).
    The normal equations of the columns of ``X`` are summed once. Returns
    (losses (k,), solved (k,))."""
    n, p0 = X.shape
    p = p0 + 2
    losses = np.empty(h_effs.size)
    solved = np.ones(h_effs.size, np.bool_)
    XsT = np.empty((p, n))
    for a in range(p0):
        XsT[a] = X[:, a]
        _unit_rms(XsT[a])
    G0 = np.zeros((p0, p0))
    rhs0 = np.zeros(p0)
    for i in range(n):
        _accumulate(G0, rhs0, XsT, y, i, 1.0)  # the rows of X alone: p0 = rhs0.size
    qa, qr = XsT[p0], XsT[p0 + 1]
    for t in range(h_effs.size):
        for i in range(n):
            q = span / (h[i] + h_effs[t])
            qa[i] = q if on_app[i] else 0.0
            qr[i] = 0.0 if on_app[i] else q
        _unit_rms(qa)
        _unit_rms(qr)
        G = np.zeros((p, p))
        G[:p0, :p0] = G0
        rhs = np.zeros(p)
        rhs[:p0] = rhs0
        for i in range(n):
            yi = y[i]
            for a in range(p0, p):
                xa = XsT[a, i]
                if xa == 0.0:
                    continue
                rhs[a] += xa * yi
                for b in range(a + 1):
                    G[a, b] += xa * XsT[b, i]
        _, _, ok, r = _irls(XsT, y, scale, tuning, iterations, G, rhs)
        solved[t] = ok
        total = 0.0
        for i in range(n):
            total += min(r[i] * r[i], clip * clip) if clip > 0.0 else r[i] * r[i]
        losses[t] = total
    return losses, solved


@kernel(inline=True)
def _unit_rms(v):  # pragma: no cover - compiled
    """``v`` (n,) over its root mean square (1 when zero), in place."""
    s = 0.0
    for i in range(v.size):
        s += v[i] * v[i]
    sc = math.sqrt(s / v.size)
    if sc == 0.0:
        sc = 1.0
    for i in range(v.size):
        v[i] /= sc


@kernel(entry=True)
def block_means(v, m):  # pragma: no cover - compiled
    """Means of consecutive blocks of ``m`` samples of ``v`` (n,), the last
    block the rest; each block summed in order."""
    n = v.size
    k = (n + m - 1) // m
    out = np.empty(k)
    for b in range(k):
        lo, hi = b * m, min(n, (b + 1) * m)
        s = 0.0
        for i in range(lo, hi):
            s += v[i]
        out[b] = s / (hi - lo)
    return out
