"""Synthetic force curves from the closed forms of the contact laws,
written independently of the fitting code."""

from __future__ import annotations

import math

import numpy as np


def hertz_force(d, E_star, R):
    """(4/3) E* sqrt(R) d^1.5 for d > 0 (Johnson 1985, section 4.2)."""
    d = np.maximum(d, 0.0)
    return 4.0 / 3.0 * E_star * math.sqrt(R) * d ** 1.5


def sneddon_from_contact_radius(a, E_star, R):
    """(d, f) of Sneddon's sphere in terms of the contact radius a (Sneddon 1965)."""
    L = np.log((R + a) / (R - a))
    return 0.5 * a * L, 0.5 * E_star * ((R ** 2 + a ** 2) * L - 2 * a * R)


def lagged(command, tau):
    """A first-order lag of time constant ``tau`` [samples] applied to ``command``
    (exact for a piecewise-linear command between samples)."""
    if tau <= 0:
        return np.asarray(command, float).copy()
    out = np.empty_like(command, dtype=float)
    out[0] = command[0]
    e = math.exp(-1.0 / tau)
    for i in range(1, len(command)):
        # exact response to a ramp from command[i-1] to command[i] over one sample
        c0, c1 = command[i - 1], command[i]
        slope = c1 - c0
        out[i] = c1 - slope * tau + (out[i - 1] - c0 + slope * tau) * e
    return out


def curve(*, E_star=2e3, R=5e-6, k=0.02, n_app=1500, n_ret=1500, travel=4e-6,
          contact_at=0.6, noise=2e-11, offset=3e-9, slope=0.0, drift=4e-10, rate=1000.0,
          adhesion=0.0, soft_rise=0.0, seed=0, law=None, lag=0.0):
    """A whole approach-retract record: (advance a [m], force f [N], x0 [m], f_true [N]).

    The stage advances linearly by ``travel`` then retracts (a position sensor
    with a first-order lag of ``lag`` samples, when given, reads it); the tip
    indentation d of the law solves d + law(d) / k = a - x0 for each sample
    (bisection). The measured force adds an offset, a slope in the advance
    [N/m], a drift in time [N/s] at ``rate`` samples per second, white noise,
    an optional exponential soft rise before contact and an adhesive dip on
    the retract.
    """
    rng = np.random.default_rng(seed)
    law = law or (lambda d: hertz_force(d, E_star, R))
    command = np.concatenate([np.linspace(0, travel, n_app), np.linspace(travel, 0, n_ret)])
    a = lagged(command, lag)
    x0 = contact_at * travel
    # d + law(d) / k = a - x0 for d > 0 (bisection, vectorised)
    s = a - x0
    lo = np.zeros_like(s)
    hi = np.maximum(s, 0.0)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        g = mid + law(mid) / k - s
        hi = np.where(g > 0, mid, hi)
        lo = np.where(g > 0, lo, mid)
    d = np.where(s > 0, 0.5 * (lo + hi), 0.0)
    f_true = law(d)
    f = f_true.copy()
    if soft_rise:
        f = f + soft_rise * np.exp(np.minimum(s, 0) / (0.02 * travel)) * (s <= 0)
    if adhesion:
        ret = np.arange(a.size) >= n_app
        f = f - adhesion * np.exp(-((s + 0.05 * travel) / (0.03 * travel)) ** 2) * ret
    t = np.arange(a.size) / rate
    f_meas = f + offset + slope * a + drift * t + rng.normal(0.0, noise, a.size)
    return a, f_meas, x0, f_true


def dwell_curve(*, E_star=2e3, R=5e-6, k=0.02, rate=2000.0, travel=3e-6, speed=10e-6,
                contact_at=0.5, dwell_s=0.5, creep=200e-9, n_mod=6, mod_amp=15e-9,
                noise=2e-11, offset=3e-9, drift=4e-10, seed=0):
    """A force-map protocol with a dwell: extend at ``speed``, a constant-force
    pause of ``dwell_s`` while the stage creeps by ``creep`` (the sample
    creeps under the held force) and ``n_mod`` sine modulations of
    ``mod_amp`` run, then a retract at the same speed.

    The approach follows Hertz's law exactly (the tip indentation d solves
    d + law(d) / k = a - x0 by bisection); during the pause the surface
    creeps with the stage, so the force holds apart from the modulations,
    which the elastic contact in series with the lever follows; the retract
    starts from the crept surface. Returns (t, advance, force, labels, x0,
    index of the approach's last sample).
    """
    rng = np.random.default_rng(seed)
    n_ramp = int(round(travel / speed * rate))
    n_dwell = int(round(dwell_s * rate))
    app = np.linspace(0.0, travel, n_ramp)
    td = np.arange(1, n_dwell + 1) / rate
    creep_t = creep * (1.0 - np.exp(-td / (0.3 * dwell_s))) / (1.0 - math.exp(-1 / 0.3))
    mod = mod_amp * np.sin(2 * math.pi * n_mod * td / dwell_s)
    dwell = travel + creep_t + mod
    ret = np.linspace(travel + creep, 0.0, n_ramp)
    a = np.concatenate([app, dwell, ret])
    surface = np.concatenate([np.zeros(n_ramp), creep_t, np.full(n_ramp, creep)])
    x0 = contact_at * travel
    s = a - x0 - surface
    law = lambda d: hertz_force(d, E_star, R)  # noqa: E731
    lo, hi = np.zeros_like(s), np.maximum(s, 0.0)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        g = mid + law(mid) / k - s
        hi = np.where(g > 0, mid, hi)
        lo = np.where(g > 0, lo, mid)
    f_true = law(np.where(s > 0, 0.5 * (lo + hi), 0.0))
    t = np.arange(a.size) / rate
    f = f_true + offset + drift * t + rng.normal(0.0, noise, a.size)
    labels = np.array(["approach"] * n_ramp + ["dwell"] * n_dwell + ["retract"] * n_ramp,
                      dtype=object)
    return t, a, f, labels, x0, n_ramp - 1
