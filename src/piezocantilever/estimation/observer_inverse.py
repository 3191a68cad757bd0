"""The observer-based inverse: the paper's estimation path, made to work
(paper eqs. 13-25, docs/theory.md sections 6.8 and 7, choice (d)).

The relative-degree inverse f' = (V_o' - C A x) / D_res takes the
variable-structure observer's V_o' (eqs. 21-25), anchored to V_o by a
complementary filter crossing over at ``complementary_hz``, with its poles
reflected and band-limited as in the ``inverse`` method
(:mod:`piezocantilever.estimation.inverse`), driven by V_c and S'' (measured,
or from two cascaded VSOs on a base position). The whole path is one compiled
loop, so streaming and batch agree sample for sample.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from .. import validation
from ..models.statespace import DiscreteModel
from ..parameters import Sensor
from ..kernels import filters, observers
from ..models.plant import sensor_plant
from .edges import Edges, decay_samples, low_frequency_delay, radius
from ..errors import EstimationError
from .base import ForceEstimator
from .checks import (DEFAULT_BAND_FRACTION, OBSERVER_BAND_FRACTION, band_limit, check_design,
                     nyquist_warning, paired_samples)
from .inverse import (butterworth, check_lowpass_order, inverse_partial_fractions,
                      modal_realization, series)
from .observer import VariableStructureObserver, vso_gains

__all__ = ["ObserverEstimator", "ChatteringWarning"]


class ChatteringWarning(UserWarning):
    """The observer's switching gain is large for the sample time."""


class ObserverEstimator(ForceEstimator):
    """Observer-estimated V_o' (and S'') into the stabilised differentiated
    inverse (docs/theory.md section 6.8).

    Parameters
    ----------
    sensor, dt, n_modes, base_input, warn_nyquist
        The arguments every estimator takes (:func:`~.checks.check_design`).
        For a position input S'' comes from two cascaded observers on S.
    bandwidth_hz : float, optional
        Band limit of the stabilised inverse [Hz], in (0, fs/2), as for
        :class:`~.inverse.InverseEstimator`; default 50 kHz, at most fs/5.
    lowpass_order : int, default 4
        Order of its Butterworth band limit (1-8).
    observer_hz : float, optional
        Bandwidth of the VSO on V_o (k0 = 2 w, k2 = w^2) [Hz], in (0, fs/2);
        default 100 kHz, capped at fs/10 (the Euler step needs w dt < 1,
        docs/theory.md section 7.3).
    voltage_bound : float, optional
        Bound on |V_o''| [V/s^2]; default |S| force_scale omega_1^2 (a force of
        ``force_scale`` moving at the first natural frequency).
    k1 : float, optional
        Switching gain of the V_o observer [V/s^2]; default 1.5 x the bound;
        must exceed it (docs/theory.md section 7.2).
    base_observer_hz : float, optional
        Bandwidth of the two base VSOs (position input only) [Hz]; default
        50 kHz, capped at fs/10.
    base_bounds : (float, float), default (1e3, 1e9)
        Bounds on |S''| [m/s^2] and on the rate of S'' [m/s^3] for the two
        base VSOs; their k1 are 1.5 x these.
    complementary_hz : float, default 1000
        Crossover eps / 2 pi of the complementary filter [Hz], in (0, fs/2).
    force_scale : float, default 1e-7
        The force [N] the default bound and the chattering warning refer to.

    Notes
    -----
    ``update_many_all`` returns (n_time, 4): force [N], V_o' estimate [V/s],
    V_c [V], S'' used [m/s^2]. A NaN input holds the last force (``held``).
    :attr:`inverse_filter` is the linear part, driven by [V_c, S''].

    Examples
    --------
    >>> from piezocantilever import presets
    >>> est = ObserverEstimator(presets.prc400(), dt=1e-6, warn_nyquist=False)
    >>> est.name, est.discrete_filter() is None
    ('observer', True)
    """

    name = "observer"
    default_bandwidth_hz = 50e3
    default_observer_hz = 100e3
    default_base_observer_hz = 50e3

    def __init__(self, sensor: Sensor, *, dt: float, n_modes: int = 4,
                 base_input: str = "position", bandwidth_hz: float | None = None,
                 lowpass_order: int = 4, observer_hz: float | None = None,
                 voltage_bound: float | None = None, k1: float | None = None,
                 base_observer_hz: float | None = None,
                 base_bounds: tuple[float, float] = (1e3, 1e9),
                 complementary_hz: float = 1e3, force_scale: float = 1e-7,
                 warn_nyquist: bool = True) -> None:
        d = _design(sensor, dt=dt, n_modes=n_modes, base_input=base_input,
                    bandwidth_hz=bandwidth_hz, lowpass_order=lowpass_order,
                    observer_hz=observer_hz, voltage_bound=voltage_bound, k1=k1,
                    base_observer_hz=base_observer_hz, base_bounds=base_bounds,
                    complementary_hz=complementary_hz, force_scale=force_scale,
                    warn_nyquist=warn_nyquist, defaults=self)
        self.dt, self.n_modes, self.base_input = float(dt), int(n_modes), base_input
        f = self._filt = d["filt"]  # the inverse and its band limit
        self._par = d["par"]  # kernels.observers.PaperPath
        self._rec, _ = filters.build(f.Ad, f.Bd, f.C, f.D, form="dense")
        self._obs = np.zeros(7)  # the observers' and the complementary filter's state
        self._v1, self._b1, self._o1 = np.empty(1), np.empty(1), np.empty((1, 4))
        self.notes, self.info = tuple(d["notes"]), dict(d["info"])
        self.reset()

    @property
    def inverse_filter(self) -> DiscreteModel:
        """The stabilised inverse with its band limit, inputs [V_c [V], S'' [m/s^2]],
        output force [N]: the linear part the compiled loop runs (dense)."""
        return self._filt

    @property
    def paper_path(self):
        """The constants the paper path runs
        (:class:`~piezocantilever.kernels.observers.PaperPath`: sample time,
        complementary-filter crossover, the observers' gains), as ``update``
        passes them; what an export reads."""
        return self._par

    def edges(self) -> Edges:
        """Start edge: the slowest of the inverse's recursion, the observers and the
        complementary filter (each decays as exp(-omega dt) per sample or slower);
        causal, so no end edge (:mod:`.edges`)."""
        rates = [self.info["complementary_hz"], self.info["observer"]["k0"] / (4 * math.pi)]
        rho = max([radius(np.linalg.eigvals(self._filt.Ad))]
                  + [math.exp(-2 * math.pi * f * self.dt) for f in rates])
        return Edges(start_samples=decay_samples(rho), end_samples=0,
                     delay_s=self.info["delay_s"],
                     how="start: the slowest of the inverse, the observers and the "
                         "complementary filter from the zero state; causal: no end edge")

    def _run(self, v, b, out) -> None:
        r = self._rec
        observers.paper_run(v, b, *self._par, self._obs, r.M, r.x, r.y, r.xn, out)

    def reset(self) -> None:
        self._rec.x[:] = 0.0
        self._rec.y[:] = 0.0
        self._obs[:] = 0.0
        self._last = 0.0
        self.held = False

    def update(self, voltage: float, base: float) -> float:
        voltage, base = float(voltage), float(base)
        if not (math.isfinite(voltage) and math.isfinite(base)):
            self.held = True
            return self._last
        self._v1[0], self._b1[0] = voltage, base
        self._run(self._v1, self._b1, self._o1)
        self.held = False
        self._last = float(self._o1[0, 0])
        return self._last

    def update_many_all(self, voltage, base) -> np.ndarray:
        v, b = paired_samples(voltage, base)
        out = np.empty((v.shape[0], 4))
        if np.isfinite(v).all() and np.isfinite(b).all():
            self._run(v, b, out)
        else:  # sample by sample: a non-finite input holds the last force
            for k in range(v.shape[0]):
                self.update(v[k], b[k])
                out[k] = (self._last, np.nan, np.nan, np.nan) if self.held else self._o1[0]
        if v.shape[0]:
            self._last = float(out[-1, 0])
        return out


def _checked_bounds(base_bounds) -> tuple[float, float]:
    """The two bounds of the base observers: on |S''| [m/s^2] and on its rate [m/s^3]."""
    bounds = tuple(base_bounds) if isinstance(base_bounds, (tuple, list)) else ()
    if len(bounds) != 2:
        raise EstimationError(f"base_bounds = {base_bounds!r} must be two bounds: on |S''| "
                              "[m/s^2] and on the rate of S'' [m/s^3]")
    return tuple(validation.nonnegative(bb, where="base_bounds", error=EstimationError)
                 for bb in bounds)


def _observer_gains(dt, observer_hz, bound, k1, base_observer_hz, base_bounds):
    """(the voltage observer's gains, the two base observers' gains), each
    checked by constructing its observer (k1 > bound, Euler stability)."""
    g = vso_gains(bandwidth_hz=observer_hz, bound=bound)
    g["k1"] = g["k1"] if k1 is None else k1
    gb = [vso_gains(bandwidth_hz=base_observer_hz, bound=bb) for bb in base_bounds]
    for gains, bb in zip([g, *gb], [bound, *base_bounds]):
        VariableStructureObserver(dt=dt, bound=bb, **gains)
    return g, gb


def _design(sensor, *, dt, n_modes, base_input, bandwidth_hz, lowpass_order, observer_hz,
            voltage_bound, k1, base_observer_hz, base_bounds, complementary_hz, force_scale,
            warn_nyquist, defaults) -> dict:
    """The observers' gains, the inverse filter, notes and info (module docstring);
    the default bandwidths are those of the estimator ``defaults``."""
    dt, n_modes, base_input = check_design(sensor, dt, n_modes, base_input)
    bandwidth_hz, observer_hz, base_observer_hz, complementary_hz = (
        band_limit(v, where=w, dt=dt, default_hz=d, fraction=fr) for v, w, d, fr in (
            (bandwidth_hz, "bandwidth_hz", defaults.default_bandwidth_hz, DEFAULT_BAND_FRACTION),
            (observer_hz, "observer_hz", defaults.default_observer_hz, OBSERVER_BAND_FRACTION),
            (base_observer_hz, "base_observer_hz", defaults.default_base_observer_hz,
             OBSERVER_BAND_FRACTION),
            (complementary_hz, "complementary_hz", 1e3, DEFAULT_BAND_FRACTION)))
    lowpass_order = check_lowpass_order(lowpass_order, hi=8)
    force_scale = validation.positive(force_scale, where="force_scale", unit="N",
                                      error=EstimationError)
    voltage_bound, k1 = (None if v is None else validation.nonnegative(
        v, where=w, error=EstimationError) for v, w in ((voltage_bound, "voltage_bound"),
                                                        (k1, "k1")))
    base_bounds = _checked_bounds(base_bounds)
    plant = sensor_plant(sensor, n_modes=n_modes, base_input="acceleration", dt=dt)
    if warn_nyquist:
        nyquist_warning(plant.omega, dt, model=f"DPM-{n_modes}")
    S = float(plant.continuous.dc_gain()[0, 0])
    w1 = float(plant.omega[0])
    bound = abs(S) * force_scale * w1 ** 2 if voltage_bound is None else voltage_bound
    g, gb = _observer_gains(dt, observer_hz, bound, k1, base_observer_hz, base_bounds)
    # the switching term keeps V^ chattering around V by about k1 dt^2 [V]
    chatter = g["k1"] * dt ** 2 / abs(S)
    if chatter > 0.1 * force_scale:
        warnings.warn(f"observer method: the voltage observer's chattering k1 dt^2 = "
                      f"{g['k1'] * dt ** 2:.3g} V ({chatter:.3g} N of force) exceeds 10 % of "
                      f"force_scale = {force_scale:.3g} N at dt = {dt:.3g} s; give a smaller voltage_bound "
                      f"(k1) or sample faster", ChatteringWarning, stacklevel=4)
    pf = inverse_partial_fractions(plant.discrete, reflect=True)
    filt = series(modal_realization(pf), butterworth(lowpass_order, bandwidth_hz, dt))
    eps = 2 * math.pi * complementary_hz
    par = observers.PaperPath(
        dt=float(dt), eps=float(eps), position=base_input == "position",
        **{f"{p}_{k}": float(gains[k]) for p, gains in (("v", g), ("s", gb[0]), ("r", gb[1]))
           for k in ("k0", "k1", "k2")})
    notes = ("observer path (the paper's): VSO (eqs. 21-25) estimate of V_o' into the "
             f"differentiated relative-degree inverse of DPM-{n_modes} (C_ss B_4ss = 0, so eqs. 17-20 are "
             "not used as printed)",
             f"stabilised: (1) the integration of V_o' is anchored to V_o by a complementary "
             f"filter crossing over at {complementary_hz:.6g} Hz; (2) zeros outside the unit "
             f"circle reflected, Butterworth order {lowpass_order} band limit at "
             f"{bandwidth_hz:.6g} Hz (as the 'inverse' method)",
             f"V_o observer: bandwidth {observer_hz:.6g} Hz, k1 = {g['k1']:.3g} V/s^2 > bound "
             f"{bound:.3g} V/s^2; chattering of V_o' per sample k1 dt = {g['k1'] * dt:.3g} V/s, "
             f"of V^ k1 dt^2 = {g['k1'] * dt ** 2:.3g} V ({chatter:.3g} N of force before the "
             f"band limit)",
             "base: " + ("measured S''" if base_input == "acceleration" else
                         f"S'' from two cascaded VSOs on S at {base_observer_hz:.6g} Hz"))
    info = {"model": f"DPM-{n_modes} static-correction", "observer": g,
            "voltage_bound": bound, "chattering_force": chatter, "base_observers": gb,
            "complementary_hz": complementary_hz,
            "bandwidth_hz": bandwidth_hz, "lowpass_order": lowpass_order,
            # the complementary filter passes V_o itself at low frequency: the inverse
            # through the model sets the lag
            "delay_s": low_frequency_delay(filt, plant.discrete)}
    return {"par": par, "filt": filt, "notes": notes, "info": info}
