"""The fluid-loaded modal plant: Sader's load on each mode of DPM-n as a
finite-dimensional state-space model (docs/theory.md section 16.4).

Projected on the mass-normalised mode phi_i, the hydrodynamic load per length
-(pi/4) rho_f b^2 Gamma*(omega) (S'' + w'') of the fluid at rest gives::

    q_i'' + C_i q_i' + omega_i^2 q_i = phi_i(L) f - Gamma_i S'' - G(s) (c_i q_i'' + d_i S''),
    c_i = (pi/4) rho_f b^2 int phi_i^2 dx,   d_i = (pi/4) rho_f b^2 int phi_i dx,

with G(s) the hydrodynamic function in the e^{+j omega t} convention
(conj(Gamma) on s = j omega; :mod:`piezocantilever.beam.fluid`) and C_i the
intrinsic loss. Couplings between modes through the fluid, c_ij for i != j,
vanish without a tip mass and are left out. Two realisations:

``rational``
    G(s) ~ G_inf + sum_k r_k / (s + p_k) with real poles p_k > 0 and residues
    r_k >= 0 (so the fluid stays passive at every frequency), fitted per mode
    to conj(Gamma) over [omega_R / 5, 5 omega_R]. With
    u_k = (c_i q'' + d_i S'') / (s + p_k) - c_i q', every pole is one state::

        (1 + c_i G_inf) q'' = -omega_i^2 q - C_i q' - sum_k r_k (u_k + c_i q')
                              - (Gamma_i + d_i G_inf) S'' + phi_i(L) f,
        u_k' = -p_k u_k - p_k c_i q' + d_i S''.

``frozen``
    Gamma held at its value at the mode's resonance omega_R: the added mass
    c_i Re Gamma and the damping omega_R c_i Im Gamma; the base load keeps
    its in-phase part d_i Re Gamma. Within about 0.1 % in air, not in a
    liquid, where the load changes across the peak.

The intrinsic loss is the [damping] quality factor Q_i taken as a loss
factor at the resonance, C_i = omega_i^2 / (Q_i omega_R). Statically the
fluid adds nothing (the fitted load has no stiffness), so the residual
flexibilities of the static-correction form are the vacuum ones.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..beam.fluid import fluid_modes, hydrodynamic_function, reynolds_number
from ..errors import ParameterError

__all__ = ["HydrodynamicFit", "FluidLoading", "fit_hydrodynamic_function", "fluid_loading",
           "fluid_modal_matrices", "fluid_receptance", "FLUID_METHODS", "FROZEN_MIN_Q"]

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
    poles and non-negative residues (``scipy.optimize.nnls``, relative weights).

    Poles reach _BELOW decades under the band, because Gamma grows like
    1/(Re ln^2 Re) towards low Re, and _ABOVE decades over it.
    """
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
    """The fluid's modal terms of one DPM-n (module docstring); arrays (n_modes,)."""

    method: str  # "rational" or "frozen"
    self_mass: np.ndarray  # c_i [-] (mass-normalised modes)
    base_mass: np.ndarray  # d_i [sqrt(kg)]
    resonance: np.ndarray  # omega_R [rad/s]
    gamma: np.ndarray  # Sader's Gamma(omega_R), complex
    intrinsic_damping: np.ndarray  # C_i [1/s]
    fits: tuple  # one HydrodynamicFit per mode ("rational"), else ()

    @property
    def n_extra_states(self) -> int:
        """States the rational fits add (0 when frozen)."""
        return sum(len(f.poles) for f in self.fits)


def fluid_loading(mc, *, method: str = "auto") -> FluidLoading:
    """The :class:`FluidLoading` of the modal coefficients ``mc`` (a
    :class:`~piezocantilever.models.cantilever.ModalCoefficients`) in their
    sensor's fluid, which must not be vacuum."""
    if method not in FLUID_METHODS:
        raise ParameterError(f"fluid method = {method!r} must be one of {list(FLUID_METHODS)}")
    sensor = mc.sensor
    if sensor.fluid.is_vacuum:
        raise ParameterError("fluid_loading needs a fluid; the sensor is in vacuum")
    fm = fluid_modes(sensor, mc.n_modes)
    b = sensor.cantilever.width
    scale = 0.25 * math.pi * sensor.fluid.density * b ** 2 / sensor.mass_per_length
    mt = sensor.cantilever.tip_mass
    c = scale * (1.0 - mt * mc.tip ** 2)
    d = scale * (mc.participation - mt * mc.tip)
    omega_r = 2 * math.pi * fm.fluid_frequency_hz
    if method == "auto":
        method = "frozen" if np.all(fm.fluid_quality_factor >= FROZEN_MIN_Q) else "rational"
    fits = () if method == "frozen" else tuple(
        fit_hydrodynamic_function(sensor.fluid, b, w / _BAND, w * _BAND) for w in omega_r)
    return FluidLoading(method=method, self_mass=c, base_mass=d, resonance=omega_r,
                        gamma=fm.gamma, intrinsic_damping=mc.omega ** 2 / (
                            fm.intrinsic_quality_factor * omega_r), fits=fits)


def fluid_modal_matrices(mc, loading: FluidLoading) -> tuple[np.ndarray, np.ndarray]:
    """A and B (inputs [S'', f]) of the fluid-loaded modal plant, states
    [q (n); q' (n); u (n_extra)] (module docstring)."""
    n = mc.n_modes
    c, d = loading.self_mass, loading.base_mass
    if loading.method == "frozen":
        g = loading.gamma
        mass = 1.0 + c * g.real
        damping = loading.intrinsic_damping + loading.resonance * c * g.imag
        base = mc.participation + d * g.real
        fits: tuple = ()
    else:
        fits = loading.fits
        g_inf = np.array([f.infinity for f in fits])
        mass = 1.0 + c * g_inf
        damping = loading.intrinsic_damping + c * np.array([f.residues.sum() for f in fits])
        base = mc.participation + d * g_inf
    m = sum(len(f.poles) for f in fits)
    A = np.zeros((2 * n + m, 2 * n + m))
    B = np.zeros((2 * n + m, 2))
    i = np.arange(n)
    A[i, n + i] = 1.0
    A[n + i, i] = -mc.omega ** 2 / mass
    A[n + i, n + i] = -damping / mass
    B[n + i, 0] = -base / mass
    B[n + i, 1] = mc.tip / mass
    row = 2 * n
    for k, f in enumerate(fits):
        rows = row + np.arange(len(f.poles))
        A[n + k, rows] = -f.residues / mass[k]
        A[rows, n + k] = -f.poles * c[k]
        A[rows, rows] = -f.poles
        B[rows, 0] = d[k]
        row += len(f.poles)
    return A, B


def fluid_receptance(mc, freq_hz) -> tuple[np.ndarray, np.ndarray]:
    """The modal receptances and base loads with the exact Gamma, shapes (n_freq, n_modes).

    H_i = 1 / (omega_i^2 - omega^2 (1 + c_i G(omega)) + j omega C_i) and the
    load per unit S'' on mode i, -(Gamma_i + d_i G(omega)), with
    G = conj(Gamma) (module docstring): the frequency-domain DPM-n in the
    fluid without a fitted G. At f = 0 the load vanishes.
    """
    loading = fluid_loading(mc, method="frozen")
    sensor = mc.sensor
    om = 2 * np.pi * np.asarray(freq_hz, dtype=float)
    g = np.zeros(om.shape, complex)
    pos = om > 0
    g[pos] = np.conj(hydrodynamic_function(
        reynolds_number(sensor.fluid, sensor.cantilever.width, om[pos])))
    c, d = loading.self_mass, loading.base_mass
    H = 1.0 / (mc.omega[None, :] ** 2 - om[:, None] ** 2 * (1 + c[None, :] * g[:, None])
               + 1j * om[:, None] * loading.intrinsic_damping[None, :])
    return H, -(mc.participation[None, :] + d[None, :] * g[:, None])
