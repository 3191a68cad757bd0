"""Kalman force estimator: DPM-n with the tip force as a random-walk state
(docs/theory.md section 6.7, choice (c): input estimation, no derivative of V_o).

The sampled model (:mod:`piezocantilever.models.plant`) is augmented by the
force as a random walk or an integrated random walk, whose intensity q follows
from a requested bandwidth (section 6.7; Brown and Hwang, Introduction to
Random Signals and Applied Kalman Filtering, 4th ed., ch. 8). The measurement
noise defaults to the bridge's Johnson noise
(:func:`piezocantilever.readout.noise.bridge_johnson_density`). The filter runs
with its steady-state gain, so it is one LTI filter; a NaN voltage skips the
measurement update (:attr:`predicted`, the recursion's prediction step) and the
reported force standard deviation grows over the gap.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg

from .. import validation
from ..models.statespace import DiscreteModel
from ..parameters import Sensor
from ..readout.noise import bridge_johnson_density
from ..models.plant import sensor_plant
from .edges import low_frequency_delay
from ..errors import EstimationError
from .base import LinearFilterEstimator
from .checks import band_limit, check_design, nyquist_warning, paired_samples

__all__ = ["KalmanEstimator", "FORCE_MODELS"]

FORCE_MODELS = ("random-walk", "integrated-random-walk")


class KalmanEstimator(LinearFilterEstimator):
    """Steady-state Kalman force estimator (docs/theory.md section 6.7).

    Parameters
    ----------
    sensor, dt, n_modes, base_input, warn_nyquist
        The arguments every estimator takes (:func:`~.checks.check_design`).
    bandwidth_hz : float, optional
        Target estimation bandwidth f_c [Hz], in (0, fs/2), which sets the
        random-walk intensity; default 50 kHz, at most fs/5
        (:func:`~.checks.band_limit`). Ignored when ``process_noise`` is given.
    force_model : {"random-walk", "integrated-random-walk"}, default "random-walk"
    process_noise : float, optional
        Random-walk intensity q [N^2/s] (or [N^2/s^3] for the integrated
        walk); default from ``bandwidth_hz``.
    voltage_noise_density : float, optional
        One-sided V_o noise density [V/sqrt(Hz)]; default the bridge's Johnson
        noise at ``temperature``.
    base_noise_std : float, optional
        RMS noise of the base signal per sample [m or m/s^2]; default 0.1 nm
        for a position input, 0 for an acceleration input.
    temperature : float, default 300
        Bridge temperature [K] for the default voltage noise.

    Notes
    -----
    The filter has 2 n_modes + 1 states (+1 for a position input, +1 for the
    integrated random walk).
    Outputs of :attr:`filter`: ``force`` [N], ``tip_deflection`` [m] (the
    estimated w_L), and ``force_rate`` [N/s] for the integrated random walk.
    A NaN voltage skips the measurement update (:attr:`predicted`).

    Examples
    --------
    >>> from piezocantilever import presets
    >>> est = KalmanEstimator(presets.prc400(), dt=1e-6, bandwidth_hz=20e3,
    ...                       warn_nyquist=False)
    >>> est.output_names
    ('force', 'tip_deflection')
    """

    name = "kalman"
    default_bandwidth_hz = 50e3
    skips_missing_voltage = True

    def __init__(self, sensor: Sensor, *, dt: float, n_modes: int = 4,
                 base_input: str = "position", bandwidth_hz: float | None = None,
                 force_model: str = "random-walk", process_noise: float | None = None,
                 voltage_noise_density: float | None = None,
                 base_noise_std: float | None = None, temperature: float = 300.0,
                 warn_nyquist: bool = True) -> None:
        dt, n_modes, base_input = check_design(sensor, dt, n_modes, base_input)
        if force_model not in FORCE_MODELS:
            raise EstimationError(f"force_model = {force_model!r} must be one of "
                                  f"{list(FORCE_MODELS)}")
        bandwidth_hz = band_limit(bandwidth_hz, where="bandwidth_hz", dt=dt,
                                  default_hz=self.default_bandwidth_hz)
        # the V_o density e_n [V/sqrt(Hz)] and the base noise per sample: as given, or the
        # bridge's Johnson noise and 0.1 nm for a position input
        en = bridge_johnson_density(sensor, temperature=validation.positive(
            temperature, where="temperature", unit="K", error=EstimationError)) \
            if voltage_noise_density is None else validation.positive(
                voltage_noise_density, where="voltage_noise_density", unit="V/sqrt(Hz)",
                error=EstimationError)
        sb = (0.1e-9 if base_input == "position" else 0.0) if base_noise_std is None \
            else validation.nonnegative(base_noise_std, where="base_noise_std",
                                        error=EstimationError)
        plant = sensor_plant(sensor, n_modes=n_modes, base_input=base_input, dt=dt)
        if warn_nyquist:
            nyquist_warning(plant.omega, dt, model=f"DPM-{n_modes}")
        d = _design(plant, n_modes=n_modes, bandwidth_hz=bandwidth_hz, force_model=force_model,
                    process_noise=process_noise, en=en, sb=sb)
        super().__init__(name=self.name, filt=d["filt"], base_input=base_input,
                         output_names=d["names"], notes=d["notes"], info=d["info"],
                         predictor=d["pred"])
        self.n_modes = n_modes
        # continuous equivalents of the poles; the base-position memory state's pole at
        # z = 0 is a pure one-sample delay with none, and is left out
        zp = self.poles
        poles = np.log(zp[np.abs(zp) > 1e-12].astype(complex)) / self.dt
        self.info["filter_poles_rad_s"] = [[z.real, z.imag] for z in poles]
        self._pred = d["pred"]  # the prediction step as built (the filter's coordinates)
        self._cov = d["cov"]  # dict: F, Q, R, K, ImKH, P_prior, i_force

    def discrete_predictor(self) -> DiscreteModel:
        """The prediction step alone (no measurement update), in the coordinates of
        :meth:`discrete_filter`; inputs [voltage (unused), base]."""
        return self._pred

    def force_std(self) -> float:
        """Steady-state standard deviation of the force estimate [N].

        The posterior standard deviation of the force state: the error the
        filter expects when the force moves as its random-walk model says.
        For a force that stays constant the estimate scatters less, by the
        measurement noise alone: ``info["noise_only_std"]``.
        """
        return float(self.info["force_std"])

    def _whole_record(self, voltage, base):
        self.reset()
        return self.run_with_std(voltage, base)

    def run_with_std(self, voltage, base) -> tuple[np.ndarray, np.ndarray]:
        """Force (n_time,) [N] and its standard deviation (n_time,) [N].

        The deviation is the steady value except around NaN voltages, where
        the covariance of the filter actually run (steady gain, predictions
        over the gap) is propagated until it has returned to the steady value.
        """
        v, b = paired_samples(voltage, base)
        force = self.update_many(v, b)
        n = v.shape[0]
        std = np.full(n, self.force_std())
        gaps = np.flatnonzero(np.isnan(v))
        c = self._cov
        F, Q, R, K, ImKH, i, Pss = (c[k] for k in ("F", "Q", "R", "K", "ImKH", "i_force",
                                                    "P_prior"))
        k, P = (int(gaps[0]) if gaps.size else n), Pss.copy()
        while k < n:
            # Joseph form of the measurement update, right for any gain
            Ppost = P if np.isnan(v[k]) else ImKH @ P @ ImKH.T + (K * R) @ K.T
            std[k] = math.sqrt(max(Ppost[i, i], 0.0))
            P = F @ Ppost @ F.T + Q
            k += 1
            if k < n and not np.isnan(v[k]) and \
                    np.max(np.abs(P - Pss)) <= 1e-9 * np.max(np.abs(Pss)):
                nxt = gaps[gaps >= k]  # back at the steady value: on to the next gap
                k, P = (int(nxt[0]) if nxt.size else n), Pss.copy()
        return force, std


def _filter_riccati(F: np.ndarray, H: np.ndarray, Q: np.ndarray, R: np.ndarray,
                    *, max_iter: int = 64) -> np.ndarray | None:
    """The stabilising prior covariance P of the filter Riccati equation
    P = F P F^T + Q - F P H^T (H P H^T + R)^-1 H P F^T, by the structure-preserving
    doubling algorithm (docs/theory.md section 6.7), or None when it does not converge.

    With A = F^T, G = H^T R^-1 H and A_0 = A, G_0 = G, X_0 = Q, each step
    W = I + G_k X_k, A_k+1 = A_k W^-1 A_k, G_k+1 = G_k + A_k W^-1 G_k A_k^T,
    X_k+1 = X_k + A_k^T X_k W^-1 A_k; X_k converges to P quadratically, the error
    falling as rho^(2^k) with rho the spectral radius of the closed loop. Only
    products and one LU factorisation of W per step: no eigenvalue problem of the
    2n pencil, whose QZ reordering loses accuracy when the states span many
    decades (E.K.-W. Chu, H.-Y. Fan, W.-W. Lin, Linear Algebra Appl. 396 (2005)
    55-80).
    """
    n = F.shape[0]
    eye = np.eye(n)
    A = np.array(F.T, dtype=float)
    G = H.T @ np.linalg.solve(R, H)
    X = np.array(Q, dtype=float)
    with np.errstate(over="ignore", invalid="ignore"):  # a diverging X is returned as None
        for _ in range(max_iter):
            lu = scipy.linalg.lu_factor(eye + G @ X, check_finite=False)
            WA = scipy.linalg.lu_solve(lu, A, check_finite=False)
            WG = scipy.linalg.lu_solve(lu, G, check_finite=False)
            Xn = X + A.T @ X @ WA
            G = G + A @ WG @ A.T
            A = A @ WA
            Xn = (Xn + Xn.T) / 2
            G = (G + G.T) / 2
            if not (np.all(np.isfinite(Xn)) and np.all(np.isfinite(G))):
                return None
            change = np.max(np.abs(Xn - X))
            X = Xn
            if change <= 1e-14 * np.max(np.abs(X)):
                return X
    return None


def stationary_covariance(A: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """Sigma = sum_k A^k Q A^k^T (Sigma = A Sigma A^T + Q, A stable) by Smith's
    doubling: Sigma_2k = Sigma_k + A_k Sigma_k A_k^T, A_2k = A_k^2, until a step
    leaves Sigma unchanged or is not finite. The Kronecker or bilinear solve is
    ill-conditioned when the states span many decades; doubling only multiplies
    matrices and adds positive semidefinite terms, so nothing cancels."""
    S, Ak = np.array(Q, dtype=float), np.array(A, dtype=float)
    for _ in range(64):  # 2^64 terms: converged for any spectral radius < 1 - 1e-18
        Sn = S + Ak @ S @ Ak.T
        if np.array_equal(Sn, S) or not np.all(np.isfinite(Sn)):
            break
        S, Ak = Sn, Ak @ Ak
    return Sn


def _augmented(dm, *, irw: bool, q: float, sb: float, dt: float):
    """The sampled DPM with the force states appended (module docstring):
    (F, Gb the base column, Q, Hfull the voltage and deflection rows)."""
    nx = dm.Ad.shape[0]
    Ff, Qf = (np.array([[1.0, dt], [0.0, 1.0]]), np.array([[dt ** 3 / 3, dt ** 2 / 2],
                                                           [dt ** 2 / 2, dt]])) if irw \
        else (np.ones((1, 1)), np.array([[dt]]))
    nf = Ff.shape[0]
    # the FOH/ZOH force enters x[k+1] through Bf f[k]; the force's own state feeds it
    F = scipy.linalg.block_diag(dm.Ad, Ff)
    F[:nx, nx] = dm.Bd[:, 0]
    Gb = np.concatenate([dm.Bd[:, 1], np.zeros(nf)])
    Q = scipy.linalg.block_diag(np.zeros((nx, nx)), q * Qf) + sb ** 2 * np.outer(Gb, Gb)
    Hfull = np.hstack([dm.C, dm.D[:, [0]], np.zeros((2, nf - 1))])
    return F, Gb, Q, Hfull


def _steady_gain(F, H, Q, R, *, n_modes: int, dt: float):
    """(prior covariance P, gain K (nz, 1), I - K H) at steady state."""
    try:
        P = _filter_riccati(F, H, Q, R)
        if P is None:  # no convergence: the generalised eigenvalue solver decides
            P = scipy.linalg.solve_discrete_are(F.T, H.T, Q, R)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise EstimationError(f"kalman: the Riccati equation of the DPM-{n_modes} filter at "
                              f"dt = {dt!r} s has no stabilising solution ({exc}); take fewer "
                              "modes") from None
    P = (P + P.T) / 2
    K = P @ H.T / (H @ P @ H.T + R)[0, 0]  # (nz, 1)
    return P, K, np.eye(F.shape[0]) - K @ H


def _lti_form(F, Gb, K, ImKH, Hfull, Db, *, nx: int, irw: bool, dt: float):
    """The filter with the prior as state, inputs [V, b], outputs on the
    posterior (force, tip deflection, force rate), and its prediction step."""
    names = ("force", "tip_deflection") + (("force_rate",) if irw else ())
    nz, k = F.shape[0], K[:, 0]
    E, Eb = np.zeros((len(names), nz)), np.zeros(len(names))
    E[0, nx], E[1], Eb[1] = 1.0, Hfull[1], Db[1]
    if irw:
        E[2, nx + 1] = 1.0
    filt = DiscreteModel(Ad=F @ ImKH, Bd=np.column_stack([F @ k, Gb - F @ k * Db[0]]),
                         C=E @ ImKH, D=np.column_stack([E @ k, Eb - E @ k * Db[0]]), dt=dt)
    pred = DiscreteModel(Ad=F, Bd=np.column_stack([np.zeros(nz), Gb]), C=E,
                         D=np.column_stack([np.zeros(len(names)), Eb]), dt=dt)
    return filt, pred, names


def _design(plant, *, n_modes, bandwidth_hz, force_model, process_noise, en, sb) -> dict:
    """The filter, its predictor, covariances, notes and info (module docstring) on
    ``plant``, with the V_o density ``en`` and the base noise per sample ``sb``."""
    dm = plant.discrete
    dt = dm.dt
    nx = dm.Ad.shape[0]
    S = float(plant.continuous.dc_gain()[0, 0])  # V/N, exact static gain
    r_c = en ** 2 / 2.0
    wc = 2 * math.pi * bandwidth_hz
    irw = force_model == "integrated-random-walk"
    if process_noise is None:
        q = (wc / S) ** 2 * r_c if not irw else wc ** 4 * r_c / S ** 2
    else:
        q = validation.positive(process_noise, where="process_noise", error=EstimationError)
    F, Gb, Q, Hfull = _augmented(dm, irw=irw, q=q, sb=sb, dt=dt)
    Db = dm.D[:, 1]
    H = Hfull[[0]]
    R = np.array([[en ** 2 / (2 * dt) + (sb * Db[0]) ** 2]])
    P, K, ImKH = _steady_gain(F, H, Q, R, n_modes=n_modes, dt=dt)
    Ppost = ImKH @ P @ ImKH.T + (K * R[0, 0]) @ K.T
    filt, pred, names = _lti_form(F, Gb, K, ImKH, Hfull, Db, nx=nx, irw=irw, dt=dt)
    fstd = math.sqrt(Ppost[nx, nx])
    # scatter of the estimate from the measurement noise alone (a constant force):
    # stationary covariance of the filter driven by white V and base noise
    Wn = np.diag([en ** 2 / (2 * dt), sb ** 2])
    Sig = stationary_covariance(filt.Ad, filt.Bd @ Wn @ filt.Bd.T)
    noise_std = math.sqrt(float(filt.C[0] @ Sig @ filt.C[0] + filt.D[0] @ Wn @ filt.D[0]))
    notes = (f"Kalman filter on DPM-{n_modes} (static-correction realisation) with the force "
             f"as a {force_model} state; steady-state gain.",
             f"noise: V_o {en:.3g} V/sqrt(Hz), base {sb:.3g} per sample; random-walk "
             f"intensity q = {q:.3g} (target bandwidth {bandwidth_hz:.6g} Hz).",
             f"steady-state force standard deviation {fstd:.3g} N (error under the "
             f"random-walk prior); scatter for a constant force {noise_std:.3g} N rms.")
    info = {"model": f"DPM-{n_modes} static-correction", "force_model": force_model,
            "bandwidth_hz": float(bandwidth_hz), "process_noise": q,
            "voltage_noise_density": en, "base_noise_std": sb, "force_std": fstd,
            "noise_only_std": noise_std, "static_sensitivity": S,
            "delay_s": low_frequency_delay(filt, plant.discrete)}
    cov = {"F": F, "Q": Q, "R": R[0, 0], "K": K, "ImKH": ImKH, "P_prior": P, "i_force": nx}
    return {"filt": filt, "pred": pred, "names": names, "notes": notes, "info": info,
            "cov": cov}
