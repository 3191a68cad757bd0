"""Compiled loops of force-curve characterization (docs/theory.md section
13.7) for the power laws g(d) = c d^n of :mod:`piezocantilever.contact`
(:meth:`~piezocantilever.contact.base.ContactLaw.power`), named by the
exponent's code: :data:`LINEAR` (n = 1), :data:`THREE_HALVES` (1.5),
:data:`SQUARE` (2). The kernels take the unit shape d^n; the coefficient c
scales their results. Their small least-squares pieces are
:mod:`piezocantilever.kernels.regression`.
"""

from __future__ import annotations

import math

import numpy as np

from .jit import kernel
from .regression import solve_spd

__all__ = ["LINEAR", "THREE_HALVES", "SQUARE", "exponent_code", "power_sums", "weighted_rows",
           "profile_solution", "profile_search", "hinge_index", "series_solve", "series_normal",
           "series_polish"]

LINEAR, THREE_HALVES, SQUARE = 0, 1, 2
_CODES = {1.0: LINEAR, 1.5: THREE_HALVES, 2.0: SQUARE}


def exponent_code(n: float) -> int | None:
    """The code of exponent ``n``, None when no kernel here holds it."""
    return _CODES.get(float(n))


@kernel(inline=True)
def _unit(d, code):  # pragma: no cover - compiled
    """d^n for d > 0 (0 below), n named by ``code``."""
    if d <= 0.0:
        return 0.0
    if code == LINEAR:
        return d
    if code == THREE_HALVES:
        return d * math.sqrt(d)
    return d * d


@kernel(inline=True)
def _unit_slope(d, code):  # pragma: no cover - compiled
    """n d^(n-1) for d > 0 (0 below)."""
    if d <= 0.0:
        return 0.0
    if code == LINEAR:
        return 1.0
    if code == THREE_HALVES:
        return 1.5 * math.sqrt(d)
    return 2.0 * d


@kernel(entry=True)
def power_sums(x, x0s, code, R, n_linear):  # pragma: no cover - compiled
    """Sums over the samples past each trial point (x_i > x0_j) of
    h_ij = (x_i - x0_j)^n times each row of ``R`` (4, n): h for the first
    ``n_linear`` rows (2 or 3), h^2 for the others; shape (4, k). ``x`` (n,),
    ``x0s`` (k,) ascending; the inner loop runs over the trials below each
    sample (independent accumulators)."""
    k = x0s.size
    out = np.zeros((4, k))
    o0, o1, o2, o3 = out[0], out[1], out[2], out[3]
    m = 0  # the trials with x0 < x_i, moved from the last sample's (x mostly ascends)
    for i in range(x.size):
        xi = x[i]
        while m < k and x0s[m] < xi:
            m += 1
        while m > 0 and not x0s[m - 1] < xi:
            m -= 1
        a, b, c, e = R[0, i], R[1, i], R[2, i], R[3, i]
        for j in range(m):
            h = _unit(xi - x0s[j], code)
            hh = h * h
            o0[j] += h * a
            o1[j] += h * b
            o2[j] += (h if n_linear == 3 else hh) * c
            o3[j] += hh * e
    return out


@kernel(entry=True)
def weighted_rows(f, w):  # pragma: no cover - compiled
    """The rows (w^2 f, w^2, w^2, 1) (4, n) that :func:`power_sums` takes
    for forces ``f`` and weights ``w`` (n,), and the totals sum w^2,
    sum w^2 f and sum w^2 f^2, in one pass."""
    n = f.size
    R = np.empty((4, n))
    s_w = s_f = s_ff = 0.0
    for i in range(n):
        w2 = w[i] * w[i]
        wf = w2 * f[i]
        R[0, i], R[1, i], R[2, i], R[3, i] = wf, w2, w2, 1.0
        s_w += w2
        s_f += wf
        s_ff += wf * f[i]
    return R, s_w, s_f, s_ff


@kernel(inline=True)
def _profile_at(xs, R, n, totals, offset, code, c, x0s):  # pragma: no cover - compiled
    """(sse, coef) of the weighted linear fit at each trial of ``x0s`` (any
    order): :func:`power_sums` of the law c d^n over the trials in
    ascending order, then :func:`profile_solution`."""
    order = np.argsort(x0s, kind="mergesort")
    sorted_sums = power_sums(xs, x0s[order], code, R, 2)
    sums = np.empty_like(sorted_sums)
    for t in range(x0s.size):
        for q in range(4):
            sums[q, order[t]] = sorted_sums[q, t] * (c if q < 2 else c * c)
    return profile_solution(sums, n, totals[0], totals[1], totals[2], offset)


@kernel(entry=True)
def profile_search(xs, R, n, totals, offset, code, c, lo, hi, n_grid):  # pragma: no cover
    """The least of the profile over x0 in [lo, hi] for the law c d^n by the
    steps of :func:`~piezocantilever.characterization.search.profile_fit`
    (``xs`` ascending, ``R`` its rows and ``totals`` (S_w, S_f, S_ff) as
    :func:`power_sums` and :func:`profile_solution` take them). Returns
    (p = (M, x0[, b0]), at a bound)."""
    grid = np.linspace(lo, hi, n_grid)
    sse, coef = _profile_at(xs, R, n, totals, offset, code, c, grid)
    for _ in range(2):
        j = np.argmin(sse)
        a_, b_ = grid[max(j - 1, 0)], grid[min(j + 1, grid.size - 1)]
        if not b_ > a_:
            break
        fine = np.linspace(a_, b_, 17)
        s2, c2 = _profile_at(xs, R, n, totals, offset, code, c, fine)
        grid = np.concatenate((grid, fine))
        order = np.argsort(grid, kind="mergesort")
        grid = grid[order]
        sse = np.concatenate((sse, s2))[order]
        coef = np.concatenate((coef, c2))[order]
    j = np.argmin(sse)
    x0 = grid[j]
    best = coef[j].copy()
    if 0 < j < grid.size - 1:
        x1, x2, x3 = grid[j - 1], grid[j], grid[j + 1]
        y1, y2, y3 = sse[j - 1], sse[j], sse[j + 1]
        den = (x1 - x2) * (x1 - x3) * (x2 - x3)
        A = (x3 * (y2 - y1) + x2 * (y1 - y3) + x1 * (y3 - y2)) / den if den != 0.0 else 0.0
        if A > 0.0:
            B = (x3 ** 2 * (y1 - y2) + x2 ** 2 * (y3 - y1) + x1 ** 2 * (y2 - y3)) / den
            xv = min(max(-B / (2.0 * A), x1), x3)
            sv, cv = _profile_at(xs, R, n, totals, offset, code, c, np.array([xv]))
            if sv[0] <= sse[j]:
                x0 = xv
                best = cv[0].copy()
    p = np.empty(best.size + 1)
    p[0], p[1] = best[0], x0
    p[2:] = best[1:]
    edge = 1e-6 * (hi - lo)
    return p, bool(x0 <= lo + edge or x0 >= hi - edge or not p[0] > 0.0)


@kernel(entry=True)
def hinge_index(a, f, cand, max_slope):  # pragma: no cover - compiled
    """The trial of ``cand`` (indices into ``a``, ``f`` (n,)) whose hinge
    a_h = a[cand[j]] gives the least squared residual of f = b0 + b1 (a - a_0)
    + c max(a - a_h, 0)^1.5 with c > 0 and |b1| <= ``max_slope``; -1 when
    none does. Each trial's three normal equations (the hinge column scaled
    to unit root mean square, a ridge of 1e-12 of their trace) come from
    :func:`power_sums` and are solved by Cholesky."""
    n = a.size
    us = 0.0
    for i in range(n):
        us += (a[i] - a[0]) ** 2
    us = math.sqrt(us / n)
    if us == 0.0:
        us = 1.0
    R = np.empty((4, n))
    s_u = s_uu = s_f = s_uf = s_ff = 0.0
    for i in range(n):
        un = (a[i] - a[0]) / us
        R[0, i], R[1, i], R[2, i], R[3, i] = 1.0, un, f[i], 1.0
        s_u += un
        s_uu += un * un
        s_f += f[i]
        s_uf += un * f[i]
        s_ff += f[i] * f[i]
    trials = a[cand]
    order = np.argsort(trials, kind="mergesort")
    sums = power_sums(a, trials[order], THREE_HALVES, R, 3)
    best, j_best = np.inf, -1
    A = np.empty((3, 3))
    rhs = np.empty(3)
    for t in range(cand.size):
        hh = sums[3, t]
        hs = math.sqrt(hh / n)
        if hs == 0.0:
            hs = 1.0
        l0, l1, l2 = sums[0, t] / hs, sums[1, t] / hs, sums[2, t] / hs
        A[0, 0], A[1, 1], A[2, 2] = n, s_uu, hh / (hs * hs)
        A[0, 1] = A[1, 0] = s_u
        A[0, 2] = A[2, 0] = l0
        A[1, 2] = A[2, 1] = l1
        ridge = 1e-12 * (A[0, 0] + A[1, 1] + A[2, 2])
        for q in range(3):
            A[q, q] += ridge
        rhs[0], rhs[1], rhs[2] = s_f, s_uf, l2
        coef, ok = solve_spd(A, rhs)
        if not ok or not coef[2] > 0.0 or not abs(coef[1] / us) <= max_slope:
            continue
        sse = s_ff - (coef[0] * rhs[0] + coef[1] * rhs[1] + coef[2] * rhs[2])
        j = order[t]
        if sse < best or (sse == best and j < j_best):
            best, j_best = sse, j
    return j_best


@kernel(entry=True)
def series_solve(u, x0, M, k, c, code, d):  # pragma: no cover - compiled
    """The lever in series at advances ``u`` (n,) for the law M c d^n:
    d_hat solving M c d^n + k d = k h, h = u - x0, by Newton's method clipped
    to [0, h] from ``d`` (n,), updated in place, until the step is below
    1e-13 max(h) (at most 100 steps). Returns (5, n): g(d_hat), the
    indentation (h where h <= 0), dd/dM, dd/dx0 and g'(d_hat)."""
    n = u.size
    hmax = 0.0
    for i in range(n):
        hmax = max(hmax, u[i] - x0)
    tol = 1e-13 * hmax
    Mc = M * c
    out = np.empty((5, n))
    for i in range(n):
        h = u[i] - x0
        hp = max(h, 0.0)
        di = min(max(d[i], 0.0), hp)
        for _ in range(100):
            step = (Mc * _unit(di, code) + k * (di - hp)) / (Mc * _unit_slope(di, code) + k)
            di = min(max(di - step, 0.0), hp)
            if not abs(step) > tol:
                break
        d[i] = di
        g = c * _unit(di, code)
        gp = c * _unit_slope(di, code)
        D = M * gp + k
        out[0, i] = g
        if h > 0.0:
            out[1, i], out[2, i], out[3, i] = di, -g / D, -k / D
        else:
            out[1, i], out[2, i], out[3, i] = h, 0.0, -1.0
        out[4, i] = gp
    return out


@kernel(entry=True)
def series_normal(g, gp, dd_dM, dd_dx0, f, w, M, b0, offset):  # pragma: no cover - compiled
    """The Levenberg-Marquardt normal equations of the lever in series
    (:func:`series_solve`'s g, g', dd/dM, dd/dx0 at each sample, (n,)):
    A = J^T J and J^T r for the weighted residuals r = w (f - M g - b0) and
    their Jacobian J = -w (g + M g' dd/dM, M g' dd/dx0[, 1]); shape (p, p + 1)
    with A in the first p columns, p = 2 + ``offset``."""
    a00 = a01 = a02 = a11 = a12 = a22 = 0.0
    v0 = v1 = v2 = 0.0
    for i in range(g.size):
        wi = w[i]
        mg = M * gp[i]
        j0 = -wi * (g[i] + mg * dd_dM[i])
        j1 = -wi * (mg * dd_dx0[i])
        j2 = -wi
        r = wi * (f[i] - (M * g[i] + b0))
        a00 += j0 * j0
        a01 += j0 * j1
        a11 += j1 * j1
        v0 += j0 * r
        v1 += j1 * r
        a02 += j0 * j2
        a12 += j1 * j2
        a22 += j2 * j2
        v2 += j2 * r
    if offset:
        return np.array([[a00, a01, a02, v0], [a01, a11, a12, v1], [a02, a12, a22, v2]])
    return np.array([[a00, a01, v0], [a01, a11, v1]])


@kernel(inline=True)
def _series_residual(u, f, w, k, c, code, p, offset, d):  # pragma: no cover - compiled
    """(weighted residuals (n,), :func:`series_solve`'s rows) of the lever in
    series at ``p`` = (M, x0[, b0]), from and into the start ``d``."""
    out = series_solve(u, p[1], p[0], k, c, code, d)
    b0 = p[2] if offset else 0.0
    r = np.empty(u.size)
    for i in range(u.size):
        r[i] = w[i] * (f[i] - (p[0] * out[0, i] + b0))
    return r, out


@kernel(entry=True)
def series_polish(u, f, w, k, c, code, offset, p0, lo, hi, iterations,
                  d):  # pragma: no cover - compiled
    """The steps of :func:`~piezocantilever.characterization.problem.polish`
    on the lever in series for the law c d^n, each solve started from the
    last (``d`` updated in place). Returns (p, at a bound,
    :func:`series_solve`'s rows at p)."""
    npar = p0.size
    lb = np.full(npar, -np.inf)
    ub = np.full(npar, np.inf)
    lb[0], lb[1], ub[1] = 0.0, lo, hi
    p = np.minimum(np.maximum(p0, lb), ub)
    r, sol = _series_residual(u, f, w, k, c, code, p, offset, d)
    cost = 0.0
    for i in range(r.size):
        cost += r[i] * r[i]
    lam = 1e-3
    for _ in range(iterations):
        b0 = p[2] if offset else 0.0
        ne = series_normal(sol[0], sol[4], sol[2], sol[3], f, w, p[0], b0, offset)
        A = ne[:, :npar].copy()
        g = ne[:, npar].copy()
        sc = np.empty(npar)
        for a in range(npar):
            sc[a] = math.sqrt(A[a, a]) if A[a, a] > 0.0 else 1.0
        for a in range(npar):
            for b in range(npar):
                A[a, b] /= sc[a] * sc[b]
            A[a, a] += lam
            g[a] /= sc[a]
        step, ok = solve_spd(A, g)
        if not ok:
            break
        q = np.empty(npar)
        for a in range(npar):
            q[a] = min(max(p[a] - step[a] / sc[a], lb[a]), ub[a])
        rq, sq = _series_residual(u, f, w, k, c, code, q, offset, d)
        cq = 0.0
        for i in range(rq.size):
            cq += rq[i] * rq[i]
        if cq <= cost:
            done = cost - cq <= 1e-10 * cost
            if not done:
                done = True
                for a in range(npar):
                    if not abs(q[a] - p[a]) <= 1e-9 * (abs(p[a]) + 1e-300):
                        done = False
            p, r, sol, cost, lam = q, rq, sq, cq, max(lam / 10.0, 1e-12)
            if done or cost == 0.0:
                break
        else:
            lam *= 10.0  # sol stays the solve at p
            if lam > 1e10:
                break
    edge = 1e-9 * max(hi - lo, 1e-300)
    return p, bool(p[1] <= lo + edge or p[1] >= hi - edge or not p[0] > 0.0), sol


@kernel(entry=True)
def profile_solution(sums, n, S_w, S_f, S_ff, offset):  # pragma: no cover - compiled
    """The weighted linear fit f = M g (+ b0) at each trial from its sums
    (:func:`power_sums`' rows sum g w^2 f, sum g w^2, sum g^2 w^2, sum g^2,
    (4, k)) and the totals S_w = sum w^2, S_f = sum w^2 f, S_ff = sum w^2 f^2
    of the ``n`` samples: (sse (k,), coef (k, 1 + offset)). g is scaled by
    its root mean square; a fit whose modulus is not positive (or whose
    normal equations are singular) is scored as the offset alone (M = 0)."""
    k = sums.shape[1]
    sse = np.empty(k)
    coef = np.empty((k, 2 if offset else 1))
    b0 = S_f / S_w if S_w > 0 else 0.0
    for j in range(k):
        gs = math.sqrt(sums[3, j] / n)
        if gs == 0.0:
            gs = 1.0
        a11 = sums[2, j] / (gs * gs)
        r1 = sums[0, j] / gs
        if offset:
            a12 = sums[1, j] / gs
            det = a11 * S_w - a12 * a12
            if not det > 1e-12 * (a11 * S_w):
                det = np.nan
            m = (S_w * r1 - a12 * S_f) / det
            b = (a11 * S_f - a12 * r1) / det
            s = S_ff - m * r1 - b * S_f
            if not (m > 0) or not np.isfinite(s):
                m, b, s = 0.0, b0, S_ff - b0 * S_f
            coef[j, 0], coef[j, 1] = m / gs, b
        else:
            m = r1 / a11 if a11 > 0 else 0.0
            if not m > 0:
                m = 0.0
            s = S_ff - m * r1
            coef[j, 0] = m / gs
        sse[j] = s if not s < 0.0 else 0.0
    return sse, coef
