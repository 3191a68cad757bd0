"""Causal inverse of the force-to-voltage map with its unstable zeros
reflected, and a stated band limit (docs/theory.md section 6.5, choice (b)).

The sampled DPM-n (static-correction realisation, ZOH in the force;
:mod:`piezocantilever.models.plant`) is biproper from force to voltage, so its
inverse needs no derivative of V_o. Its poles, the zeros of G, partly lie
outside the unit circle (section 6.3); each is reflected to 1/conj(lambda)
with the static gain kept, and the inverse, built from partial fractions, is
band-limited by a Butterworth low-pass.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.signal

from ..models.statespace import DiscreteModel
from ..parameters import Sensor
from ..models.plant import sensor_plant
from ..errors import EstimationError
from .base import LinearFilterEstimator
from .checks import band_limit, check_design, nyquist_warning

__all__ = ["PartialFractions", "inverse_partial_fractions", "InverseEstimator",
           "series", "butterworth", "modal_realization", "frequency_response",
           "error_bandwidth", "check_lowpass_order"]


@dataclass(frozen=True)
class PartialFractions:
    """f = sum_j (r_v[j] V + r_b[j] b) / (z - poles[j]) + d_v V + d_b b.

    ``poles`` (n,) complex, ``r_v``, ``r_b`` (n,) complex residues,
    ``zeros`` (n,) the zeros of G (before reflection), ``reflected`` (n,)
    bool, ``dt`` [s].
    """

    poles: np.ndarray
    r_v: np.ndarray
    r_b: np.ndarray
    d_v: float
    d_b: float
    zeros: np.ndarray
    reflected: np.ndarray
    dt: float


def inverse_partial_fractions(dm: DiscreteModel, *, reflect: bool) -> PartialFractions:
    """Inverse of the voltage row of ``dm`` (inputs [force, base]) as partial
    fractions (docs/theory.md section 6.5); ``reflect`` puts zeros outside the
    unit circle at 1/conj(lambda)."""
    Ad, Bf, Bb = dm.Ad, dm.Bd[:, 0], dm.Bd[:, 1]
    c, df, db = dm.C[0], float(dm.D[0, 0]), float(dm.D[0, 1])
    if df == 0.0:
        raise EstimationError("the force-to-voltage map has no feedthrough (D_res = 0): "
                              "its inverse would need derivatives of V_o")
    pi = np.linalg.eigvals(Ad)
    lam = np.linalg.eigvals(Ad - np.outer(Bf, c) / df)
    out = (np.abs(lam) > 1.0) & reflect
    with np.errstate(all="ignore"):  # a design that overflows is refused by _check_inverts
        lt = np.where(out, 1.0 / np.conj(lam), lam)
        # the static gain kept: K = G(1) prod (1 - p_i) / prod (1 - l~_j)
        K = float(((df + c @ np.linalg.solve(np.eye(Ad.shape[0]) - Ad, Bf)) * np.prod(1 - pi)
                   / np.prod(1 - lt)).real) if reflect else df
        r, rb = _residues(Ad, Bb, c, db, pi, lt, K)
    pf = PartialFractions(poles=lt, r_v=r, r_b=rb, d_v=1.0 / K, d_b=-db / K, zeros=lam,
                          reflected=out, dt=dm.dt)
    _check_inverts(dm, pf)
    return pf


def _residues(Ad, Bb, c, db, pi, lt, K):
    """The residues of the voltage and base channels at the poles ``lt``
    (docs/theory.md section 6.5)."""
    n = Ad.shape[0]
    den = np.array([K * np.prod(lj - np.delete(lt, j)) for j, lj in enumerate(lt)], complex)
    r = np.array([np.prod(lj - pi) for lj in lt], complex) / den
    # base residues -G_b(l_j) r_j; where the force path cancels a pole (the base memory
    # state of a position input, a pole and zero at z = 0) G_b is infinite and r_j zero,
    # and the product is formed from the numerator of G_b, det([[zI - Ad, -Bb], [c, db]])
    rb = np.empty(n, complex)
    for j, lj in enumerate(lt):
        if np.min(np.abs(lj - pi)) > 1e-9 * max(1.0, abs(lj)):
            rb[j] = -(c @ np.linalg.solve(lj * np.eye(n) - Ad, Bb.astype(complex)) + db) * r[j]
        else:
            rb[j] = -np.linalg.det(np.block([[lj * np.eye(n) - Ad, -Bb[:, None]],
                                             [c[None, :], np.array([[db]])]])) / den[j]
    return r, rb


INVERSE_TOLERANCE = 1e-6  # |H G| may differ from 1 by this much at the check frequencies


def _check_inverts(dm: DiscreteModel, pf: PartialFractions) -> None:
    """Refuse an inverse that does not invert: |H G| = 1 on the unit circle
    (exactly for the exact inverse, in magnitude for the reflected one,
    docs/theory.md section 6.5), checked at a few frequencies up to 0.9 fs/2;
    why a design can fail it: docs/theory.md section 6.12.
    """
    n = dm.Ad.shape[0]
    fn = 0.5 / dm.dt
    freqs = fn * np.array([1e-4, 1e-2, 0.1, 0.5, 0.9])
    z = np.exp(2j * np.pi * freqs * dm.dt)
    with np.errstate(all="ignore"):
        G = frequency_response(dm, freqs)[0]
        H = pf.d_v + np.sum(pf.r_v[:, None] / (z[None, :] - pf.poles[:, None]), axis=0)
        dev = np.abs(np.abs(H * G) - 1.0)
    if not (np.all(np.isfinite(pf.r_v)) and np.all(np.isfinite(pf.r_b))
            and np.all(dev < INVERSE_TOLERANCE)):
        worst = float(np.nanmax(np.where(np.isfinite(dev), dev, np.inf)))
        raise EstimationError(
            f"the inverse of the sampled {n}-state model does not invert it (| |H G| - 1 | = "
            f"{worst:.3g} > {INVERSE_TOLERANCE:g} on the unit circle): its zeros cannot be "
            f"computed to working precision at dt = {dm.dt!r} s; take fewer modes")


def conjugate_pairs(poles, order, tol: float):
    """Each real pole j as (j, None) and each complex one with its nearest
    conjugate k as (j, k), visiting the poles in ``order``; a pole is real when
    |Im| <= ``tol`` |pole|."""
    used = np.zeros(len(poles), bool)
    for j in order:
        if used[j]:
            continue
        used[j] = True
        k = None
        if abs(poles[j].imag) > tol * max(abs(poles[j]), 1e-300):
            k = min(np.flatnonzero(~used), key=lambda k: abs(poles[k] - np.conj(poles[j])))
            used[k] = True
        yield j, k


def modal_realization(pf: PartialFractions) -> DiscreteModel:
    """A real state-space form of the partial fractions: one state per real
    pole, a 2x2 rotation block per complex pair (real and imaginary parts of
    the complex mode, whose output is twice the real part)."""
    poles, rv, rb = pf.poles, pf.r_v, pf.r_b
    blocks, Bs, Cs = [], [], []
    for j, k in conjugate_pairs(poles, np.argsort(-np.abs(poles.imag)), 1e-9):
        if k is None:
            blocks.append([[poles[j].real]])
            Bs.append([[rv[j].real, rb[j].real]])
            Cs.append([1.0])
            continue
        if poles[j].imag < 0:  # keep the upper one
            j = k
        a, w = poles[j].real, poles[j].imag
        blocks.append([[a, -w], [w, a]])
        Bs.append([[rv[j].real, rb[j].real], [rv[j].imag, rb[j].imag]])
        Cs.append([2.0, 0.0])
    return DiscreteModel(Ad=scipy.linalg.block_diag(*blocks), Bd=np.vstack(Bs),
                         C=np.concatenate(Cs)[None, :], D=np.array([[pf.d_v, pf.d_b]]),
                         dt=pf.dt)


def butterworth(order: int, cutoff_hz: float, dt: float) -> DiscreteModel:
    """Discrete Butterworth low-pass (bilinear, unit static gain), SISO."""
    z, p, k = scipy.signal.butter(order, cutoff_hz, fs=1.0 / dt, output="zpk")
    A, B, C, D = scipy.signal.zpk2ss(z, p, k)
    return DiscreteModel(Ad=A, Bd=B, C=C, D=D, dt=dt)


def series(first: DiscreteModel, second: DiscreteModel) -> DiscreteModel:
    """``second`` driven by output 0 of ``first`` (inputs of ``first``)."""
    C1, D1 = first.C[[0]], first.D[[0]]
    A = np.block([[first.Ad, np.zeros((first.Ad.shape[0], second.Ad.shape[0]))],
                  [second.Bd @ C1, second.Ad]])
    return DiscreteModel(Ad=A, Bd=np.vstack([first.Bd, second.Bd @ D1]),
                         C=np.hstack([second.D @ C1, second.C]), D=second.D @ D1, dt=first.dt)


def frequency_response(dm: DiscreteModel, freq_hz, *, output: int = 0) -> np.ndarray:
    """Discrete transfer at e^{i 2 pi f dt}, shape (n_inputs, n_freq)."""
    f = np.atleast_1d(np.asarray(freq_hz, float))
    n = dm.Ad.shape[0]
    return np.column_stack([dm.C[output] @ np.linalg.solve(z * np.eye(n) - dm.Ad, dm.Bd)
                            + dm.D[output] for z in np.exp(2j * np.pi * f * dm.dt)])


def error_bandwidth(pf: PartialFractions, plant: DiscreteModel, lowpass: DiscreteModel, *,
                    tolerance: float = 0.01) -> dict:
    """Frequencies [Hz] up to which the estimate of a force tone is within
    ``tolerance`` of the truth, on the estimator's own model.

    ``pf`` the inverse, ``plant`` its sampled model, ``lowpass`` its band
    limit. Returns ``complex_hz`` (|F^/F - 1| < tol, amplitude and phase),
    ``magnitude_hz`` (||F^/F| - 1| < tol) and ``low_frequency_delay_s``
    (docs/theory.md section 6.12).
    """
    fn = 0.5 / plant.dt
    f = np.geomspace(1.0, fn * 0.999, 1500)
    z = np.exp(2j * np.pi * f * plant.dt)
    A = np.full(z.shape, float(plant.D[0, 0]) * pf.d_v, dtype=complex)
    for lam, lt in zip(pf.zeros[pf.reflected], pf.poles[pf.reflected]):
        A *= (z - lam) / (z - lt)
    T = frequency_response(lowpass, f)[0] * A
    fc, fm = (float(f[np.argmax(bad)]) if bad.any() else float(fn)
              for bad in (np.abs(T - 1) >= tolerance, np.abs(np.abs(T) - 1) >= tolerance))
    ph = np.unwrap(np.angle(T[:50]))
    delay = float(-(ph[1] - ph[0]) / (2 * np.pi * (f[1] - f[0])))
    return {"complex_hz": fc, "magnitude_hz": fm, "low_frequency_delay_s": delay}


def check_lowpass_order(order, *, hi: int) -> int:
    """A Butterworth order, an integer in 1..hi."""
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) \
            or not 1 <= order <= hi:
        raise EstimationError(f"lowpass_order = {order!r} must be an integer in 1..{hi}")
    return int(order)


class InverseEstimator(LinearFilterEstimator):
    """The causal minimum-phase inverse with a Butterworth band limit
    (docs/theory.md section 6.5).

    Parameters
    ----------
    sensor, dt, n_modes, base_input, warn_nyquist
        The arguments every estimator takes (:func:`~.checks.check_design`).
    bandwidth_hz : float, optional
        Cut-off of the Butterworth band limit [Hz], in (0, fs/2); default
        50 kHz, at most fs/5 (:func:`~.checks.band_limit`).
    lowpass_order : int, default 4
        Its order (1-8); the inverse is biproper, so any order >= 1 bounds
        the noise gain.

    Attributes
    ----------
    reflected : ndarray of bool
        Which zeros were reflected.
    bandwidth : dict
        The error bandwidths of :func:`error_bandwidth`.

    Examples
    --------
    >>> from piezocantilever import presets
    >>> est = InverseEstimator(presets.prc400(), dt=1e-6, warn_nyquist=False)
    >>> est.info["minimum_phase"]
    False
    """

    name = "inverse"
    default_bandwidth_hz = 50e3

    def __init__(self, sensor: Sensor, *, dt: float, n_modes: int = 4,
                 base_input: str = "position", bandwidth_hz: float | None = None,
                 lowpass_order: int = 4, warn_nyquist: bool = True) -> None:
        dt, n_modes, base_input = check_design(sensor, dt, n_modes, base_input)
        bandwidth_hz = band_limit(bandwidth_hz, where="bandwidth_hz", dt=dt,
                                  default_hz=self.default_bandwidth_hz)
        lowpass_order = check_lowpass_order(lowpass_order, hi=8)
        plant = sensor_plant(sensor, n_modes=n_modes, base_input=base_input, dt=dt)
        if warn_nyquist:
            nyquist_warning(plant.omega, dt, model=f"DPM-{n_modes}")
        pf = inverse_partial_fractions(plant.discrete, reflect=True)
        lowpass = butterworth(lowpass_order, bandwidth_hz, dt)
        self.bandwidth = bw = error_bandwidth(pf, plant.discrete, lowpass)
        notes, info = _describe(pf, bw, n_modes=n_modes, dt=dt, bandwidth_hz=bandwidth_hz,
                                lowpass_order=lowpass_order, w1=float(plant.omega[0]))
        super().__init__(name=self.name, filt=series(modal_realization(pf), lowpass),
                         base_input=base_input, notes=notes, info=info)
        self.n_modes, self.reflected = n_modes, pf.reflected


def _describe(pf, bw, *, n_modes, dt, bandwidth_hz, lowpass_order, w1):
    """The inverse's notes and info (its continuous zeros and poles [rad/s])."""
    # continuous equivalents; a pole or zero at z = 0 (the one-sample memory of a
    # base-position input) is a pure delay with no continuous equivalent: left out
    zc = np.log(pf.zeros[pf.zeros != 0].astype(complex)) / dt
    pc = np.log(pf.poles[pf.poles != 0].astype(complex)) / dt
    refl = np.log(pf.zeros[pf.reflected].astype(complex)) / dt
    notes = (f"causal inverse of DPM-{n_modes} (static-correction realisation, exact static "
             f"gain), input V_o itself (no derivative)",
             "stabilised by reflecting the zeros of the sampled force-to-voltage map that lie "
             "outside the unit circle to 1/conj(z): exact magnitude and static gain, all-pass "
             "phase; reflected (continuous equivalents, per omega_1): " +
             (", ".join(f"{z.real / w1:.3g}{z.imag / w1:+.3g}j" for z in refl) or "none"),
             f"band limit: Butterworth order {lowpass_order} at {bandwidth_hz:.6g} Hz",
             f"error below 1 % up to {bw['complex_hz']:.4g} Hz (amplitude and phase), "
             f"amplitude within 1 % up to {bw['magnitude_hz']:.4g} Hz, delay "
             f"{bw['low_frequency_delay_s'] * 1e6:.3g} us")
    # anti-resonances (lightly damped zeros) inside the band become lightly damped poles of
    # the inverse: it rings there after any change of force
    ring = [z for z in zc if z.imag > 0 and abs(z) < 2 * 2 * math.pi * bandwidth_hz
            and abs(z.real) < 0.05 * abs(z)]
    if ring:
        notes = notes + (
            "lightly damped zeros (anti-resonances) within twice the band: " + ", ".join(
                f"{abs(z) / (2 * math.pi):.4g} Hz (decay time {1e3 / abs(z.real):.3g} ms)"
                for z in ring) + "; the estimate rings there: lower bandwidth_hz below them",)
    info = {"model": f"DPM-{n_modes} static-correction",
            "zeros_rad_s": [[z.real, z.imag] for z in zc],
            "poles_rad_s": [[p.real, p.imag] for p in pc],
            "reflected_zeros_rad_s": [[z.real, z.imag] for z in refl],
            "minimum_phase": bool(not pf.reflected.any()), "bandwidth_hz": float(bandwidth_hz),
            "lowpass_order": lowpass_order, "error_bandwidth": bw,
            "delay_s": bw["low_frequency_delay_s"]}
    return notes, info
