"""The fluid-loaded modal plant: Sader's load -G(s) (C q'' + d S'') on the
modes of DPM-n as a finite-dimensional state-space model, G in each mode's
row ``rational`` (fitted, passive: liquids) or ``frozen`` at the mode's
resonance (air), C full when a tip mass couples the modes; docs/theory.md
section 16.4 derives it all.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..beam.fluid import fluid_modes, hydrodynamic_function, reynolds_number
from ..errors import ParameterError

__all__ = ["HydrodynamicFit", "FluidLoading", "fit_hydrodynamic_function", "fluid_loading",
           "fluid_modal_matrices", "fluid_receptance", "fluid_mass_matrix", "FLUID_METHODS",
           "FROZEN_MIN_Q"]

FLUID_METHODS = ("auto", "rational", "frozen")
#: ``auto`` freezes Gamma when every mode's fluid Q is at least this (air),
#: and fits it otherwise (liquids)
FROZEN_MIN_Q = 20.0
_BAND = 5.0  # the fit spans [omega_R / _BAND, _BAND omega_R]
_POLES_PER_DECADE = 2.0
_BELOW, _ABOVE = 1.5, 0.5  # decades of poles beyond the band, below and above


@dataclass(frozen=True)
class HydrodynamicFit:
    """conj(Gamma(omega)) ~ infinity + sum_k residues_k / (j omega + poles_k)."""

    infinity: float  # G_inf [-]
    residues: np.ndarray  # r_k >= 0 [rad/s], shape (n_poles,)
    poles: np.ndarray  # p_k > 0 [rad/s], shape (n_poles,)

    def __call__(self, omega) -> np.ndarray:
        """The fit at s = j omega, shape of ``omega`` [rad/s]."""
        s = 1j * np.asarray(omega, dtype=float)[..., None]
        return self.infinity + np.sum(self.residues / (s + self.poles), axis=-1)


def fit_hydrodynamic_function(fluid, width: float, omega_lo: float, omega_hi: float
                              ) -> HydrodynamicFit:
    """Fit conj(Gamma) on [omega_lo, omega_hi] [rad/s] with fixed, log-spaced real
    poles and non-negative residues (``scipy.optimize.nnls``, relative weights);
    the poles reach _BELOW decades under the band, where Gamma grows like
    1/(Re ln^2 Re), and _ABOVE decades over it."""
    import scipy.optimize  # loaded on first use: vacuum models never need it
    if not 0 < omega_lo < omega_hi:
        raise ParameterError(f"fit band [{omega_lo!r}, {omega_hi!r}] rad/s must be increasing "
                             "and positive")
    w = np.geomspace(omega_lo, omega_hi, 160)
    g = np.conj(hydrodynamic_function(reynolds_number(fluid, width, w)))
    decades = math.log10(omega_hi / omega_lo) + _BELOW + _ABOVE
    poles = np.geomspace(omega_lo * 10 ** -_BELOW, omega_hi * 10 ** _ABOVE,
                         int(math.ceil(decades * _POLES_PER_DECADE)))
    basis = np.hstack([np.ones((len(w), 1)), 1.0 / (1j * w[:, None] + poles[None, :])])
    weight = 1.0 / np.abs(g)
    M = basis * weight[:, None]
    x, _ = scipy.optimize.nnls(np.vstack([M.real, M.imag]),
                               np.concatenate([(g * weight).real, (g * weight).imag]),
                               maxiter=50 * len(poles))
    keep = x[1:] > 0
    return HydrodynamicFit(infinity=float(x[0]), residues=x[1:][keep], poles=poles[keep])


@dataclass(frozen=True)
class FluidLoading:
    """The fluid's modal terms of one DPM-n (module docstring).

    ``mass_matrix`` is C_ij = (pi/4) rho_f b^2 int phi_i phi_j dx, shape
    (n_modes, n_modes); the other arrays have shape (n_modes,).
    """

    method: str  # "rational" or "frozen"
    mass_matrix: np.ndarray  # C_ij [-] (mass-normalised modes), symmetric
    base_mass: np.ndarray  # d_i [sqrt(kg)]
    resonance: np.ndarray  # omega_R [rad/s]
    gamma: np.ndarray  # Sader's Gamma(omega_R), complex
    intrinsic_damping: np.ndarray  # C_i [1/s]
    fits: tuple  # one HydrodynamicFit per mode ("rational"), else ()

    @property
    def n_extra_states(self) -> int:
        """States the rational fits add (0 when frozen)."""
        return sum(len(f.poles) for f in self.fits)


def fluid_mass_matrix(mc) -> tuple[np.ndarray, np.ndarray]:
    """C_ij and d_i of the modal coefficients ``mc`` in their sensor's fluid, in
    the closed forms of docs/theory.md section 16.4; shapes (n_modes, n_modes)
    and (n_modes,)."""
    sensor = mc.sensor
    scale = 0.25 * math.pi * sensor.fluid.density * sensor.cantilever.width ** 2 \
        / sensor.mass_per_length
    mt = sensor.cantilever.tip_mass
    C = scale * (np.eye(mc.n_modes) - mt * np.outer(mc.tip, mc.tip))
    return C, scale * (mc.participation - mt * mc.tip)


def fluid_loading(mc, *, method: str = "auto") -> FluidLoading:
    """The :class:`FluidLoading` of the modal coefficients ``mc`` (a
    :class:`~piezocantilever.models.modal.ModalCoefficients`) in their
    sensor's fluid, which must not be vacuum."""
    if method not in FLUID_METHODS:
        raise ParameterError(f"fluid method = {method!r} must be one of {list(FLUID_METHODS)}")
    sensor = mc.sensor
    if sensor.fluid.is_vacuum:
        raise ParameterError("fluid_loading needs a fluid; the sensor is in vacuum")
    fm = fluid_modes(sensor, mc.n_modes)
    C, d = fluid_mass_matrix(mc)
    omega_r = 2 * math.pi * fm.fluid_frequency_hz
    if method == "auto":
        method = "frozen" if np.all(fm.fluid_quality_factor >= FROZEN_MIN_Q) else "rational"
    b = sensor.cantilever.width
    fits = () if method == "frozen" else tuple(
        fit_hydrodynamic_function(sensor.fluid, b, w / _BAND, w * _BAND) for w in omega_r)
    return FluidLoading(method=method, mass_matrix=C, base_mass=d, resonance=omega_r,
                        gamma=fm.gamma, intrinsic_damping=mc.omega ** 2 / (
                            fm.intrinsic_quality_factor * omega_r), fits=fits)


def fluid_modal_matrices(mc, loading: FluidLoading) -> tuple[np.ndarray, np.ndarray]:
    """A and B (inputs [S'', f]) of the fluid-loaded modal plant, states
    [q (n); q' (n); u (n_extra)]: the rows of docs/theory.md section 16.4, the
    mass matrix I + diag(G_inf) C inverted once, one state u_ik per pole."""
    n = mc.n_modes
    C, d = loading.mass_matrix, loading.base_mass
    fits = loading.fits  # () when frozen
    if loading.method == "frozen":
        g_inf, g_loss = loading.gamma.real, loading.resonance * loading.gamma.imag
    else:
        g_inf = np.array([f.infinity for f in fits])
        g_loss = np.array([f.residues.sum() for f in fits])
    mass = np.eye(n) + g_inf[:, None] * C
    damping = np.diag(loading.intrinsic_damping) + g_loss[:, None] * C
    base = mc.participation + d * g_inf
    m = loading.n_extra_states
    # rows of q'' before the inverse mass: [q, q', u] and [S'', f]
    force = np.zeros((n, 2 * n + m))
    force[:, :n] = -np.diag(mc.omega ** 2)
    force[:, n:2 * n] = -damping
    A = np.zeros((2 * n + m, 2 * n + m))
    B = np.zeros((2 * n + m, 2))
    A[np.arange(n), n + np.arange(n)] = 1.0
    row = 2 * n
    for k, f in enumerate(fits):
        rows = row + np.arange(len(f.poles))
        force[k, rows] = -f.residues
        A[rows, n:2 * n] = -f.poles[:, None] * C[k][None, :]
        A[rows, rows] = -f.poles
        B[rows, 0] = d[k]
        row += len(f.poles)
    inv = np.linalg.inv(mass)
    A[n:2 * n] = inv @ force
    B[n:2 * n] = inv @ np.column_stack([-base, mc.tip])
    return A, B


def fluid_receptance(mc, freq_hz) -> tuple[np.ndarray, np.ndarray]:
    """The modal receptance matrices H(omega) of docs/theory.md section 16.4
    with the exact Gamma, shape (n_freq, n_modes, n_modes), symmetric, and the
    load per unit S'' on the modes, -(Gamma_i + d_i G(omega)), shape
    (n_freq, n_modes); at f = 0 the fluid's part vanishes."""
    loading = fluid_loading(mc, method="frozen")
    sensor = mc.sensor
    C, d = loading.mass_matrix, loading.base_mass
    om = 2 * np.pi * np.asarray(freq_hz, dtype=float)
    g = np.zeros(om.shape, complex)
    pos = om > 0
    g[pos] = np.conj(hydrodynamic_function(
        reynolds_number(sensor.fluid, sensor.cantilever.width, om[pos])))
    n = mc.n_modes
    K = np.diag(mc.omega ** 2)[None] + 1j * om[:, None, None] * np.diag(
        loading.intrinsic_damping)[None]
    D = K - om[:, None, None] ** 2 * (np.eye(n)[None] + g[:, None, None] * C[None])
    H = np.linalg.inv(D)
    return H, -(mc.participation[None, :] + d[None, :] * g[:, None])
