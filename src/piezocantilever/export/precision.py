"""The criterion of single precision for an export: the expected float32
error of each recursion of the step, relative to its output's full scale
(docs/theory.md sections 14.5, 14.7 and 14.8).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["SINGLE_TOLERANCE", "FLOAT32_UNIT_ROUNDOFF", "rounding_sensitivity",
           "single_precision_criterion", "vso_recursion"]

SINGLE_TOLERANCE = 1e-4  # relative error (of full scale) above which float32 is not enough
FLOAT32_UNIT_ROUNDOFF = 2.0 ** -24


def rounding_sensitivity(A, B, C, D, *, n_freq: int = 1024) -> dict:
    """r and the worst pole of one recursion (docs/theory.md section 14.8).

    ``A`` (n, n), ``B`` (n, m), ``C`` (n,) one output row, ``D`` (m,).
    Returns ``relative_error`` r, ``margin`` 1 - |p| and ``pole`` [re, im]
    of the pole closest to the unit circle, ``kappa`` = r margin / u.
    """
    A = np.atleast_2d(np.asarray(A, float))
    B = np.asarray(B, float).reshape(A.shape[0], -1)
    C, D = (np.asarray(a, float).reshape(-1) for a in (C, D))
    lam = np.linalg.eigvals(A)
    w = np.unique(np.concatenate([np.linspace(0.0, math.pi, n_freq),
                                  np.abs(np.angle(lam))]))
    aA2, aB2, aC2, aD2 = A ** 2, B ** 2, C ** 2, D ** 2
    peak_g, peak_d = np.zeros(B.shape[1]), np.zeros(B.shape[1])
    for wk in w:
        M = np.exp(1j * wk) * np.eye(A.shape[0]) - A
        try:
            H = np.linalg.solve(M, B)
            g = np.linalg.solve(M.T, C)
        except np.linalg.LinAlgError:  # a pole on the grid: the next point decides
            continue
        G = C @ H + D
        aH2, ag2 = np.abs(H) ** 2, np.abs(g) ** 2
        bound = np.sqrt(2.0 * (ag2 @ (aA2 @ aH2 + aB2) + aC2 @ aH2 + aD2))
        peak_g = np.maximum(peak_g, np.abs(G))
        peak_d = np.maximum(peak_d, bound)
    u = FLOAT32_UNIT_ROUNDOFF
    used = peak_g > 0
    r = float(np.max(u * peak_d[used] / peak_g[used])) if used.any() else 0.0
    i = int(np.argmax(np.abs(lam))) if lam.size else 0
    margin = float(max(1.0 - abs(lam[i]), 0.0)) if lam.size else 1.0
    return {"relative_error": r, "margin": margin,
            "pole": [float(lam[i].real), float(lam[i].imag)] if lam.size else [0.0, 0.0],
            "kappa": r * margin / u}


def single_precision_criterion(recursions, *, tolerance: float = SINGLE_TOLERANCE,
                               integrators: int = 0) -> dict:
    """The expected float32 error of the step (docs/theory.md section 14.8).

    Parameters
    ----------
    recursions : sequence of (str, A, B, C, D)
        The linear recursions the step runs, each named.
    tolerance : float
        Relative error (of full scale) beyond which single precision is
        declared not enough.
    integrators : int
        Pure integrators bounded by feedback (not in the criterion; reported).

    Returns
    -------
    dict
        ``unit_roundoff`` u, ``expected_relative_error`` r (the largest over
        the recursions), ``worst`` (the recursion that gives it), its
        ``margin`` 1 - |p|, ``pole`` and ``kappa``; ``margin_needed`` u kappa /
        tolerance; ``tolerance``; ``enough`` (r <= tolerance); ``message``;
        ``recursions``: the figures of each.
    """
    u = FLOAT32_UNIT_ROUNDOFF
    per = {name: rounding_sensitivity(A, B, C, D) for name, A, B, C, D in recursions}
    worst = max(per, key=lambda k: per[k]["relative_error"]) if per else None
    w = per[worst] if worst else {"relative_error": 0.0, "margin": 1.0, "pole": [0.0, 0.0],
                                  "kappa": 0.0}
    r = w["relative_error"]
    need = u * w["kappa"] / tolerance
    enough = bool(r <= tolerance)
    verdict, cmp = ("suffices", "<=") if enough else ("is not enough", "exceeds")
    msg = (f"single precision {verdict}: expected error {r:.2g} of full scale {cmp} "
           f"{tolerance:g} ({worst}: pole |p| = {math.hypot(*w['pole']):.6g}, 1 - |p| = "
           f"{w['margin']:.3g}, kappa = {w['kappa']:.3g}; 1 - |p| {'>=' if enough else '<'} "
           f"u kappa / tol = {need:.3g})" + ("" if enough else ": export in double precision"))
    out = {"unit_roundoff": u, "expected_relative_error": r, "worst": worst,
           "margin": w["margin"], "pole": w["pole"], "kappa": w["kappa"],
           "margin_needed": need, "tolerance": tolerance, "enough": enough, "message": msg,
           "recursions": per}
    if integrators:
        out["integrators_excluded"] = int(integrators)
    return out


def vso_recursion(k0: float, k2: float, dt: float) -> tuple:
    """The linear part of a variable-structure observer's Euler step
    (estimation.observer), state [q_hat, p], input q, output the derivative
    estimate p + k0 (q - q_hat): (A, B, C, D)."""
    A = np.array([[1 - k0 * dt, dt], [-k2 * dt, 1.0]])
    B = np.array([[k0 * dt], [k2 * dt]])
    return A, B, np.array([-k0, 1.0]), np.array([k0])
