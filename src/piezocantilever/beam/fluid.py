"""The medium around the beam: named fluids and Sader's hydrodynamic function
(docs/theory.md sections 16.1-16.3).

A beam of width b oscillating at omega in a viscous, incompressible fluid feels
per length (pi / 4) rho_f omega^2 b^2 Gamma(omega) W, with Gamma = Omega(Re)
Gamma_circ(Re) at Re = rho_f omega b^2 / (4 eta) (Sader, J. Appl. Phys. 84, 64,
1998, eqs. 19-21): the exact circular-cylinder result times the rational
correction of a thin rectangular section. The package's e^{+j omega t}
convention takes the conjugate: the added complex mass per length is
(pi/4) rho_f b^2 conj(Gamma) (:func:`added_mass_per_length`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from ..parameters import Fluid
from ..results import Result
from .modes import beam_mass_fraction, mode_set

__all__ = ["Fluid", "FLUIDS", "named_fluid", "water", "air", "vacuum", "reynolds_number",
           "hydrodynamic_function", "circular_hydrodynamic_function", "rectangular_correction",
           "added_mass_per_length", "REYNOLDS_RANGE", "FluidModes", "fluid_modes",
           "added_mass_coefficient", "sader_resonance"]

#: Re over which Sader's rational correction was fitted (outside it Omega is
#: held at its end value; Gamma_circ stays exact)
REYNOLDS_RANGE = (1e-6, 1e4)

# Sader 1998, eq. 21: Omega_r and Omega_i as ratios of polynomials in tau,
# coefficients in increasing powers of tau
_OMR_NUM = (0.91324, -0.48274, 0.46842, -0.12886, 0.044055, -0.0035117, 0.00069085)
_OMR_DEN = (1.0, -0.56964, 0.48690, -0.13444, 0.045155, -0.0035862, 0.00069085)
_OMI_NUM = (-0.024134, -0.029256, 0.016294, -0.00010961, 0.000064577, -0.000044510)
_OMI_DEN = (1.0, -0.59702, 0.55182, -0.18357, 0.079156, -0.014369, 0.0028361)

_GAS_CONSTANT = 8.314462618  # J/(mol K), exact in the 2019 SI (N_A k_B)
_AIR_MOLAR_MASS = 0.0289647  # kg/mol, dry air (CRC Handbook, "U.S. Standard Atmosphere")
_ATMOSPHERE = 101325.0  # Pa

# effective convection coefficients of a microcantilever [W/(m^2 K)], the
# piezoD design code's (docs/theory.md section 16.1)
_H_AIR, _H_WATER = 2098.0, 49218.0


def vacuum() -> Fluid:
    """No medium: no hydrodynamic load, no convection."""
    return Fluid()


def water(temperature: float = 300.0) -> Fluid:
    """Liquid water at ``temperature`` [K] and 1 atm, 273.15 K to 373.15 K:
    Kell's density polynomial (J. Chem. Eng. Data 20, 97, 1975, eq. 16, t in
    deg C) and the Vogel viscosity fit of docs/theory.md section 16.1."""
    T = _temperature(temperature, 273.15, 373.15, "water")
    t = T - 273.15
    rho = (999.83952 + 16.945176 * t - 7.9870401e-3 * t ** 2 - 46.170461e-6 * t ** 3
           + 105.56302e-9 * t ** 4 - 280.54253e-12 * t ** 5) / (1 + 16.879850e-3 * t)
    eta = 2.414e-5 * 10.0 ** (247.8 / (T - 140.0))
    return Fluid(name="water", density=rho, viscosity=eta, heat_transfer_coefficient=_H_WATER)


def air(temperature: float = 300.0) -> Fluid:
    """Dry air at ``temperature`` [K] and 1 atm, 150 K to 1000 K: the ideal-gas
    density and Sutherland's viscosity (White, Viscous Fluid Flow, 3rd ed.,
    2006, eq. 1-36), docs/theory.md section 16.1."""
    T = _temperature(temperature, 150.0, 1000.0, "air")
    rho = _ATMOSPHERE * _AIR_MOLAR_MASS / (_GAS_CONSTANT * T)
    eta = 1.716e-5 * (T / 273.15) ** 1.5 * (273.15 + 110.4) / (T + 110.4)
    return Fluid(name="air", density=rho, viscosity=eta, heat_transfer_coefficient=_H_AIR)


#: the named media, each a function of the temperature [K]
FLUIDS = {"vacuum": lambda temperature=300.0: vacuum(), "air": air, "water": water}


def named_fluid(name: str, *, temperature: float = 300.0) -> Fluid:
    """The medium ``name`` (one of :data:`FLUIDS`) at ``temperature`` [K].

    Examples
    --------
    >>> round(named_fluid("water", temperature=298.15).density, 3)
    997.045
    """
    if name not in FLUIDS:
        raise ParameterError(f"fluid name = {name!r} must be one of {list(FLUIDS)} "
                             "(or give its density and viscosity)")
    return FLUIDS[name](temperature=temperature)


def _temperature(T, lo, hi, what) -> float:
    if isinstance(T, bool) or not isinstance(T, (int, float)) or not lo <= T <= hi:
        raise ParameterError(f"temperature = {T!r} K lies outside [{lo}, {hi}] K, the range "
                             f"of the {what} correlations")
    return float(T)


def reynolds_number(fluid: Fluid, width: float, omega) -> np.ndarray:
    """Re = rho_f omega b^2 / (4 eta) [-] (Sader 1998, eq. 8), shape of ``omega``."""
    if fluid.is_vacuum:
        raise ParameterError("vacuum has no Reynolds number (density 0)")
    return fluid.density * np.asarray(omega, dtype=float) * width ** 2 / (4 * fluid.viscosity)


def circular_hydrodynamic_function(re) -> np.ndarray:
    """Gamma_circ(Re) of a circular cylinder, Sader's convention (Im > 0 is
    loss), from the scaled Bessel functions ``scipy.special.kve`` (their
    common factor cancels in K_1 / K_0: no underflow at large Re)."""
    import scipy.special  # loaded on first use: the package imports without it
    re = np.asarray(re, dtype=float)
    if np.any(~(re > 0)) or np.any(~np.isfinite(re)):
        raise ParameterError("Reynolds numbers must be positive and finite")
    root = np.sqrt(1j * re)
    z = -1j * root
    return 1 + 4j * scipy.special.kve(1, z) / (root * scipy.special.kve(0, z))


def rectangular_correction(re) -> np.ndarray:
    """Sader's rational correction Omega(Re) of a thin rectangular section
    (1998, eq. 21): held at its end value below :data:`REYNOLDS_RANGE`; above
    it Omega - 1 decays as Re^(-1/2) as the viscous layer thins, so that
    Omega -> 1 (the inviscid plate's circumscribed cylinder) and the loss vanishes.
    """
    re = np.asarray(re, dtype=float)
    lo, hi = (math.log10(v) for v in REYNOLDS_RANGE)
    tau = np.clip(np.log10(re), lo, hi)

    def poly(c):
        return np.polynomial.polynomial.polyval(tau, c)

    omega = poly(_OMR_NUM) / poly(_OMR_DEN) + 1j * poly(_OMI_NUM) / poly(_OMI_DEN)
    fade = np.sqrt(np.minimum(1.0, REYNOLDS_RANGE[1] / re))
    return 1 + (omega - 1) * fade


def hydrodynamic_function(re) -> np.ndarray:
    """Sader's Gamma(Re) = Omega(Re) Gamma_circ(Re) of a thin beam, complex, shape of ``re``.

    Sader's convention: Re[Gamma] is the added mass and Im[Gamma] > 0 the
    loss, in units of (pi / 4) rho_f b^2 (module docstring).

    Examples
    --------
    >>> g = hydrodynamic_function(1.0)
    >>> round(float(g.real), 2), round(float(g.imag), 2)
    (3.73, 4.07)
    """
    return rectangular_correction(re) * circular_hydrodynamic_function(re)


def added_mass_per_length(fluid: Fluid, width: float, omega) -> np.ndarray:
    """The fluid's complex added mass per length (pi / 4) rho_f b^2
    conj(Gamma(omega)) [kg/m], e^{+j omega t} convention (docs/theory.md
    section 16.2); zero in vacuum; ``omega`` [rad/s] > 0."""
    omega = np.asarray(omega, dtype=float)
    if fluid.is_vacuum:
        return np.zeros(omega.shape, complex)
    g = hydrodynamic_function(reynolds_number(fluid, width, omega))
    return 0.25 * math.pi * fluid.density * width ** 2 * np.conj(g)


@dataclass(frozen=True)
class FluidModes(Result):
    """Each mode's resonance and quality factor in the medium (docs/theory.md
    section 16.3, :func:`sader_resonance`), arrays of shape (n_modes,); the
    combined Q is 1/Q = 1/Q_fluid + 1/Q_intrinsic. In vacuum the fluid values
    are the vacuum frequency and an infinite Q_fluid."""

    frequency_hz: np.ndarray  # vacuum natural frequencies omega_i / 2 pi [Hz]
    fluid_frequency_hz: np.ndarray  # omega_R / 2 pi [Hz]
    added_mass_coefficient: np.ndarray  # c_i [-]: modal added mass per unit Re[Gamma]
    reynolds: np.ndarray  # Re at omega_R [-] (0 in vacuum)
    gamma: np.ndarray  # Sader's Gamma(omega_R), complex (0 in vacuum)
    fluid_quality_factor: np.ndarray  # Q_fluid [-] (inf in vacuum)
    intrinsic_quality_factor: np.ndarray  # Q of the [damping] table [-]
    quality_factor: np.ndarray  # combined Q [-]

    @property
    def n_modes(self) -> int:
        return len(self.frequency_hz)

    def columns(self) -> dict:
        return {"mode": np.arange(1, self.n_modes + 1), **{n: getattr(self, n) for n in (
            "frequency_hz", "fluid_frequency_hz", "quality_factor", "fluid_quality_factor")},
                "reynolds_number": self.reynolds}

    def column_units(self) -> dict:
        return {name: "Hz" if name.endswith("_hz") else "" for name in self.columns()}

    def to_dict(self) -> dict:
        """The columns as lists; an infinite Q (vacuum) as None, for strict JSON."""
        return {k: np.asarray(v).tolist() if k == "mode" else
                [float(x) if np.isfinite(x) else None for x in np.asarray(v, float)]
                for k, v in self.columns().items()}

    def plot(self):
        """Resonances and Q against the mode
        (:func:`piezocantilever.plotting.fluid.plot_fluid_modes`)."""
        from ..plotting.fluid import plot_fluid_modes
        return plot_fluid_modes(self)


def fluid_modes(sensor, n_modes: int) -> FluidModes:
    """The first ``n_modes`` resonances and quality factors of ``sensor`` in its
    fluid (docs/theory.md section 16.3): mode i gets the fluid's modal mass
    c_i conj(Gamma(omega)) (:func:`added_mass_coefficient`), the couplings a
    tip mass adds left out as in Sader's definitions (the modal models,
    :mod:`piezocantilever.models.fluid_loading`, and the exact response keep them).
    """
    ms = mode_set(sensor, n_modes)
    q_int = 1.0 / (2.0 * np.array(sensor.damping.zeta(ms.n_modes)))
    fl, b = sensor.fluid, sensor.cantilever.width
    # in vacuum c = 0: the vacuum frequencies, Gamma = 0 and an infinite Q_fluid
    c = added_mass_coefficient(fl, b, sensor.mass_per_length, beam_mass_fraction(
        ms.lam[None, :], np.array([sensor.tip_mass_ratio]))[0])
    omega_r, g, q_fluid = sader_resonance(fl, b, ms.omega, c)
    vac = fl.is_vacuum
    return FluidModes(frequency_hz=ms.frequencies_hz, fluid_frequency_hz=omega_r / (2 * math.pi),
                      added_mass_coefficient=c,
                      reynolds=np.zeros(ms.n_modes) if vac else reynolds_number(fl, b, omega_r),
                      gamma=g, fluid_quality_factor=q_fluid, intrinsic_quality_factor=q_int,
                      quality_factor=q_int if vac else 1.0 / (1.0 / q_fluid + 1.0 / q_int))


def added_mass_coefficient(fluid: Fluid, width, mass_per_length, fraction) -> np.ndarray:
    """c = (pi/4) rho_f b^2 f / m [-]: a mode's added mass per unit Re Gamma, relative
    to its modal mass, for the beam's share f of that mass
    (:func:`~piezocantilever.beam.modes.beam_mass_fraction`); broadcast shapes."""
    return 0.25 * math.pi * fluid.density * np.asarray(width) ** 2 * np.asarray(fraction) \
        / np.asarray(mass_per_length)


def sader_resonance(fluid: Fluid, width, omega_vac, c) -> tuple[np.ndarray, np.ndarray,
                                                                 np.ndarray]:
    """Sader's resonance omega_R, Gamma(omega_R) and fluid quality factor
    Q_fluid = (1/c + Re Gamma) / Im Gamma of modes of vacuum frequency
    ``omega_vac`` [rad/s] and added-mass coefficient ``c``
    (:func:`added_mass_coefficient`), broadcast to one shape (docs/theory.md
    section 16.3): omega_R bracketed above by its value with Gamma(omega_vac)
    (Re Gamma falls with omega), below by halving, found by Chandrupatla's
    method to 4 eps. A mode with c = 0 keeps omega_vac, Gamma = 0, Q_fluid = inf.
    """
    from scipy.optimize import elementwise  # loaded on first use, as in beam.modes
    b, w0, c = (np.asarray(a, dtype=float) for a in np.broadcast_arrays(width, omega_vac, c))

    def residual(w, b, w0, c):
        g = hydrodynamic_function(fluid.density * w * b ** 2 / (4 * fluid.viscosity))
        return w - w0 / np.sqrt(1.0 + c * g.real)

    omega_r, g, q = w0.copy(), np.zeros(w0.shape, complex), np.full(w0.shape, np.inf)
    wet = c > 0
    if not np.any(wet):
        return omega_r, g, q
    args = (b[wet], w0[wet], c[wet])
    hi = args[1] / np.sqrt(1.0 + args[2] * hydrodynamic_function(
        reynolds_number(fluid, args[0], args[1])).real)
    hi = np.where(residual(hi, *args) >= 0, hi, args[1])
    lo = 0.5 * hi
    for _ in range(200):
        low = residual(lo, *args) >= 0
        if not np.any(low):
            break
        lo = np.where(low, 0.5 * lo, lo)
    res = elementwise.find_root(residual, (lo, hi), args=args,
                                tolerances=dict(xatol=0.0, xrtol=4 * np.finfo(float).eps))
    omega_r[wet] = res.x
    g[wet] = hydrodynamic_function(reynolds_number(fluid, b[wet], omega_r[wet]))
    q[wet] = (1.0 / c[wet] + g[wet].real) / g[wet].imag
    return omega_r, g, q
