"""Which parameters the calibration data determine: numerical Jacobians and the
identifiability screen of :func:`piezocantilever.calibration.calibrate`
(docs/theory.md section 12)."""

from __future__ import annotations

import numpy as np

from .parameters import calibration_parameter

__all__ = ["jacobian", "screen", "unidentifiable"]


def jacobian(fun, x, lb, ub, step: float = 1e-6) -> np.ndarray:
    """Central differences, one-sided at a bound; shape (n_residuals, n_params)."""
    x = np.asarray(x, float)
    J = np.empty((np.asarray(fun(x)).size, x.size))
    for j in range(x.size):
        h = step * max(1.0, abs(x[j]))
        up, dn = x.copy(), x.copy()
        up[j] = x[j] + h if x[j] + h <= ub[j] else x[j]
        dn[j] = x[j] - h if x[j] - h >= lb[j] else x[j]
        J[:, j] = (np.asarray(fun(up)) - np.asarray(fun(dn))) / (up[j] - dn[j])
    return J


def screen(J, theta, free, nuisance, tol):
    """(name, partners, reason) of a parameter to hold, judged from J, or None."""
    drop = unidentifiable(J, free, nuisance, tol)
    if drop is not None:
        n, partners = drop
        return n, partners, "not identifiable from these data" + (
            f": confounded with {', '.join(partners)}" if partners
            else ": the data do not depend on it")
    # vague: the uncertainty exceeds the value (one theta unit for a parameter that
    # may be zero, a tip mass)
    std = np.sqrt(np.diag(np.linalg.inv(J.T @ J)))
    weak = [(n, sd / max(abs(t), 1e-300)) for n, t, sd in zip(free, theta, std)
            if n not in nuisance and sd > (max(abs(t), 1.0)
                                           if calibration_parameter(n).may_be_zero else abs(t))]
    if weak:
        n, rel = weak[-1]
        return n, [], (f"not determined by these data: its relative uncertainty {rel:.3g} "
                       "exceeds 1")
    return None


def unidentifiable(J: np.ndarray, free: list, nuisance: tuple, tol: float):
    """(name to hold, names confounded with it) for the weakest direction, or None."""
    if J.shape[1] == 0:
        return None
    norms = np.linalg.norm(J, axis=0)
    scale = max(float(norms.max()), 1e-300)
    dead = [n for n, c in zip(free, norms) if c <= tol * scale and n not in nuisance]
    if dead:
        return dead[-1], []
    Js = J / np.where(norms > 0, norms, 1.0)
    _, s, vt = np.linalg.svd(Js, full_matrices=False)
    if s[-1] > tol * s[0]:
        return None
    v = np.abs(vt[-1]) / np.abs(vt[-1]).max()
    support = [n for n, c in zip(free, v) if c > 0.2]
    phys = [n for n in support if n not in nuisance] or support
    bad = phys[-1]
    return bad, [n for n in support if n != bad]
