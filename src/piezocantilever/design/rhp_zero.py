"""The real right-half-plane zero of the exact force-to-voltage map, for
many resistor spans at once: the first root kappa of docs/theory.md section
6.3's Z(kappa) for xi1 = L1/L, xi2 = L2/L, the zero being s = 2 kappa^2 Omega
(and -s). Z is evaluated scaled by e^{-kappa (1 + xi2)}, so it never
overflows. For xi1 = 0 and xi2 = 1/3 or 0.2 it gives theory 6.3's 6.080 and
4.215 omega_1, the sign changes of ``beam.exact.exact_transfer`` on the real
axis (tested), with and without tip mass.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["rhp_zero_kappa"]

_THETA_MAX = 2 * math.pi  # scan kappa (1 - xi2) up to here: past the first root's 3 pi / 4
_SCAN_POINTS = 64
_KAPPA_CAP = 300.0  # beyond: zero above ~1e5 omega_1, reported as NaN


def _zero_function(kappa, xi1, xi2):
    """Z(kappa) of the module docstring times e^{-kappa (1 + xi2)} (no overflow)."""
    def parts(p):  # tau(p) e^{-p} and sinh(p) sin(p) e^{-p}
        e = np.exp(-2 * p)
        sn = np.sin(p)
        return 0.5 * ((1 - e) * np.cos(p) + (1 + e) * sn), 0.5 * (1 - e) * sn

    p1, p2 = kappa * xi1, kappa * xi2
    lag = np.exp(p1 - p2)
    th0, _ = parts(kappa)
    ch = 0.5 * (1 + np.exp(-2 * kappa)) * np.cos(kappa)  # cosh cos e^{-kappa}
    th2, ss2 = parts(p2)
    th1, ss1 = parts(p1)
    return 0.5 * th0 * (th2 - th1 * lag) - ch * (ss2 - ss1 * lag)


# Over 0 <= xi1 < xi2 <= 0.99 the first zero lies at kappa (1 - xi2) in
# [2.15, 3.14] (scanned with 400 points per span); the bracket below holds it
# with margin, and Z is checked positive at points under its lower end, so a
# span for which this would be wrong falls back to the full scan.
_BRACKET = (1.9, 3.6)
_GUARD = (0.4, 0.8, 1.2, 1.6)
_TOL = dict(xatol=0.0, xrtol=1e-13)


def rhp_zero_kappa(xi1: np.ndarray, xi2: np.ndarray) -> np.ndarray:
    """The smallest kappa > 0 with Z(kappa) = 0 for each resistor span.

    Parameters
    ----------
    xi1, xi2 : ndarray, shape (n,)
        Resistor start and end over the beam length, 0 <= xi1 < xi2 <= 1.

    Returns
    -------
    ndarray, shape (n,)
        kappa (relative accuracy 1e-13); the zero is
        s = 2 kappa^2 sqrt(EI / (m L^4)) [rad/s]. NaN where none lies below
        ``min(2 pi / (1 - xi2), 300)``.
    """
    xi1 = np.asarray(xi1, dtype=float)
    xi2 = np.asarray(xi2, dtype=float)
    with np.errstate(divide="ignore"):
        kmax = np.minimum(_THETA_MAX / np.maximum(1.0 - xi2, 0.0), _KAPPA_CAP)
        stretch = np.where(xi2 < 1.0, 1.0 / np.maximum(1.0 - xi2, 1e-300), np.inf)
    lo = np.minimum(_BRACKET[0] * stretch, kmax)
    hi = np.minimum(_BRACKET[1] * stretch, kmax)
    guard = lo[:, None] * (np.array(_GUARD)[None, :] / _BRACKET[0])
    zl = _zero_function(lo, xi1, xi2)
    zh = _zero_function(hi, xi1, xi2)
    zg = _zero_function(guard, xi1[:, None], xi2[:, None])
    fast = (zl > 0) & (zh < 0) & np.all(zg > 0, axis=1) & (hi < kmax)
    out = np.full(len(xi1), np.nan)
    if np.any(fast):
        out[fast] = _root(lo[fast], hi[fast], xi1[fast], xi2[fast])
    slow = np.nonzero(~fast)[0]
    if len(slow):
        out[slow] = _scan(xi1[slow], xi2[slow], kmax[slow])
    return out


def _root(lo, hi, xi1, xi2) -> np.ndarray:
    """The root of Z in each bracket (lo, hi), elementwise."""
    from scipy.optimize import elementwise
    return elementwise.find_root(_zero_function, (lo, hi), args=(xi1, xi2), tolerances=_TOL).x


def _scan(xi1, xi2, kmax):
    """First sign change of Z on a grid up to kmax, refined (the fallback)."""
    grid = np.linspace(0.0, 1.0, _SCAN_POINTS + 1)[1:]
    kap = kmax[:, None] * grid[None, :]  # (n, points)
    z = _zero_function(kap, xi1[:, None], xi2[:, None])
    # Z > 0 below the first grid point (the static slope)
    change = (np.sign(z[:, 1:]) != np.sign(z[:, :-1])) & (z[:, :-1] != 0)
    exact = z[:, 0] == 0
    has = change.any(axis=1)
    first = np.argmax(change, axis=1)
    rows = np.nonzero(has)[0]
    out = np.full(len(xi1), np.nan)
    if len(rows):
        out[rows] = _root(kap[rows, first[rows]], kap[rows, first[rows] + 1], xi1[rows],
                          xi2[rows])
    out[exact] = kap[exact, 0]
    return out
