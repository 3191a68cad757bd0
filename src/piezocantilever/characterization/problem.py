"""The least-squares problems of one segment and their solution
(docs/theory.md sections 13.1, 13.4 and 13.11).

Two problems share one protocol (``model``, ``residual``, ``jac_model``,
``jac_residual``, ``point_weights``, ``x_at``):

:class:`TipProblem`
    f_i = b0 + M g(x_i - x0) at the measured tip positions x_i; linear in
    (M, b0) for a trial x0, so that its profile over x0 is a sum per trial
    (:meth:`TipProblem.profile`).
:class:`SeriesProblem`
    the lever in series (section 13.1): f_i = b0 + M g(d_i), d_i solving
    M g(d) + k d = k (u_i - x0) at each sample's advance u_i.

Both weigh residual i by a weight w_i held fixed during a fit (section
13.4). Uncertainties (:func:`covariance`): the sandwich covariance,
inflated by the residuals' integrated autocorrelation time
(:func:`autocorr_time`), of section 13.11. The per-sample loops of the
power laws are compiled (:mod:`piezocantilever.kernels.indentation`,
section 13.7).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import scipy.fft

from ..contact import ContactLaw
from ..kernels import indentation, regression
from .baseline import inverse

__all__ = ["TipProblem", "SeriesProblem", "contact_weights", "polish", "covariance",
           "Covariance", "sensitivity", "autocorr_time"]

_PROFILE_BLOCK = 16  # trials per block of the profile's sums (they stay in cache)
_DIRECT_LAGS = 64  # lags of the autocorrelation summed directly before an FFT


def _power_code(law: ContactLaw):
    """(c, exponent code) of a power law c d^n the kernels hold, else None."""
    power = law.power()
    code = None if power is None else indentation.exponent_code(power[1])
    return None if code is None else (float(power[0]), code)


class _Weighted:
    """The weighted residuals of a problem with ``f``, held weights ``w``
    (None: ones), ``model`` and ``jac_model``."""

    def point_weights(self, p=None) -> np.ndarray:
        return np.ones(self.f.size) if self.w is None else self.w

    def residual(self, p):
        return self.point_weights() * (self.f - self.model(p))

    def jac_residual(self, p):
        return -self.point_weights()[:, None] * self.jac_model(p)


def _jacobian(d_M, d_x0, offset: bool) -> np.ndarray:
    """The columns d/dM, d/dx0 and, with ``offset``, d/db0 = 1: shape (n, n_p)."""
    return np.column_stack([d_M, d_x0] + ([np.ones_like(d_M)] if offset else []))


def contact_weights(x: np.ndarray, x0: float, width: float) -> np.ndarray:
    """w_i = min(|x_i - x0| / delta_w, 1) (n,); ones when ``width`` is 0."""
    if width <= 0:
        return np.ones(x.size)
    return np.minimum(np.abs(x - x0) / width, 1.0)


@dataclass
class TipProblem(_Weighted):
    """f = b0 + M g(x - x0) at the tip positions ``x`` (docs/theory.md section 13.11).

    ``offset``: whether b0 is a fitted parameter (else ``f`` has it removed);
    ``w``: the held weights (n,), None for ones.
    """

    law: ContactLaw
    x: np.ndarray
    f: np.ndarray
    offset: bool
    w: np.ndarray | None = None
    _order: np.ndarray | None = None  # argsort of x, kept: x does not change
    _sorted: tuple | None = None  # (x, f) in that order
    _held: tuple | None = None  # (w, the weighted sums and columns of _weighted)

    def unweighted(self) -> TipProblem:
        """The same problem with no weights (the order of x kept)."""
        return replace(self, w=None, _held=None)  # the order of x kept

    def _weighted(self) -> tuple:
        """(S_w, S_f, S_ff, xs, R) of the held weights: the totals sum w^2,
        sum w^2 f, sum w^2 f^2, the positions xs in ascending order and the
        rows (w^2 f, w^2, w^2, 1) in that order, kept while ``w`` is the same
        array (a fit holds it)."""
        if self._held is not None and self._held[0] is self.w:
            return self._held[1]
        if self._order is None:
            self._order = np.argsort(self.x, kind="stable")
            self._sorted = (self.x[self._order], self.f[self._order])
        xs, fs = self._sorted
        ws = np.ones(xs.size) if self.w is None else self.w[self._order]
        R, S_w, S_f, S_ff = indentation.weighted_rows(fs, ws)
        out = (S_w, S_f, S_ff, xs, R)
        self._held = (self.w, out)
        return out

    def profile(self, x0s):
        """(sse (k,), coef (k, 1 + offset)) of the weighted linear fit at each
        trial contact point of ``x0s`` (k,).

        The law reaches only the samples past a trial (x > x0); the others
        enter through totals (:meth:`_sums`).
        """
        x0s = np.atleast_1d(np.asarray(x0s, float))
        S_w, S_f, S_ff, xs, R = self._weighted()
        order = np.argsort(x0s, kind="stable")
        sums = np.empty((4, x0s.size))
        sums[:, order] = self._sums(xs, R, x0s[order])
        return indentation.profile_solution(sums, self.x.size, S_w, S_f, S_ff, self.offset)

    def least(self, lo: float, hi: float, n_grid: int):
        """(p, at a bound) of the profile's least over [lo, hi] in one
        compiled search for a power law
        (:func:`~piezocantilever.kernels.indentation.profile_search`, the
        steps of :func:`~piezocantilever.characterization.search.profile_fit`);
        None for another law."""
        pc = _power_code(self.law)
        if pc is None:
            return None
        S_w, S_f, S_ff, xs, R = self._weighted()
        return indentation.profile_search(xs, R, self.x.size, np.array([S_w, S_f, S_ff]),
                                          self.offset, pc[1], pc[0], float(lo), float(hi),
                                          int(n_grid))

    def _sums(self, xs, R, x0s) -> np.ndarray:
        """(4, k): sum g wf, sum g w2, sum g^2 w2, sum g^2 over the samples
        past each trial of ``x0s`` (ascending); ``xs`` ascending, ``R`` =
        (wf, w2, w2, 1) in its order. A power law through the compiled sums
        (:func:`~piezocantilever.kernels.indentation.power_sums`); another
        shape in blocks of trials, each a matrix product over the samples
        past its first trial."""
        pc = _power_code(self.law)
        if pc is not None:
            out = indentation.power_sums(xs, x0s, pc[1], R, 2)
            out[:2] *= pc[0]
            out[2:] *= pc[0] ** 2
            return out
        out = np.empty((4, x0s.size))
        for start in range(0, x0s.size, _PROFILE_BLOCK):
            trials = x0s[start:start + _PROFILE_BLOCK]
            on = int(np.searchsorted(xs, trials[0], side="right"))
            G = self.law.shape(xs[None, on:] - trials[:, None])
            out[:2, start:start + trials.size] = (G @ R[:2, on:].T).T
            G *= G
            out[2:, start:start + trials.size] = (G @ R[2:, on:].T).T
        return out

    def model(self, p):
        return p[0] * self.law.shape(self.x - p[1]) + (p[2] if self.offset else 0.0)

    def x_at(self, p) -> np.ndarray:
        """The tip positions x (n,) [m]."""
        return self.x

    def jac_model(self, p):
        """d model / d p, shape (n, n_p)."""
        d = self.x - p[1]
        return _jacobian(self.law.shape(d), -p[0] * self.law.slope(d), self.offset)


@dataclass
class SeriesProblem(_Weighted):
    """The lever in series (docs/theory.md section 13.1; d_hat = u - x0 < 0 out of
    contact). ``u`` is the advance less the dynamic part of the tip
    deflection (zero for the static deflection); ``f`` the force [N], its
    offset removed unless ``offset`` (then b0 is the third parameter); ``w``
    the held weights (n,), None for ones.
    """

    law: ContactLaw
    u: np.ndarray
    f: np.ndarray
    offset: bool
    k: float  # the lever's stiffness [N/m]
    w: np.ndarray | None = None
    _d: np.ndarray | None = None  # last indentation, the next solve's start
    _last: tuple | None = None  # ((M, x0), the solve's result): residual and Jacobian share it

    def solve(self, M: float, x0: float):
        """(f_hat, d_hat, dd/dM, dd/dx0, g(d_hat), g'(d_hat)), each (n,).

        Newton's method on psi(d) = M g(d) + k d - k (u - x0), clipped to
        [0, u - x0], which converges from any start (docs/theory.md section
        13.1); each solve starts from the last one's indentation. A power
        law through the compiled solve
        (:func:`~piezocantilever.kernels.indentation.series_solve`, each
        sample to its own tolerance); another law by arrays (:meth:`_newton`).
        """
        key = (float(M), float(x0))
        if self._last is not None and self._last[0] == key:
            return self._last[1]
        pc = _power_code(self.law)
        if self._d is None:
            self._d = np.maximum(self.u - x0, 0.0)
        if pc is not None:
            out = indentation.series_solve(self.u, key[1], key[0], self.k, pc[0], pc[1],
                                           self._d)
            out = (M * out[0], out[1], out[2], out[3], out[0], out[4])
        else:
            out = self._newton(M, x0)
        self._last = (key, out)
        return out

    def _newton(self, M: float, x0: float):
        """:meth:`solve` for any law, by arrays: every sample steps until the
        largest step is below 1e-13 of the largest h."""
        h = self.u - x0
        hp = np.maximum(h, 0.0)
        d = np.clip(self._d, 0.0, hp)
        k, law = self.k, self.law
        tol = 1e-13 * float(np.max(hp)) if hp.size else 0.0
        for _ in range(100):
            step = (M * law.shape(d) + k * (d - hp)) / (M * law.slope(d) + k)
            d = np.clip(d - step, 0.0, hp)
            if not float(np.max(np.abs(step))) > tol:
                break
        self._d = d
        g, gp = law.shape(d), law.slope(d)
        D = M * gp + k
        inside = h > 0
        return (M * g, np.where(inside, d, h), np.where(inside, -g / D, 0.0),
                np.where(inside, -k / D, -1.0), g, gp)

    def compiled_polish(self, p0, lo: float, hi: float, iterations: int):
        """:func:`polish` in one compiled pass for a power law
        (:func:`~piezocantilever.kernels.indentation.series_polish`, the same
        steps), None for another law."""
        pc = _power_code(self.law)
        if pc is None:
            return None
        p0 = np.asarray(p0, float)
        if self._d is None:
            self._d = np.maximum(self.u - p0[1], 0.0)
        p, at_bound, sol = indentation.series_polish(
            self.u, self.f, self.point_weights(), self.k, pc[0], pc[1], self.offset,
            p0, float(lo), float(hi), int(iterations), self._d)
        # the solve at p kept, as solve() keeps its last
        self._last = ((float(p[0]), float(p[1])),
                      (p[0] * sol[0], sol[1], sol[2], sol[3], sol[0], sol[4]))
        return p, at_bound

    def indentation(self, p) -> np.ndarray:
        return self.solve(p[0], p[1])[1]

    def model(self, p):
        return self.solve(p[0], p[1])[0] + (p[2] if self.offset else 0.0)

    def jac_model(self, p):
        """d model / d p, shape (n, n_p): df/dM = g k / D, df/dx0 = -M g' k / D
        with D = M g'(d) + k."""
        M = p[0]
        _, _, dd_dM, dd_dx0, g, gp = self.solve(M, p[1])
        return _jacobian(g + M * gp * dd_dM, M * gp * dd_dx0, self.offset)

    def x_at(self, p) -> np.ndarray:
        """The measured tip positions u - (f - b0) / k (n,) [m] at the fitted offset."""
        return self.u - (self.f - (p[2] if self.offset else 0.0)) / self.k

    def normal(self, p, r):
        """(J^T J, J^T r) of the weighted residuals (``r``, which they are at
        ``p``, is recomputed with them) in one compiled pass
        (:func:`~piezocantilever.kernels.indentation.series_normal`)."""
        _, _, dd_dM, dd_dx0, g, gp = self.solve(p[0], p[1])
        out = indentation.series_normal(g, gp, dd_dM, dd_dx0, self.f, self.point_weights(),
                                        float(p[0]), float(p[2]) if self.offset else 0.0,
                                        self.offset)
        return out[:, :-1], out[:, -1]


def polish(prob, p0: np.ndarray, lo: float, hi: float, *, iterations: int = 40
           ) -> tuple[np.ndarray, bool]:
    """All parameters (M, x0[, b0]) together from ``p0`` by Levenberg-Marquardt
    steps (Marquardt, J. SIAM 11, 431, 1963) on the weighted residuals,
    clipped to M >= 0 and lo <= x0 <= hi; (p, at a bound). The lever in
    series with a power law runs these steps compiled
    (:meth:`SeriesProblem.compiled_polish`)."""
    if isinstance(prob, SeriesProblem):
        compiled = prob.compiled_polish(p0, lo, hi, iterations)
        if compiled is not None:
            return compiled
    lb = np.array([0.0, lo] + [-np.inf] * (p0.size - 2))
    ub = np.array([np.inf, hi] + [np.inf] * (p0.size - 2))
    p = np.clip(np.asarray(p0, float), lb, ub)
    r = prob.residual(p)
    cost = float(r @ r)
    lam = 1e-3
    for _ in range(iterations):
        A, g = prob.normal(p, r)
        d = np.sqrt(np.diag(A))
        d[d == 0] = 1.0
        try:
            step = -np.linalg.solve(A / np.outer(d, d) + lam * np.eye(p.size), g / d) / d
        except np.linalg.LinAlgError:  # pragma: no cover
            break
        q = np.clip(p + step, lb, ub)
        rq = prob.residual(q)
        cq = float(rq @ rq)
        if cq <= cost:
            # converged: the step or the cost's decrease below what rounding moves
            done = (cost - cq <= 1e-10 * cost
                    or bool(np.all(np.abs(q - p) <= 1e-9 * (np.abs(p) + 1e-300))))
            p, r, cost, lam = q, rq, cq, max(lam / 10.0, 1e-12)
            if done or cost == 0.0:
                break
        else:
            lam *= 10.0
            if lam > 1e10:
                break
    edge = 1e-9 * max(hi - lo, 1e-300)
    return p, bool(p[1] <= lo + edge or p[1] >= hi - edge or not p[0] > 0)


@dataclass(frozen=True)
class Covariance:
    """The estimate's covariance and the residual figures behind it."""

    cov: np.ndarray  # (n_p, n_p)
    s2: float  # weighted variance of the force residuals [N^2]
    tau: float  # integrated autocorrelation time (1: independent)
    rho1: float  # lag-1 correlation of the residuals
    residuals: np.ndarray  # (n,) [N]
    weights: np.ndarray  # (n,)

    @property
    def sd(self) -> np.ndarray:
        return np.sqrt(np.clip(np.diag(self.cov), 0.0, None))


def covariance(prob, p, *, correlated: bool = True) -> Covariance:
    """The covariance of the estimate ``p`` (docs/theory.md section 13.11); without
    ``correlated`` the residuals are taken as independent (tau = 1)."""
    resid = prob.f - prob.model(p)
    J = np.ascontiguousarray(prob.jac_model(p))
    wts = prob.point_weights(p)
    npar = J.shape[1]
    A, B, s_rr, s_w = regression.weighted_sandwich(J, wts, resid)
    s2 = s_rr / max(s_w - npar, 1.0)
    inner = wts > 0.5
    tau, rho1 = autocorr_time(resid[inner] if np.count_nonzero(inner) >= 8 else resid)
    if not correlated:
        tau = 1.0
    sc = np.sqrt(np.diag(A))
    sc[sc == 0] = 1.0
    Ainv = inverse(A / np.outer(sc, sc)) / np.outer(sc, sc)
    cov = Ainv @ B @ Ainv * s2 * tau
    return Covariance(cov=cov, s2=s2, tau=tau, rho1=rho1, residuals=resid, weights=wts)


def sensitivity(prob, p, v: np.ndarray) -> np.ndarray:
    """dp/ds (n_p,) of the weighted least-squares estimate ``p`` when the data
    ``f`` move by s v (``v`` (n,)): A^-1 J^T W^2 v, A = J^T W^2 J. A term
    removed from the data before the fit with standard error s_v adds
    (dp/ds)(dp/ds)^T s_v^2 to the covariance."""
    J = prob.jac_model(p)
    w2 = prob.point_weights(p) ** 2
    A = regression.cross(J, J * w2[:, None])
    sc = np.sqrt(np.diag(A))
    sc[sc == 0] = 1.0
    g = regression.cross(J, (w2 * v)[:, None])[:, 0]
    return (inverse(A / np.outer(sc, sc)) @ (g / sc)) / sc


def autocorr_time(r: np.ndarray) -> tuple[float, float]:
    """(tau, rho_1): integrated autocorrelation time of ``r`` (initial
    positive sequence) and its lag-1 correlation. The first
    :data:`_DIRECT_LAGS` lags are summed directly
    (:func:`~piezocantilever.kernels.regression.lag_products`); a sequence
    still positive past them takes the lags up to a quarter of its length
    from one FFT, and all of them from another when it is positive still."""
    n = r.size
    if n < 8:
        return 1.0, 0.0
    x = r - r.mean()
    ac = regression.lag_products(x, min(_DIRECT_LAGS, n - 1))
    if ac[0] <= 0:
        return 1.0, 0.0
    rho = ac / ac[0]
    rho1 = float(rho[1])
    if rho1 <= 2.0 / math.sqrt(n):
        return 1.0, rho1
    neg = np.flatnonzero(rho[1:] <= 0)
    for lags in (n // 4, n - 1):  # a quarter of the lags first, all of them if needed
        if neg.size or rho.size >= n or lags < rho.size:
            break
        rho = _fft_lags(x, lags)
        neg = np.flatnonzero(rho[1:] <= 0)
    K = int(neg[0]) if neg.size else n - 1
    tau = 1.0 + 2.0 * float(np.sum(rho[1:K + 1]))
    return float(min(max(tau, 1.0), n / 10.0)), rho1


def _fft_lags(x: np.ndarray, lags: int) -> np.ndarray:
    """The autocorrelation of ``x`` at the lags 0 .. ``lags`` over its value
    at 0, by one FFT long enough that no lag wraps around (n + lags)."""
    m = scipy.fft.next_fast_len(x.size + lags, real=True)
    spec = scipy.fft.rfft(x, m)
    ac = scipy.fft.irfft(spec.real ** 2 + spec.imag ** 2, m)[:lags + 1]
    return ac / ac[0]
