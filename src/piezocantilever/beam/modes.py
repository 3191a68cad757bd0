"""Eigenvalues and mass-orthonormal mode shapes of a clamped-free beam with a
tip mass (docs/theory.md section 2): one root of the bounded frequency
equation in every interval (k pi, (k + 1) pi) (section 2.2), all of them, of
one beam or a whole design sweep, from one vectorised bracketing solver
(:func:`eigenvalues`); the shapes in the cancellation-free form of section 2.3.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from ..limits import MAX_MODES, check_count
from ..errors import ParameterError
from ..parameters import MAX_TIP_MASS_RATIO, Sensor, check_tip_mass_ratio
from ..results import Result

__all__ = ["frequency_equation", "eigenvalues", "ModeSet", "mode_set", "MAX_TIP_MASS_RATIO",
           "check_tip_mass_ratio", "MODES_WHY", "max_frequency_hz", "check_frequencies",
           "check_positions", "beam_mass_fraction"]

# why the mode count is capped at limits.MAX_MODES (docs/theory.md section 3)
MODES_WHY = ("the modes left out then hold less than 1e-8 of the static compliance (it falls "
             "as n^-3, and the static-correction form adds it back exactly), modes that high "
             "lie far beyond the Euler-Bernoulli range of a cantilever (beta h > 1), and the "
             "mode-shape quadrature grows as n^2")


def frequency_equation(lam: np.ndarray | float, mu: float) -> np.ndarray:
    """The tip-mass frequency equation divided by cosh(lambda) [-], at the
    dimensionless eigenvalues lambda = beta L and tip-mass ratio mu = m_t / (m L)."""
    lam = np.asarray(lam, dtype=float)
    return (1.0 / np.cosh(lam) + np.cos(lam)
            + mu * lam * (np.cos(lam) * np.tanh(lam) - np.sin(lam)))


# brackets narrowed by a table of roots at _TABLE + 1 ratios (docs/theory.md section 2.5)
_TABLE = 256
_XRTOL = 4 * np.finfo(float).eps

def _check_count(n) -> int:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ParameterError(f"number of modes = {n!r} must be an integer >= 1")
    return check_count(int(n), MAX_MODES, flag="number of modes", why=MODES_WHY)


def _roots(mu: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    from scipy.optimize import elementwise
    res = elementwise.find_root(frequency_equation, (lo, hi), args=(mu,),
                                tolerances=dict(xatol=0.0, xrtol=_XRTOL), maxiter=200)
    if not np.all(res.success):  # pragma: no cover - the brackets hold a sign change
        raise ArithmeticError("frequency equation root not converged")
    return res.x


def _eigenvalue_array(mu: np.ndarray, n: int) -> np.ndarray:
    k = np.arange(n, dtype=float)
    # lambda = 0 is not a mode; the sign of the equation there is still +1
    k_lo, k_hi = np.maximum(k * math.pi, 1e-12), (k + 1) * math.pi
    if len(mu) <= 2 * _TABLE or mu.min() == mu.max():
        shape = (len(mu), n)
        return _roots(mu[:, None], np.broadcast_to(k_lo, shape), np.broadcast_to(k_hi, shape))
    grid = np.linspace(mu.min(), mu.max(), _TABLE + 1)
    table = _eigenvalue_array(grid, n)
    i = np.clip(np.searchsorted(grid, mu, side="right") - 1, 0, _TABLE - 1)
    pad = 1e-12 * table[0]
    lo = table[i + 1] - pad  # larger mu: smaller root
    hi = table[i] + pad
    ok = np.sign(frequency_equation(lo, mu[:, None])) * np.sign(
        frequency_equation(hi, mu[:, None])) < 0
    return _roots(mu[:, None], np.where(ok, lo, k_lo), np.where(ok, hi, k_hi))


@lru_cache(maxsize=256)
def _eigenvalues_cached(n: int, mu: float) -> np.ndarray:
    out = _eigenvalue_array(np.array([mu]), n)[0]
    out.setflags(write=False)
    return out


def eigenvalues(n: int, mu=0.0) -> np.ndarray:
    """The first ``n`` roots lambda_i of the frequency equation.

    The one eigenvalue solver of the package, vectorised over modes and
    tip-mass ratios, each root to 4 eps relative (docs/theory.md section 2.5).

    Parameters
    ----------
    n : int
        Number of modes, 1 <= n <= :data:`piezocantilever.limits.MAX_MODES`.
    mu : float or array_like, shape (n_mu,)
        Tip-mass ratio m_t / (m L), 0 <= mu <= :data:`MAX_TIP_MASS_RATIO`.

    Returns
    -------
    ndarray, shape (n,) for a scalar ``mu``, (n_mu, n) for an array
        lambda_1 < lambda_2 < ... [-].

    Examples
    --------
    >>> eigenvalues(4).round(7).tolist()
    [1.8751041, 4.6940911, 7.8547574, 10.9955407]
    """
    n = _check_count(n)
    mu_arr = np.asarray(mu, dtype=float)
    if mu_arr.ndim > 1:
        raise ParameterError(f"tip-mass ratios must be a number or a 1-D array, "
                             f"got shape {mu_arr.shape}")
    check_tip_mass_ratio(mu_arr)
    if mu_arr.ndim == 0:
        return np.array(_eigenvalues_cached(n, float(mu_arr)))
    if mu_arr.size == 0:
        return np.zeros((0, n))
    return _eigenvalue_array(mu_arr, n)


def max_frequency_hz(sensor: Sensor) -> float:
    """Highest frequency at which the Euler-Bernoulli beam is a valid model [Hz],
    f_max = sqrt(E / (12 rho)) / (2 pi h), where beta h = 1 (docs/theory.md
    section 2.5)."""
    mat = sensor.material
    return math.sqrt(mat.youngs_modulus / (12.0 * mat.density)) / (
        2 * math.pi * sensor.cantilever.thickness)


def check_positions(length: float, x, *, where: str = "positions") -> np.ndarray:
    """``x`` [m] as a 1-D float array, refused unless every value lies on the
    beam [0, L] (to round-off)."""
    x = np.atleast_1d(np.asarray(x, dtype=float))
    bad = ~(np.isfinite(x) & (x >= -1e-12 * length) & (x <= length * (1 + 1e-12)))
    if x.ndim != 1 or np.any(bad):
        shown = x[bad].flat[0] if np.any(bad) else x
        raise ParameterError(f"{where}: x = {shown!r} m lies outside the beam [0, {length!r}] m")
    return np.clip(x, 0.0, length)


def check_frequencies(sensor: Sensor, freq_hz, *, where: str = "frequencies") -> np.ndarray:
    """``freq_hz`` as a 1-D float array, refused unless finite, >= 0 and at
    most :func:`max_frequency_hz` (above it no beam model here is valid)."""
    f = np.atleast_1d(np.asarray(freq_hz, dtype=float))
    if f.ndim != 1 or np.any(~np.isfinite(f)) or np.any(f < 0):
        raise ParameterError(f"{where} must be a 1-D array of finite values >= 0 Hz, "
                             f"got {np.asarray(freq_hz)!r}")
    fmax = max_frequency_hz(sensor)
    if f.size and f.max() > fmax:
        raise ParameterError(
            f"{where}: {f.max():.6g} Hz lies above {fmax:.4g} Hz, where the bending "
            "wavelength nears the beam thickness (beta h = 1) and Euler-Bernoulli theory "
            "no longer holds")
    return f


def _scaled_one_minus_sigma(lam: np.ndarray) -> np.ndarray:
    """(1 - sigma) e^{lambda}, formed without cancellation or overflow
    (docs/theory.md section 2.3): 2 (sinh + sin) e^{-lambda}
    = 1 - e^{-2 lambda} + 2 sin e^{-lambda}."""
    e = np.exp(-lam)
    num = np.sin(lam) - np.cos(lam) - e
    den = 1.0 - e * e + 2.0 * np.sin(lam) * e
    return 2.0 * num / den


@dataclass(frozen=True)
class ModeSet(Result):
    """Mass-orthonormal modes of one beam (docs/theory.md sections 2-3): the
    modal mass matrix is I (section 2.4), the stiffness diag(omega_i^2).
    Arrays of modal quantities have shape (n_modes,).
    """

    length: float  # L [m]
    mass_per_length: float  # m [kg/m]
    tip_mass: float  # m_t [kg]
    lam: np.ndarray  # lambda_i = beta_i L [-]
    omega: np.ndarray  # natural frequencies omega_i [rad/s]
    scale: np.ndarray  # normalisation factor of each shape [1/sqrt(kg)]

    @property
    def n_modes(self) -> int:
        return len(self.lam)

    @property
    def beta(self) -> np.ndarray:
        """beta_i = lambda_i / L [1/m]."""
        return self.lam / self.length

    @property
    def frequencies_hz(self) -> np.ndarray:
        """omega_i / (2 pi) [Hz]."""
        return self.omega / (2 * math.pi)

    def shape(self, x: np.ndarray | float, derivative: int = 0) -> np.ndarray:
        """Mass-normalised mode shapes phi_i^(d)(x), shape (n_modes, n_x), at
        positions 0 <= x <= L [m] (n_x,); ``derivative`` 0 to 3: phi, phi',
        phi'', phi''' [1/(sqrt(kg) m^d)]."""
        x = check_positions(self.length, x)
        return self.scale[:, None] * _unit_shape(self.lam, x / self.length, derivative) \
            * (self.beta[:, None] ** derivative)

    def tip(self, derivative: int = 0) -> np.ndarray:
        """phi_i^(d)(L), shape (n_modes,)."""
        return self.shape(np.array([self.length]), derivative)[:, 0]

    def columns(self) -> dict:
        """One row per mode: its number, lambda_i, f_i [Hz], omega_i [rad/s], phi_i(L)."""
        return {"mode": np.arange(1, self.n_modes + 1), "lambda": self.lam,
                "frequency_hz": self.frequencies_hz, "omega_rad_per_s": self.omega,
                "tip_shape_per_rtkg": self.tip()}

    def column_units(self) -> dict:
        return {"mode": "", "lambda": "", "frequency_hz": "Hz", "omega_rad_per_s": "rad/s",
                "tip_shape_per_rtkg": "1/kg^0.5"}

    def to_dict(self) -> dict:
        return {"n_modes": self.n_modes, "lambda": self.lam.tolist(),
                "frequencies_hz": self.frequencies_hz.tolist(),
                "tip_mass_ratio": self.tip_mass / (self.mass_per_length * self.length)}

    def plot(self, points: int = 200):
        """The mode shapes (:func:`piezocantilever.plotting.modes.plot_mode_shapes`)."""
        from ..plotting.modes import plot_mode_shapes
        x = np.linspace(0.0, self.length, points)
        return plot_mode_shapes(x, self.shape(x), self.frequencies_hz)


def _unit_shape(lam: np.ndarray, xi: np.ndarray, derivative: int) -> np.ndarray:
    """Un-normalised shape derivative divided by beta^d, at xi = x / L, in
    the form of docs/theory.md section 2.3."""
    lam = np.asarray(lam, dtype=float)[:, None]
    y = lam * xi[None, :]
    sigma = _sigma(lam)
    grow = _scaled_one_minus_sigma(lam) * np.exp(y - lam)  # (1 - sigma) e^{beta x}
    decay = (1.0 + sigma) * np.exp(-y)
    e_plus = 0.5 * (grow + decay)
    e_minus = 0.5 * (grow - decay)
    c, s = np.cos(y), np.sin(y)
    if derivative == 0:
        return e_plus - c + sigma * s
    if derivative == 1:
        return e_minus + s + sigma * c
    if derivative == 2:
        return e_plus + c - sigma * s
    if derivative == 3:
        return e_minus - s - sigma * c
    raise ParameterError(f"derivative = {derivative!r} must be 0, 1, 2 or 3")


def _sigma(lam: np.ndarray) -> np.ndarray:
    """sigma = (cosh + cos) / (sinh + sin), evaluated without overflow."""
    e = np.exp(-lam)
    return (1.0 + e * e + 2.0 * np.cos(lam) * e) / (1.0 - e * e + 2.0 * np.sin(lam) * e)


def _gauss_nodes(n_modes: int, length: float) -> tuple[np.ndarray, np.ndarray]:
    """Composite Gauss-Legendre nodes and weights on [0, L], enough panels to
    resolve the shortest mode wavelength to machine precision."""
    g, w = np.polynomial.legendre.leggauss(20)
    edges = np.linspace(0.0, length, max(16, 2 * n_modes) + 1)
    half, mid = 0.5 * np.diff(edges), 0.5 * (edges[1:] + edges[:-1])
    return ((mid[:, None] + half[:, None] * g[None, :]).ravel(),
            (half[:, None] * w[None, :]).ravel())


# above this tip-mass ratio the closed form of beam_mass_fraction cancels (its two
# terms grow as mu while their sum stays O(1)); quadrature takes over
_CLOSED_FORM_MU = 1e3


def beam_mass_fraction(lam: np.ndarray, mu: np.ndarray) -> np.ndarray:
    """The beam's share of each mass-normalised mode's unit modal mass,
    m int_0^L phi_i^2 dx = 1 - m_t phi_i(L)^2, in the closed form of
    docs/theory.md section 16.3 without that difference (by the quadrature of
    :func:`mode_set` for mu > 1e3, where its two terms cancel). ``lam``
    (n_mu, n_modes) are the eigenvalues (:func:`eigenvalues`) of the ratios
    ``mu`` (n_mu,); the result has the shape of ``lam``, in (0, 1].
    """
    lam = np.asarray(lam, dtype=float)
    mu = np.asarray(mu, dtype=float)[:, None]
    one = np.array([1.0])
    X = _unit_shape(lam.ravel(), one, 0).reshape(lam.shape)
    X1 = _unit_shape(lam.ravel(), one, 1).reshape(lam.shape) * lam
    integral = X * (X + mu * (2.0 * X1 - 3.0 * X)) / 4.0
    big = np.nonzero(mu[:, 0] > _CLOSED_FORM_MU)[0]
    if big.size:
        x, wt = _gauss_nodes(lam.shape[1], 1.0)
        raw = _unit_shape(lam[big].ravel(), x, 0).reshape(len(big), lam.shape[1], len(x))
        integral[big] = raw ** 2 @ wt
    return integral / (integral + mu * X ** 2)


def mode_set(sensor: Sensor, n_modes: int) -> ModeSet:
    """The first ``n_modes`` mass-orthonormal modes of ``sensor``'s beam, the
    normalisation by composite Gauss-Legendre quadrature (docs/theory.md section 2.4)."""
    lam = eigenvalues(n_modes, sensor.tip_mass_ratio)
    L, m, mt = sensor.cantilever.length, sensor.mass_per_length, sensor.cantilever.tip_mass
    x, wt = _gauss_nodes(n_modes, L)
    norm = m * (_unit_shape(lam, x / L, 0) ** 2 @ wt) \
        + mt * _unit_shape(lam, np.array([1.0]), 0)[:, 0] ** 2
    return ModeSet(length=L, mass_per_length=m, tip_mass=mt, lam=lam,
                   omega=lam ** 2 * sensor.frequency_scale, scale=1.0 / np.sqrt(norm))
