"""Force curves from recorded files (docs/theory.md sections 6, 13.1, 13.6 and 13.8).

Two routes lead to a :class:`Curve`, the force on the tip f [N] and the
stage advance a [m] toward the sample at each sample: the voltage route
(columns ``time`` [s], ``voltage`` [V], ``base_position`` [m], optional
``deflection`` [m] and ``segment``; a quasi-static or an offline dynamic
force estimate, ``auto`` choosing by :func:`_first_mode_correction`) and
the force route (a ``force`` column [N], time optional). The routes, the
choice of the estimate, the uniform-time rule and the orientation
(:func:`orient`, ``base_sign``; a flipped force sign refused unless
``force_sign`` = -1) are docs/theory.md section 13.8.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import scipy.ndimage

from ..errors import IdentificationError, InputError, shown
from ..io import check_uniform_time
from .baseline import noise_level, robust_lstsq
from .reading import RawCurve, read_curves

__all__ = ["Curve", "prepare_curve", "load_curves", "orient"]

MIN_ROWS = 20
STATIC_RATIO = 5.0  # quasi-static when f_1 >= STATIC_RATIO * (fs / 2)
UNIFORM_RTOL = 0.01  # the voltage route's tolerance on the time step


@dataclass(frozen=True)
class Curve:
    """A force curve ready for identification, SI units.

    Attributes
    ----------
    source : str
    force, advance : ndarray, shape (n,)
        Tip force f [N] (estimated or given, baseline included) and stage
        advance toward the sample a [m].
    stiffness : float
        Cantilever stiffness k [N/m].
    t, deflection : ndarray, shape (n,), or None
        Sample instants [s]; tip deflection w_L [m] from the dynamic model or
        a measurement (None: w_L = (f - baseline) / k).
    deflection_kind, route, force_estimate : str
        ``static`` (f / k), ``dynamic`` (model) or ``measured``; ``voltage``
        or ``force``; ``quasi-static``, ``dynamic`` or ``given``.
    segment : ndarray of str, shape (n,), or None
        ``approach``, ``dwell``, ``retract`` labels given with the record.
    base_sign : int
        +1: the recorded position is the advance; -1: it was flipped.
    position : tuple of float, or None
        Grid position (x, y) [m] of a force map.
    noise_scale : float
        The force noise's standard deviation over its white level from first
        differences (1 for a white estimate; docs/theory.md section 13.5).
    notes : tuple of str
    """

    source: str
    force: np.ndarray
    advance: np.ndarray
    stiffness: float
    t: np.ndarray | None = None
    deflection: np.ndarray | None = None
    deflection_kind: str = "static"
    segment: np.ndarray | None = None
    route: str = "force"
    force_estimate: str = "given"
    base_sign: int = 1
    position: tuple | None = None
    noise_scale: float = 1.0
    notes: tuple = ()

    @property
    def n(self) -> int:
        return int(self.force.size)


def _rows(mask: np.ndarray) -> str:
    idx = np.flatnonzero(mask) + 1
    shown = ", ".join(str(int(i)) for i in idx[:8])
    return f"data rows {shown}" + (f" ... ({idx.size} in all)" if idx.size > 8 else "")


def _need(raw: RawCurve, names) -> None:
    missing = [c for c in names if c not in raw.columns]
    if missing:
        raise IdentificationError(
            f"{raw.source}: missing column(s) {missing}; the record has "
            f"{sorted(raw.columns)} (voltage route: time [s], voltage [V], base_position [m]; "
            f"force route: force [N], base_position [m])")


def _finite(raw: RawCurve, cols: dict) -> None:
    for name, v in cols.items():
        if v is None:
            continue
        bad = ~np.isfinite(v)
        if bad.any():
            raise IdentificationError(f"{raw.source}: column {name!r} holds NaN or infinite "
                                      f"values at {_rows(bad)}; remove or fill them")


def _segment_labels(raw: RawCurve) -> np.ndarray | None:
    seg = raw.columns.get("segment")
    if seg is None:
        return None
    words = {"approach": "approach", "extend": "approach", "0": "approach",
             "0.0": "approach", "dwell": "dwell", "pause": "dwell", "hold": "dwell",
             "retract": "retract", "1": "retract", "1.0": "retract"}
    # each distinct label read once (a record holds a handful), then looked up
    vals = np.asarray(seg).tolist()
    lookup = {s: words.get(str(s).strip().lower()) for s in set(vals)}
    if None in lookup.values():
        i = next(i for i, s in enumerate(vals) if lookup[s] is None)
        raise IdentificationError(
            f"{raw.source}: column 'segment', data row {i + 1}: {str(vals[i])!r} is not "
            f"approach, dwell or retract (or 0 / 1 for approach / retract)")
    if all(isinstance(s, str) and w == s for s, w in lookup.items()):
        return np.array(seg, dtype=object)  # the words already (an AFM file's labels)
    return np.array(list(map(lookup.__getitem__, vals)), dtype=object)


def _direction(position: np.ndarray) -> int:
    """+1 when the stage advances with the recorded position, -1 against it, 0
    unknown (docs/theory.md section 13.8: from the time order)."""
    n = position.size
    s = scipy.ndimage.uniform_filter1d(np.asarray(position, float), 5 if n >= 50 else 3,
                                       mode="nearest")
    edge = max(2, n // 50)
    i_hi, i_lo = int(np.argmax(s)), int(np.argmin(s))
    hi_in = edge <= i_hi < n - edge
    lo_in = edge <= i_lo < n - edge
    if hi_in != lo_in:
        return 1 if hi_in else -1
    if not hi_in:  # it only moves: an approach
        return 1 if s[-1] > s[0] else -1 if s[-1] < s[0] else 0
    return 0


def orient(force: np.ndarray, position: np.ndarray, *, source: str, t=None,
           base_sign="auto") -> tuple[int, str | None]:
    """(sign of the position toward the sample, note) of a record
    (docs/theory.md section 13.8); :class:`IdentificationError` when ``base_sign`` contradicts
    the time order, or the force falls where the stage is deepest."""
    found = _direction(position)
    note = None
    if base_sign in (1, -1):
        if found and found != base_sign:
            raise IdentificationError(
                f"{source}: with --base-sign {base_sign:+d} the stage would move away from the "
                f"sample first and turn back at its farthest point: the base_position sign is "
                f"flipped (its convention: the stage's advance toward the sample; give "
                f"--base-sign {found:+d} or auto)")
        sign = base_sign
    elif found == 0:
        sign = 1
        note = "base_position: no turn and no motion; taken as recorded"
    else:
        sign = found
        if found == -1:
            note = ("base_position read with its sign flipped (the stage turns at the least "
                    "recorded position: the record counts away from the sample)")
    a = sign * np.asarray(position, float)
    _check_force_sign(force, a, source=source, t=t)
    return sign, note


def _check_force_sign(force: np.ndarray, a: np.ndarray, *, source: str, t=None) -> None:
    """Refuse a record whose force falls at the deepest point (docs/theory.md
    section 13.6, *Sign*), against the force out of contact at the record's
    start and, when it turns, its end, interpolated in time to the deepest
    point (so that a drift is not read as a fall)."""
    n = force.size
    t = np.arange(n, dtype=float) if t is None else np.asarray(t, float)
    w = max(3, n // 50)
    s = scipy.ndimage.uniform_filter1d(a, 5 if n >= 50 else 3, mode="nearest")
    i = int(np.argmax(s))
    f_deep = float(np.median(force[max(0, i - 2):i + 3]))
    f0, t0 = float(np.median(force[:w])), float(np.mean(t[:w]))
    if i < n - 2 * w:
        f1, t1 = float(np.median(force[-w:])), float(np.mean(t[-w:]))
        f_out = f0 + (f1 - f0) * (t[i] - t0) / (t1 - t0) if t1 > t0 else f0
    else:
        f_out = f0
    sigma = noise_level(force)
    if not f_deep < f_out - 5.0 * sigma:
        return
    half = max(i // 2, 3)
    if half >= 10 and np.ptp(a[:half]) > 0:
        X = np.column_stack([np.ones(half), a[:half] - a[0]])
        b, _ = robust_lstsq(X, force[:half], scale=sigma if sigma > 0 else None,
                            covariance=False)
        if f_deep >= b[0] + b[1] * (a[i] - a[0]) - 5.0 * sigma:
            return  # the baseline's own fall toward the sample
    raise IdentificationError(
        f"{source}: the force falls by {f_out - f_deep:.3g} N where the stage is deepest "
        f"(noise {sigma:.2g} N): the voltage (or force) sign is flipped, as a bridge wired "
        f"the other way gives; negate the column, or give --force-sign -1")


def prepare_curve(raw: RawCurve, sensor=None, *, force_estimate: str = "auto",
                  base_sign="auto", force_sign: int = 1, n_modes: int = 4,
                  spring_constant: float | None = None) -> Curve:
    """The voltage or force route (docs/theory.md section 13.8) for one read curve.

    ``sensor`` (the cantilever) is needed by the voltage route, and by the
    force route when the file carries no spring constant; ``force_estimate``
    ({"auto", "quasi-static", "dynamic"}) is the voltage route's;
    ``force_sign`` = -1: the voltage (or force) column is recorded with the
    other sign; ``spring_constant`` [N/m] overrides the sensor's and the
    file's k (force route).
    """
    if force_sign not in (1, -1):
        raise IdentificationError(f"force_sign = {shown(force_sign)} must be +1 or -1")
    route, vname, bname, notes = _route(raw)
    if force_sign == -1:
        notes.insert(0, "voltage (or force) sign flipped as given (force_sign -1)")
    cols = raw.columns
    n = next(iter(cols.values())).shape[0] if cols else 0
    if n < MIN_ROWS:
        raise IdentificationError(f"{raw.source}: {n} data rows; a force curve needs at least "
                                  f"{MIN_ROWS}")
    common = dict(source=raw.source, segment=_segment_labels(raw),
                  position=raw.attrs.get("position"))
    if route == "force":
        return _force_route(raw, sensor, force_sign=force_sign, base_sign=base_sign,
                            spring_constant=spring_constant, notes=notes, common=common)
    if sensor is None:
        raise IdentificationError(f"{raw.source}: the voltage route needs the cantilever "
                                  f"model: give CONFIG or --preset")
    return _voltage_route(raw, sensor, vname=vname, bname=bname, force_sign=force_sign,
                          base_sign=base_sign, force_estimate=force_estimate,
                          n_modes=n_modes, notes=notes, common=common)


def _route(raw: RawCurve) -> tuple[str, str, str, list]:
    """(route, voltage column, position column, notes), refusing missing columns."""
    cols = raw.columns
    loop = "voltage_measured" in cols and "base_measured" in cols
    vname, bname = ("voltage_measured", "base_measured") if loop else ("voltage", "base_position")
    route = "voltage" if vname in cols or "force" not in cols else "force"
    _need(raw, ("time", vname, bname) if route == "voltage" else ("force", "base_position"))
    return route, vname, bname, ["loop record: its measured voltage and base position are "
                                 "used"] if loop else []


def _stiffness(raw: RawCurve, sensor, spring_constant) -> tuple[float, str]:
    """k [N/m] of the force route and the note saying where it came from."""
    for k_c, where in ((spring_constant, "given"),
                       (raw.attrs.get("spring_constant"), "from the file"),
                       (None if sensor is None else sensor.stiffness, "from the sensor")):
        if k_c is not None:
            return float(k_c), f"cantilever stiffness k = {float(k_c):.6g} N/m ({where})"
    raise IdentificationError(f"{raw.source}: the force route needs the cantilever "
                              f"stiffness: give a sensor (CONFIG or --preset) or "
                              f"--spring-constant")


def _force_route(raw, sensor, *, force_sign, base_sign, spring_constant, notes, common):
    cols = raw.columns
    defl = cols.get("deflection")
    f = force_sign * np.asarray(cols["force"], float)
    a0 = cols["base_position"]
    t = cols.get("time")
    _finite(raw, {"force": f, "base_position": a0, "time": t, "deflection": defl})
    if t is not None and np.any(np.diff(t) <= 0):
        k = int(np.argmax(np.diff(t) <= 0))
        raise IdentificationError(f"{raw.source}: column 'time' does not increase at data "
                                  f"row {k + 2} ({shown(t[k + 1])} s after {shown(t[k])} s)")
    sign, note = orient(f, a0, source=raw.source, t=t, base_sign=base_sign)
    k_c, k_note = _stiffness(raw, sensor, spring_constant)
    notes = notes + ([note] if note else []) + [k_note]
    return Curve(force=f, advance=sign * np.asarray(a0, float), stiffness=k_c, t=t,
                 deflection=None if defl is None else np.asarray(defl, float),
                 deflection_kind="static" if defl is None else "measured",
                 route="force", force_estimate="given", base_sign=sign,
                 notes=tuple(notes), **common)


def _force_choice(choice, f_qs, a, dt, f1, sensor, notes) -> str:
    """The force estimate ``auto`` stands for (docs/theory.md section 13.8), noted."""
    nyquist = 0.5 / dt
    if choice == "auto":
        if f1 >= STATIC_RATIO * nyquist:
            notes.append(f"force estimate quasi-static: first mode {f1:.4g} Hz, at least "
                         f"{STATIC_RATIO:g} x the Nyquist frequency {nyquist:.4g} Hz")
            return "quasi-static"
        corr, sig = _first_mode_correction(f_qs, a, dt, f1, sensor.stiffness)
        choice = "quasi-static" if corr <= sig else "dynamic"
        notes.append(f"force estimate {choice}: first mode {f1:.4g} Hz, Nyquist frequency "
                     f"{nyquist:.4g} Hz; the first mode's correction reaches {corr:.3g} N "
                     f"against a force noise of {sig:.3g} N (quasi-static when below)")
        return choice
    if choice not in ("quasi-static", "dynamic"):
        raise IdentificationError(f"force_estimate = {shown(choice)} must be auto, "
                                  f"quasi-static or dynamic")
    return choice


def _voltage_route(raw, sensor, *, vname, bname, force_sign, base_sign, force_estimate,
                   n_modes, notes, common):
    cols = raw.columns
    defl = cols.get("deflection")
    t, a0 = cols["time"], cols[bname]
    v = force_sign * np.asarray(cols[vname], float)
    _finite(raw, {"time": t, vname: v, bname: a0, "deflection": defl})
    try:
        dt = check_uniform_time(t, source=raw.source, rtol=UNIFORM_RTOL)
    except InputError as exc:
        raise IdentificationError(f"{exc} (the voltage route needs uniform sampling)") from None
    from ..beam.modes import mode_set
    from ..readout import static_sensitivity
    s_static = float(static_sensitivity(sensor))
    f_qs = v / s_static
    sign, note = orient(f_qs, a0, source=raw.source, t=t, base_sign=base_sign)
    notes = notes + ([note] if note else [])
    a = sign * np.asarray(a0, float)
    f1 = float(mode_set(sensor, 1).frequencies_hz[0])
    choice = _force_choice(force_estimate, f_qs, a, dt, f1, sensor, notes)
    k_c = sensor.stiffness
    f, w, kind, scale = f_qs, None, "static", 1.0
    if choice == "quasi-static":
        notes.append(f"f = V / S_static, S_static = {s_static:.6g} V/N; w_L = f / k, "
                     f"k = {k_c:.6g} N/m")
    else:
        f, w, bw = _dynamic(sensor, t, v, a, dt, n_modes)
        kind, scale = "dynamic", _noise_scale(sensor, float(dt), int(n_modes))
        notes.append(f"force: offline exact inversion of DPM-{n_modes} (triangle hold, values "
                     f"at the sample instants), zero-phase band limit {bw:.4g} Hz; w_L from "
                     f"the same sampled model")
    if defl is not None:
        w, kind = np.asarray(defl, float), "measured"
    return Curve(force=f, advance=a, stiffness=k_c, t=t, deflection=w, deflection_kind=kind,
                 route="voltage", force_estimate=choice, base_sign=sign, noise_scale=scale,
                 notes=tuple(notes), **common)


def _first_mode_correction(f: np.ndarray, a: np.ndarray, dt: float, f1: float,
                           k: float) -> tuple[float, float]:
    """(largest first-mode correction [N], force noise [N]) of a quasi-static
    estimate: (f'' / k + a'') k / omega_1^2 from five-sample running means
    (docs/theory.md section 13.8)."""
    w1 = 2.0 * math.pi * f1
    fs_ = scipy.ndimage.uniform_filter1d(f, 5, mode="nearest")
    as_ = scipy.ndimage.uniform_filter1d(a, 5, mode="nearest")
    corr = (np.diff(fs_, 2) / k + np.diff(as_, 2)) / dt ** 2 * k / w1 ** 2
    inner = corr[5:-5] if corr.size > 20 else corr
    return float(np.max(np.abs(inner))) if inner.size else 0.0, noise_level(f)


def _dynamic(sensor, t, v, a, dt, n_modes):
    """Offline force estimate and the deflection of the same sampled model,
    consistent at the samples (docs/theory.md sections 6.6 and 13.8)."""
    import scipy.signal

    from ..models.plant import sensor_plant
    from ..models.simulate import run_discrete
    bw = _band(dt)
    f = _offline(sensor, t, v, -(a - a[0]), dt, n_modes)
    sos = scipy.signal.butter(4, min(5e3, 0.1 / dt), fs=1.0 / dt, output="sos")
    s_lp = -scipy.signal.sosfiltfilt(sos, a - a[0])
    plant = sensor_plant(sensor, n_modes=n_modes, base_input="position", dt=dt,
                         force_hold="foh")
    y, _ = run_discrete(plant.discrete, np.vstack([f, s_lp]))
    return f, np.asarray(y[1], float), bw


def _band(dt: float) -> float:
    """The dynamic estimate's zero-phase band limit [Hz]."""
    return min(20e3, 0.2 / dt)


def _offline(sensor, t, v, base, dt, n_modes) -> np.ndarray:
    """The force (n,) [N] of the offline exact inversion of DPM-``n_modes`` at
    the samples, band limited at :func:`_band`, from the voltage and the base
    S = -(a - a_0), each (n,)."""
    from ..estimation import estimate_force
    # pad both ends with held values so that the forward and the backward
    # (anti-stable) recursions of the non-causal inverse start at rest
    pad = min(5000, t.size)
    vp = np.concatenate([np.full(pad, v[0]), v, np.full(pad, v[-1])])
    bp = np.concatenate([np.full(pad, base[0]), base, np.full(pad, base[-1])])
    tp = t[0] + (np.arange(vp.size) - pad) * dt
    est = estimate_force("offline", sensor, t=tp, voltage=vp, base=bp, base_input="position",
                         n_modes=n_modes, bandwidth_hz=_band(dt), force_hold="foh",
                         warn_nyquist=False)  # modes above fs/2 stay exact at the samples
    return np.asarray(est.force[pad:pad + t.size], float)


@functools.lru_cache(maxsize=16)
def _noise_scale(sensor, dt: float, n_modes: int) -> float:
    """std over the first-difference white level of the dynamic estimate's
    noise for white voltage noise, sigma_v ||h|| over sigma_v ||h_k - h_(k-1)||
    / sqrt 2 (h its impulse response, docs/theory.md section 13.5)."""
    m = 1001
    impulse = np.zeros(m)
    impulse[m // 2] = 1.0
    h = _offline(sensor, np.arange(m) * dt, impulse, np.zeros(m), dt, n_modes)
    dh = float(np.linalg.norm(np.diff(h)))
    return math.sqrt(2.0) * float(np.linalg.norm(h)) / dh if dh > 0 else 1.0


def load_curves(path, sensor=None, *, units=None, **options) -> list[Curve]:
    """:func:`read_curves` then :func:`prepare_curve` on each."""
    return [prepare_curve(r, sensor, **options) for r in read_curves(path, units=units)]

