"""Exact frequency response of the Euler-Bernoulli cantilever with tip mass,
tip force and base motion: the infinite-mode reference of docs/theory.md
section 9.2 (its boundary problem, the bounded basis for |beta L| > 1.5 and
the Krylov-Duncan series below), in a fluid (section 16.2) with the complex
mass per length m + (pi/4) rho_f b^2 conj(Gamma(omega)) of
:func:`piezocantilever.beam.fluid.added_mass_per_length`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from ..parameters import Sensor
from .fluid import added_mass_per_length
from .modes import check_frequencies, check_positions

__all__ = ["ExactResponse", "exact_response", "exact_transfer"]

_SWITCH = 1.5
_FACT = np.array([math.factorial(k) for k in range(4 * 14 + 8)], dtype=float)


@dataclass(frozen=True)
class ExactResponse:
    """Exact transfer functions at the frequencies ``freq_hz``.

    All arrays have shape (n_freq,), except ``w_f`` and ``w_s`` of shape
    (n_points, n_freq). ``*_f`` are per unit tip force [per N], ``*_s`` per
    unit base acceleration [per m/s^2]. ``slope_*`` is Y = w'(L2) - w'(L1).
    """

    freq_hz: np.ndarray
    slope_f: np.ndarray  # Y / F [1/N]
    slope_s: np.ndarray  # Y / S'' [s^2/m]
    tip_f: np.ndarray  # w_L / F [m/N]
    tip_s: np.ndarray  # w_L / S'' [s^2]
    points: np.ndarray  # positions of w_f, w_s [m]
    w_f: np.ndarray  # w(x) / F [m/N]
    w_s: np.ndarray  # w(x) / S'' [s^2]


def _series(z: np.ndarray, order: int, terms: int = 14) -> np.ndarray:
    """sum_k z^k / (4k + order)!, elementwise."""
    out = np.zeros_like(z)
    for k in range(terms - 1, -1, -1):
        out = out * z + 1.0 / _FACT[4 * k + order]
    return out


def exact_response(sensor: Sensor, freq_hz, *, loss_factor: float = 0.0,
                   points=None) -> ExactResponse:
    """Closed-form frequency response of the beam PDE (docs/theory.md section 9).

    Parameters
    ----------
    sensor : Sensor
        The cantilever; its modal damping is not used (the PDE has none).
    freq_hz : array_like, shape (n_freq,)
        Frequencies, 0 <= f <= :func:`~piezocantilever.beam.modes.max_frequency_hz` [Hz].
    loss_factor : float
        Hysteretic loss factor eta >= 0 (E* = E (1 + i eta)); eta = 1/Q
        matches a mode of quality factor Q at its resonance.
    points : array_like, shape (n_points,), optional
        Positions x at which to return w(x) [m].

    Returns
    -------
    ExactResponse
    """
    f = check_frequencies(sensor, freq_hz)
    return exact_transfer(sensor, 2j * np.pi * f, loss_factor=loss_factor, points=points,
                          _freq_hz=f)


def exact_transfer(sensor: Sensor, s, *, loss_factor: float = 0.0, points=None,
                   _freq_hz=None) -> ExactResponse:
    """The exact transfer functions at complex Laplace variables ``s`` [rad/s].

    Same as :func:`exact_response` with i omega replaced by s
    (omega^2 -> -s^2), so the zeros and poles of the PDE can be located off
    the imaginary axis. ``freq_hz`` of the result holds s / (2 pi i).
    In a fluid the hydrodynamic load is defined on the imaginary axis only,
    so ``s`` must lie there.
    """
    s = np.atleast_1d(np.asarray(s, dtype=complex))
    if not math.isfinite(loss_factor) or loss_factor < 0:
        raise ParameterError(f"loss_factor = {loss_factor!r} must be finite and >= 0")
    L = sensor.cantilever.length
    m = sensor.mass_per_length
    if not sensor.fluid.is_vacuum:
        m = m + _fluid_mass(sensor, s)
    mt = sensor.cantilever.tip_mass
    EI = sensor.bending_stiffness * (1 + 1j * loss_factor)
    pts = np.zeros(0) if points is None else check_positions(L, points, where="points")
    L1, L2 = sensor.piezoresistor.start, sensor.piezoresistor.end
    w2 = -s ** 2  # omega^2 on the imaginary axis
    beta = (m * w2 / EI) ** 0.25  # principal root, Re >= 0
    lam = beta * L

    n = len(s)
    # columns: [force response, base-acceleration response]
    slope = np.zeros((n, 2), complex)
    tip = np.zeros((n, 2), complex)
    w = np.zeros((len(pts), n, 2), complex)

    small = np.abs(lam) <= _SWITCH
    for branch, idx in ((_krylov, np.nonzero(small)[0]), (_bounded, np.nonzero(~small)[0])):
        if len(idx):
            deflection, slope_at = branch(beta[idx], w2[idx], EI, m[idx] if np.ndim(m) else m,
                                          mt, L)
            slope[idx], tip[idx] = slope_at(L2) - slope_at(L1), deflection(L)
            for p, x in enumerate(pts):
                w[p, idx] = deflection(x)
    freq = s / (2j * np.pi) if _freq_hz is None else _freq_hz
    return ExactResponse(freq_hz=freq, slope_f=slope[:, 0], slope_s=slope[:, 1],
                         tip_f=tip[:, 0], tip_s=tip[:, 1], points=pts,
                         w_f=w[:, :, 0], w_s=w[:, :, 1])


def _fluid_mass(sensor: Sensor, s: np.ndarray) -> np.ndarray:
    """The fluid's complex added mass per length at s = j omega, shape (n,) [kg/m]."""
    if np.any(s.real != 0):
        raise ParameterError(f"{sensor.fluid.name}: the hydrodynamic load is known on the "
                             "imaginary axis s = j omega only")
    omega = np.abs(s.imag)
    out = np.zeros(len(s), complex)
    pos = omega > 0  # at omega = 0 the load (omega^2 times the mass) vanishes
    out[pos] = added_mass_per_length(sensor.fluid, sensor.cantilever.width, omega[pos])
    return out


def _krylov(beta, w2, EI, m, mt, L):
    """Low-frequency branch with series Krylov-Duncan functions: the
    deflection and slope functions of x, each (n, 2 cases)."""
    b4 = beta ** 4  # = m omega^2 / EI

    def fns(x):
        z = b4 * x ** 4
        return (_series(z, 0), _series(z, 1), _series(z, 2), _series(z, 3),
                _series(z, 4))

    s0, s1, s2, s3, p4 = fns(L)
    g = m / EI  # the particular term's weight per unit A
    # W(L), W''(L), W'''(L) as [coef_a, coef_b, coef_A]
    W_L = np.stack([L ** 2 * s2, L ** 3 * s3, -g * L ** 4 * p4], -1)
    W2_L = np.stack([s0, L * s1, -g * L ** 2 * s2], -1)
    W3_L = np.stack([b4 * L ** 3 * s3, s0, -g * L * s1], -1)
    # Tip condition: EI W''' + mt omega^2 W - mt A = -F
    tipc = EI * W3_L + (mt * w2)[:, None] * W_L
    n = len(beta)
    M = np.zeros((n, 2, 2), complex)
    M[:, 0, :] = W2_L[:, :2]
    M[:, 1, :] = tipc[:, :2]
    rhs = np.zeros((n, 2, 2), complex)
    # force: F = 1, A = 0 ; base: F = 0, A = 1
    rhs[:, 1, 0] = -1.0
    rhs[:, 0, 1] = -W2_L[:, 2]
    rhs[:, 1, 1] = -(tipc[:, 2] - mt)
    ab = np.linalg.solve(M, rhs)  # (n, 2 unknowns, 2 cases)
    coefA = np.array([0.0, 1.0])

    def deflection(x):
        _, _, s2x, s3x, p4x = fns(x)
        basis = np.stack([x ** 2 * s2x, x ** 3 * s3x], -1)  # (n, 2)
        return np.einsum("nk,nkc->nc", basis, ab) + (-g * x ** 4 * p4x)[:, None] * coefA

    def slope_at(x):
        _, s1x, s2x, s3x, _ = fns(x)
        basis = np.stack([x * s1x, x ** 2 * s2x], -1)
        return np.einsum("nk,nkc->nc", basis, ab) + (-g * x ** 3 * s3x)[:, None] * coefA

    return deflection, slope_at


def _bounded(beta, w2, EI, m, mt, L):
    """Higher-frequency branch in the bounded basis (as :func:`_krylov`)."""
    lam = beta * L
    eL = np.exp(-lam)
    c, s = np.cos(lam), np.sin(lam)
    n = len(beta)
    M = np.zeros((n, 4, 4), complex)
    # W(0) = 0: A/omega^2 + c1 + c3 e^{-lam} + c4 = 0
    M[:, 0] = np.stack([np.ones(n), np.zeros(n), eL, np.ones(n)], -1)
    # W'(0)/beta = 0: c2 + c3 e^{-lam} - c4 = 0
    M[:, 1] = np.stack([np.zeros(n), np.ones(n), eL, -np.ones(n)], -1)
    # W''(L)/beta^2 = 0: -c1 cos - c2 sin + c3 + c4 e^{-lam} = 0
    M[:, 2] = np.stack([-c, -s, np.ones(n), eL], -1)
    # EI W'''(L) + mt omega^2 W(L) = mt A - F, the constant part of W(L) being A/omega^2
    b3 = EI * beta ** 3
    mw = mt * w2
    M[:, 3] = np.stack([b3 * s + mw * c, -b3 * c + mw * s, b3 + mw, -b3 * eL + mw * eL], -1)
    rhs = np.zeros((n, 4, 2), complex)
    rhs[:, 3, 0] = -1.0  # F = 1
    inv_w2 = 1.0 / w2
    rhs[:, 0, 1] = -inv_w2  # A = 1
    rhs[:, 3, 1] = mt - mw * inv_w2  # = 0, written out for clarity
    coef = np.linalg.solve(M, rhs)  # (n, 4, 2)
    part = np.array([0.0, 1.0])[None, :] * inv_w2[:, None]

    def deflection(x):
        y = beta * x
        basis = np.stack([np.cos(y), np.sin(y), np.exp(y - lam), np.exp(-y)], -1)
        return np.einsum("nk,nkc->nc", basis, coef) + part

    def slope_at(x):
        y = beta * x
        basis = beta[:, None] * np.stack([-np.sin(y), np.cos(y), np.exp(y - lam),
                                          -np.exp(-y)], -1)
        return np.einsum("nk,nkc->nc", basis, coef)

    return deflection, slope_at
